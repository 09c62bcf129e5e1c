/* The More, Garbow and Hillstrom (1981) test problems used by
 * tests/test_mds.c and `httrack bench mds` (tools/bench_mds.c), with their
 * standard starts: one definition for both, so the test and the benchmark
 * run the same functions. */
#ifndef HT_MGH_PROBLEMS_H
#define HT_MGH_PROBLEMS_H

#include <math.h>
#include <stddef.h>

static inline double mgh_rosenbrock(const double *x, size_t n)
{
    double s = 0.0; /* extended Rosenbrock; n = 2 is Rosenbrock (MGH 1, 21) */
    for (size_t i = 0; i + 1 < n; i += 2) {
        double a = 10.0 * (x[i + 1] - x[i] * x[i]), b = 1.0 - x[i];
        s += a * a + b * b;
    }
    return s;
}

static inline double mgh_beale(const double *x, size_t n) /* MGH 5 */
{
    static const double y[3] = {1.5, 2.25, 2.625};
    double s = 0.0, p = 1.0;
    (void)n;
    for (int i = 0; i < 3; i++) {
        p *= x[1];
        double r = y[i] - x[0] * (1.0 - p);
        s += r * r;
    }
    return s;
}

static inline double mgh_helical(const double *x, size_t n) /* MGH 7 */
{
    const double pi = 3.14159265358979323846;
    (void)n;
    double th = atan(x[1] / x[0]) / (2.0 * pi);
    if (x[0] < 0.0)
        th += 0.5;
    double f1 = 10.0 * (x[2] - 10.0 * th);
    double f2 = 10.0 * (sqrt(x[0] * x[0] + x[1] * x[1]) - 1.0);
    return f1 * f1 + f2 * f2 + x[2] * x[2];
}

static inline double mgh_powell(const double *x, size_t n) /* MGH 13, 22 */
{
    double s = 0.0;
    for (size_t i = 0; i + 3 < n; i += 4) {
        double f1 = x[i] + 10.0 * x[i + 1];
        double f2 = sqrt(5.0) * (x[i + 2] - x[i + 3]);
        double f3 = (x[i + 1] - 2.0 * x[i + 2]) * (x[i + 1] - 2.0 * x[i + 2]);
        double f4 = sqrt(10.0) * (x[i] - x[i + 3]) * (x[i] - x[i + 3]);
        s += f1 * f1 + f2 * f2 + f3 * f3 + f4 * f4;
    }
    return s;
}

static inline double mgh_wood(const double *x, size_t n) /* MGH 14 */
{
    (void)n;
    double a = x[0] * x[0] - x[1], b = x[2] * x[2] - x[3];
    return 100.0 * a * a + (x[0] - 1) * (x[0] - 1) + (x[2] - 1) * (x[2] - 1) +
           90.0 * b * b + 10.1 * ((x[1] - 1) * (x[1] - 1) + (x[3] - 1) * (x[3] - 1)) +
           19.8 * (x[1] - 1) * (x[3] - 1);
}

static inline double mgh_trigonometric(const double *x, size_t n) /* MGH 26 */
{
    double sc = 0.0, s = 0.0;
    for (size_t j = 0; j < n; j++)
        sc += cos(x[j]);
    for (size_t i = 0; i < n; i++) {
        double r = (double)n - sc + (double)(i + 1) * (1.0 - cos(x[i])) - sin(x[i]);
        s += r * r;
    }
    return s;
}

/* Standard starts. */
static inline void start_rosenbrock(double *x, size_t n)
{
    for (size_t i = 0; i < n; i += 2) {
        x[i] = -1.2;
        x[i + 1] = 1.0;
    }
}
static inline void start_powell(double *x, size_t n)
{
    for (size_t i = 0; i < n; i += 4) {
        x[i] = 3.0;
        x[i + 1] = -1.0;
        x[i + 2] = 0.0;
        x[i + 3] = 1.0;
    }
}

#endif
