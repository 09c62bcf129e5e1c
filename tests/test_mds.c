/* Tests of Torczon's multi-directional search (src/mds.c).
 *
 * The standard problems are those of More, Garbow and Hillstrom, "Testing
 * unconstrained optimization software", ACM TOMS 7 (1981) 17-41, from their
 * standard starts. Each test states a tolerance and an evaluation budget.
 * The budgets record what the method needs (measured, sequential mode, steps
 * 0.1 max(|x0_i|, 1), default options) plus a margin of 10-25%: the MDS is
 * slow on ill-conditioned and singular problems, and the numbers say so. The
 * runs are deterministic; the margin covers floating-point differences
 * between compilers and platforms.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "handtrack.h"

/* ------------------------------------------------------------------------ */
/* Allocation counter: the test binary interposes malloc and friends (glibc
 * only), so a test can check that a run with a caller workspace allocates
 * nothing at all, and one without allocates exactly once. (Not under ASan,
 * which owns malloc.)                                                      */
/* ------------------------------------------------------------------------ */
#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__)
#define MDS_COUNT_ALLOCS 1
extern void *__libc_malloc(size_t size);
extern void *__libc_calloc(size_t n, size_t size);
extern void *__libc_realloc(void *p, size_t size);
extern void *__libc_memalign(size_t align, size_t size);
static size_t alloc_count;

void *malloc(size_t size)
{
    alloc_count++;
    return __libc_malloc(size);
}
void *calloc(size_t n, size_t size)
{
    alloc_count++;
    return __libc_calloc(n, size);
}
void *realloc(void *p, size_t size)
{
    alloc_count++;
    return __libc_realloc(p, size);
}
int posix_memalign(void **p, size_t align, size_t size)
{
    alloc_count++;
    *p = __libc_memalign(align, size);
    return *p ? 0 : 12 /* ENOMEM */;
}
void *aligned_alloc(size_t align, size_t size)
{
    alloc_count++;
    return __libc_memalign(align, size);
}
#endif

/* ------------------------------------------------------------------------ */
/* More-Garbow-Hillstrom problems                                           */
/* ------------------------------------------------------------------------ */

#define MAXN 20

#include "mgh_problems.h"

/* A scalar function behind the batch callback, with bookkeeping that the
 * tests check against the search's own report. */
typedef struct fn_ctx {
    double (*f)(const double *x, size_t n);
    size_t n;
    const double *lower, *upper; /* asserted on every point when set */
    size_t evals, calls;
    double seen_min;             /* smallest finite value returned  */
    double seen_x[MAXN];
    int fail_at_call;            /* return non-zero on this call (1-based) */
    size_t first_batch_k;
    double first_batch[(MAXN + 1) * MAXN];
} fn_ctx;

static void ctx_init(fn_ctx *c, double (*f)(const double *, size_t), size_t n)
{
    memset(c, 0, sizeof *c);
    c->f = f;
    c->n = n;
    c->seen_min = HUGE_VAL;
}

static int batch_cb(void *user, const double *x, size_t k, size_t n, double *f)
{
    fn_ctx *c = user;
    assert_int_equal(n, c->n);
    assert_true(k > 0);
    c->calls++;
    if (c->fail_at_call && (int)c->calls == c->fail_at_call)
        return 1; /* before evaluating: the search must ignore this batch */
    if (c->calls == 1 && k <= MAXN + 1) {
        c->first_batch_k = k;
        memcpy(c->first_batch, x, k * n * sizeof(double));
    }
    for (size_t i = 0; i < k; i++) {
        const double *p = x + i * n;
        if (c->lower)
            for (size_t j = 0; j < n; j++) {
                assert_true(p[j] >= c->lower[j]);
                assert_true(p[j] <= c->upper[j]);
            }
        f[i] = c->f(p, n);
        c->evals++;
        if (f[i] < c->seen_min) {
            c->seen_min = f[i];
            memcpy(c->seen_x, p, n * sizeof(double));
        }
    }
    return 0;
}

static void default_steps(const double *x0, size_t n, double *steps)
{
    for (size_t i = 0; i < n; i++)
        steps[i] = 0.1 * (fabs(x0[i]) > 1.0 ? fabs(x0[i]) : 1.0);
}

static double dist_inf(const double *a, const double *b, size_t n)
{
    double d = 0.0;
    for (size_t i = 0; i < n; i++)
        if (fabs(a[i] - b[i]) > d)
            d = fabs(a[i] - b[i]);
    return d;
}

/* Runs the sequential search with default options and `budget` evaluations
 * and checks f_best - fstar <= ftol and, when xstar is given,
 * |x_best - xstar|_inf <= xtol. Also checks the report against what the
 * callback saw. */
static void run_mgh(double (*f)(const double *, size_t), size_t n, const double *x0,
                    double fstar, double ftol, const double *xstar, double xtol,
                    size_t budget)
{
    fn_ctx c;
    ctx_init(&c, f, n);
    double steps[MAXN], xb[MAXN];
    default_steps(x0, n, steps);
    ht_mds_options o;
    ht_mds_options_default(&o);
    o.max_evaluations = budget;
    ht_mds_problem p = {n, batch_cb, &c, NULL, NULL};
    ht_mds_result r;
    char err[256] = "";
    assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, &r, err,
                                            sizeof err));
    print_message("  n = %zu: f = %.3e after %zu evaluations (budget %zu), stop: %s\n",
                  n, r.f_best, r.evaluations, budget, ht_mds_stop_name(r.stop));
    assert_true(r.evaluations <= budget);
    assert_int_equal(r.evaluations, c.evals);
    assert_int_equal(r.batches, c.calls);
    assert_true(r.f_best == c.seen_min);
    assert_true(r.f_best == f(xb, n));
    assert_true(r.f_best - fstar <= ftol);
    if (xstar)
        assert_true(dist_inf(xb, xstar, n) <= xtol);
}

/* Rosenbrock (2): the curved valley costs 100,034 evaluations to f <= 1e-10;
 * the size test (1e-8) stops the run at 113,347 with f = 7.7e-12. */
static void test_rosenbrock_reaches_1e10_in_120k_evals(void **state)
{
    (void)state;
    double x0[2], xs[2] = {1.0, 1.0};
    start_rosenbrock(x0, 2);
    run_mgh(mgh_rosenbrock, 2, x0, 0.0, 1e-10, xs, 1e-5, 120000);
}

/* Beale (2): well scaled; the size test stops the run at 3,503 evaluations
 * with f = 4.7e-15 (f <= 1e-12 after 2,858). */
static void test_beale_reaches_1e12_in_4k_evals(void **state)
{
    (void)state;
    double x0[2] = {1.0, 1.0}, xs[2] = {3.0, 0.5};
    run_mgh(mgh_beale, 2, x0, 0.0, 1e-12, xs, 1e-6, 4000);
}

/* Helical valley (3): f <= 1e-10 after 38,597 evaluations; the size test
 * stops it at 47,584 with f = 4.9e-13. */
static void test_helical_valley_reaches_1e10_in_50k_evals(void **state)
{
    (void)state;
    double x0[3] = {-1.0, 0.0, 0.0}, xs[3] = {1.0, 0.0, 0.0};
    run_mgh(mgh_helical, 3, x0, 0.0, 1e-10, xs, 1e-5, 50000);
}

/* Powell singular (4): the Hessian is singular at x* = 0, so f ~ |x|^4
 * there: f <= 1e-8 takes 262,420 evaluations, and x is then only within
 * about f^(1/4) of x*, hence the 1e-2 on x. */
static void test_powell_singular_reaches_1e8_in_300k_evals(void **state)
{
    (void)state;
    double x0[4], xs[4] = {0};
    start_powell(x0, 4);
    run_mgh(mgh_powell, 4, x0, 0.0, 1e-8, xs, 1e-2, 300000);
}

/* Wood (4): f <= 1e-10 after 155,750 evaluations; the size test stops it at
 * 178,421 with f = 4.2e-11. */
static void test_wood_reaches_1e10_in_200k_evals(void **state)
{
    (void)state;
    double x0[4] = {-3.0, -1.0, -3.0, -1.0}, xs[4] = {1.0, 1.0, 1.0, 1.0};
    run_mgh(mgh_wood, 4, x0, 0.0, 1e-10, xs, 1e-5, 200000);
}

/* Extended Rosenbrock (8): n/2 decoupled Rosenbrock valleys; f <= 1e-6
 * after 852,133 evaluations. */
static void test_ext_rosenbrock_8_reaches_1e6_in_1m_evals(void **state)
{
    (void)state;
    double x0[8], xs[8];
    start_rosenbrock(x0, 8);
    for (int i = 0; i < 8; i++)
        xs[i] = 1.0;
    run_mgh(mgh_rosenbrock, 8, x0, 0.0, 1e-6, xs, 1e-2, 1000000);
}

/* Extended Rosenbrock (20): the slowest of the set; from f(x0) = 242 it
 * takes 1,731,110 evaluations to f <= 1e-2 (and 5.7 million to 1e-6). */
static void test_ext_rosenbrock_20_reaches_1e2_in_2m_evals(void **state)
{
    (void)state;
    double x0[20];
    start_rosenbrock(x0, 20);
    run_mgh(mgh_rosenbrock, 20, x0, 0.0, 1e-2, NULL, 0.0, 2000000);
}

/* Extended Powell (8): singular like Powell (4); f <= 1e-6 after 139,250. */
static void test_ext_powell_8_reaches_1e6_in_160k_evals(void **state)
{
    (void)state;
    double x0[8], xs[8] = {0};
    start_powell(x0, 8);
    run_mgh(mgh_powell, 8, x0, 0.0, 1e-6, xs, 5e-2, 160000);
}

/* Extended Powell (20): f <= 1e-6 after 1,021,603 evaluations. */
static void test_ext_powell_20_reaches_1e6_in_1_2m_evals(void **state)
{
    (void)state;
    double x0[20], xs[20] = {0};
    start_powell(x0, 20);
    run_mgh(mgh_powell, 20, x0, 0.0, 1e-6, xs, 5e-2, 1200000);
}

/* Trigonometric (10): several minima (f = 0 exists); from the standard start
 * with 10% steps the search lands in the one a Gauss-Newton solver also
 * finds from there (scipy least_squares: f = 2.79505612188e-5), f within
 * 1e-12 of it after 8,363 evaluations; the size test stops it at 14,271.
 * Only f is checked: the minimiser lies in a nearly flat valley (the
 * Gauss-Newton Hessian has an eigenvalue of 3e-14 there). */
static void test_trigonometric_10_reaches_its_local_min_in_16k_evals(void **state)
{
    (void)state;
    double x0[10];
    for (int i = 0; i < 10; i++)
        x0[i] = 0.1;
    run_mgh(mgh_trigonometric, 10, x0, 2.7950561218799232e-05, 1e-12, NULL, 0.0,
            16000);
}

/* ------------------------------------------------------------------------ */
/* Modes, bounds, reports                                                   */
/* ------------------------------------------------------------------------ */

/* A convex quadratic with coupling: f = sum_i w_i (x_i - c_i)^2 +
 * (x_0 - c_0)(x_1 - c_1), minimum 0 at c. */
static const double quad_c[5] = {1.0, -2.0, 0.5, 3.0, -1.5};
static double quadratic(const double *x, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++) {
        double d = x[i] - quad_c[i];
        s += (double)(i + 1) * d * d;
    }
    return s + (x[0] - quad_c[0]) * (x[1] - quad_c[1]);
}

static void test_speculative_and_sequential_reach_the_same_minimum(void **state)
{
    (void)state;
    const size_t n = 5;
    double x0[5] = {0}, steps[5] = {0.5, 0.5, 0.5, 0.5, 0.5}, xb[2][5];
    ht_mds_result r[2];
    for (int m = 0; m < 2; m++) {
        fn_ctx c;
        ctx_init(&c, quadratic, n);
        ht_mds_options o;
        ht_mds_options_default(&o);
        o.mode = m ? HT_MDS_SPECULATIVE : HT_MDS_SEQUENTIAL;
        o.reuse = 0;
        ht_mds_problem p = {n, batch_cb, &c, NULL, NULL};
        assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb[m], &r[m],
                                                NULL, 0));
        assert_int_equal(HT_MDS_STOP_SIZE, r[m].stop);
        assert_true(dist_inf(xb[m], quad_c, n) <= 1e-7);
        assert_true(r[m].f_best <= 1e-13);
        assert_true(r[m].f_best == c.seen_min);
    }
    /* The speculative mode takes the sequential mode's decisions, so the
     * simplices, counts and size agree, while the evaluations follow the
     * batch sizes: n + 1, then 2n (sequential) or 3n (speculative) per
     * iteration, in 1 + 2 per iteration or 1 + 1 per iteration calls
     * (without reuse, which leaves points out of a batch). */
    assert_int_equal(r[0].iterations, r[1].iterations);
    assert_int_equal(r[0].expansions, r[1].expansions);
    assert_int_equal(r[0].contractions, r[1].contractions);
    assert_int_equal(r[0].evaluations, n + 1 + 2 * n * r[0].iterations);
    assert_int_equal(r[1].evaluations, n + 1 + 3 * n * r[1].iterations);
    assert_int_equal(r[0].batches, 1 + 2 * r[0].iterations);
    assert_int_equal(r[1].batches, 1 + r[1].iterations);
    assert_true(dist_inf(xb[0], xb[1], n) <= 1e-7);
}

/* The points the callback was given, the last 4 (n + 1) of them in a ring
 * (the memo's length), so that a run with reuse can be checked never to
 * pass one of those again. */
#define MEMO_RING (4 * (MAXN + 1))
typedef struct ring_ctx {
    fn_ctx c;
    int check;  /* fail on a point of the last 4 (n + 1) given */
    size_t cap, len, next, repeats;
    double x[MEMO_RING * MAXN];
} ring_ctx;

static int ring_cb(void *user, const double *x, size_t k, size_t n, double *f)
{
    ring_ctx *rc = user;
    for (size_t i = 0; i < k; i++) {
        const double *p = x + i * n;
        for (size_t h = 0; h < rc->len; h++)
            if (memcmp(rc->x + h * n, p, n * sizeof(double)) == 0) {
                rc->repeats++;
                break;
            }
    }
    /* the ring learns the batch after it is checked: the memo is filled
     * after each batch too */
    for (size_t i = 0; i < k; i++) {
        memcpy(rc->x + rc->next * n, x + i * n, n * sizeof(double));
        rc->next = (rc->next + 1) % rc->cap;
        if (rc->len < rc->cap)
            rc->len++;
    }
    if (rc->check)
        assert_int_equal(0, rc->repeats);
    return batch_cb(&rc->c, x, k, n, f);
}

/* opt->reuse: with an objective that gives a point the same value every
 * time (these), the search is the same bit for bit with and without it:
 * the same best point and value, iterations, expansions, contractions,
 * restarts and stop, also where the budget stops it (max_evaluations
 * counts the reused points); with it, the points it takes from the memo
 * are just not evaluated again (evaluations + reused = the evaluations
 * without it), and the callback never gets a point that it got among the last
 * 4 (n + 1). Without reuse the callback does get such points (counted
 * here), on problems with and without bounds, in both modes. */
static void test_reuse_evaluates_fewer_points_on_the_same_search(void **state)
{
    (void)state;
    static const double lo[2] = {-2.0, -2.0}, hi[2] = {0.5, 2.0};
    struct {
        const char *name;
        double (*f)(const double *, size_t);
        size_t n;
        int bounded;
    } probs[] = {
        {"rosenbrock 2", mgh_rosenbrock, 2, 0},
        {"helical valley 3", mgh_helical, 3, 0},
        {"rosenbrock 8", mgh_rosenbrock, 8, 0},
        {"trigonometric 10", mgh_trigonometric, 10, 0},
        {"powell 20", mgh_powell, 20, 0},
        {"rosenbrock 2 on a box, restarts", mgh_rosenbrock, 2, 1},
    };
    for (size_t q = 0; q < sizeof probs / sizeof probs[0]; q++)
        for (int mode = 0; mode < 2; mode++) {
            const size_t n = probs[q].n;
            double x0[MAXN], steps[MAXN], xb[2][MAXN];
            ht_mds_result r[2];
            size_t repeats[2];
            for (int reuse = 0; reuse < 2; reuse++) {
                if (probs[q].f == mgh_powell)
                    start_powell(x0, n);
                else if (probs[q].f == mgh_rosenbrock)
                    start_rosenbrock(x0, n);
                else if (probs[q].f == mgh_helical)
                    x0[0] = -1.0, x0[1] = x0[2] = 0.0;
                else
                    for (size_t i = 0; i < n; i++)
                        x0[i] = 0.1;
                default_steps(x0, n, steps);
                static ring_ctx rc;
                memset(&rc, 0, sizeof rc);
                ctx_init(&rc.c, probs[q].f, n);
                rc.cap = 4 * (n + 1);
                rc.check = reuse;
                ht_mds_options o;
                ht_mds_options_default(&o);
                assert_int_equal(1, o.reuse); /* the default */
                o.reuse = reuse;
                o.mode = mode ? HT_MDS_SPECULATIVE : HT_MDS_SEQUENTIAL;
                o.max_iterations = 400;
                o.max_evaluations = 1500; /* stops all but the box's sequential runs */
                if (probs[q].bounded)
                    o.max_restarts = 10;
                ht_mds_problem p = {n, ring_cb, &rc, probs[q].bounded ? lo : NULL,
                                    probs[q].bounded ? hi : NULL};
                if (probs[q].bounded) {
                    rc.c.lower = lo;
                    rc.c.upper = hi;
                }
                assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb[reuse],
                                                        &r[reuse], NULL, 0));
                assert_int_equal(r[reuse].evaluations, rc.c.evals);
                assert_int_equal(r[reuse].batches, rc.c.calls);
                repeats[reuse] = rc.repeats;
            }
            print_message("  %s, %s: %zu evaluations, %zu of them again without reuse; "
                          "%zu with reuse, %zu reused\n",
                          probs[q].name, mode ? "speculative" : "sequential", r[0].evaluations,
                          repeats[0], r[1].evaluations, r[1].reused);
            assert_memory_equal(xb[0], xb[1], n * sizeof(double));
            assert_true(r[0].f_best == r[1].f_best);
            assert_int_equal(r[0].iterations, r[1].iterations);
            assert_int_equal(r[0].expansions, r[1].expansions);
            assert_int_equal(r[0].contractions, r[1].contractions);
            assert_int_equal(r[0].restarts, r[1].restarts);
            assert_int_equal(r[0].stop, r[1].stop);
            assert_true(r[0].size_rel == r[1].size_rel);
            assert_int_equal(0, r[0].reused);
            assert_true(r[1].reused > 0);
            assert_true(repeats[0] > 0);
            assert_int_equal(r[1].evaluations + r[1].reused, r[0].evaluations);
            assert_true(r[1].batches <= r[0].batches);
        }
}

/* f = sum (x_i - c_i)^2 with c outside the box [0, 1]^3 in two coordinates:
 * the minimum on the box is (1, 0.5, 0). */
static const double box_c[3] = {2.0, 0.5, -1.0};
static double box_quadratic(const double *x, size_t n)
{
    double s = 0.0;
    for (size_t i = 0; i < n; i++)
        s += (x[i] - box_c[i]) * (x[i] - box_c[i]);
    return s;
}

static void test_minimum_on_a_bound_ends_on_the_bound(void **state)
{
    (void)state;
    const size_t n = 3;
    const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1}, xs[3] = {1.0, 0.5, 0.0};
    /* 0.3 does not divide the distances to the bounds: the lattice misses
     * them, so only the shrinking simplex brings the barrier run close. */
    double x0[3] = {0.3, 0.3, 0.3}, steps[3] = {0.3, 0.3, 0.3}, xb[3];
    for (int mode = 0; mode < 2; mode++) {
        for (int bounds = 0; bounds < 2; bounds++) {
            fn_ctx c;
            ctx_init(&c, box_quadratic, n);
            c.lower = lo; /* the callback asserts every point is in the box */
            c.upper = hi;
            ht_mds_options o;
            ht_mds_options_default(&o);
            o.mode = mode ? HT_MDS_SPECULATIVE : HT_MDS_SEQUENTIAL;
            o.bounds = bounds ? HT_MDS_PROJECT : HT_MDS_BARRIER;
            o.max_restarts = 10;
            ht_mds_problem p = {n, batch_cb, &c, lo, hi};
            ht_mds_result r;
            assert_int_equal(HT_OK,
                             ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, &r, NULL, 0));
            print_message("  %s, %s: f - 2 = %.2e, %zu evaluations, %zu restarts\n",
                          mode ? "speculative" : "sequential",
                          bounds ? "project" : "barrier", r.f_best - 2.0, r.evaluations,
                          r.restarts);
            assert_int_equal(HT_MDS_STOP_SIZE, r.stop);
            assert_true(r.f_best == c.seen_min);
            /* f* = 1 + 1 on the box */
            assert_true(fabs(r.f_best - 2.0) <= 1e-7);
            /* Near f = 2, f resolves x_1 only to sqrt(ulp(2)) = 2e-8. */
            if (bounds) {
                /* projection puts points exactly on the bound */
                assert_true(xb[0] == 1.0 && xb[2] == 0.0);
                assert_true(fabs(xb[1] - 0.5) <= 5e-8);
            } else {
                /* the barrier approaches the bound to within about the
                 * final simplex size, 1e-8 * 0.3 per edge */
                assert_true(dist_inf(xb, xs, n) <= 5e-8);
                /* and points outside were skipped: fewer evaluations than
                 * the unconstrained count */
                size_t per_it = mode ? 3 * n : 2 * n;
                assert_true(r.evaluations < n + 1 + per_it * r.iterations);
            }
        }
    }
}

/* Torczon's algorithm as published (no restarts) stalls on this problem in
 * barrier mode: after the first reflection every edge of the simplex has a
 * +x_2 component, so every reflection leaves the box through x_2 = 0 and
 * every contraction goes uphill; the size test stops it at (0.9, 0.3, 0),
 * f = 2.25 > f* = 2, after 88 evaluations. This is why max_restarts exists. */
static void test_barrier_without_restarts_stalls_short_of_the_bound(void **state)
{
    (void)state;
    const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    double x0[3] = {0.3, 0.3, 0.3}, steps[3] = {0.3, 0.3, 0.3}, xb[3];
    fn_ctx c;
    ctx_init(&c, box_quadratic, 3);
    c.lower = lo;
    c.upper = hi;
    ht_mds_problem p = {3, batch_cb, &c, lo, hi};
    ht_mds_result r;
    assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &r, NULL, 0));
    assert_int_equal(HT_MDS_STOP_SIZE, r.stop);
    assert_int_equal(0, r.restarts);
    assert_true(fabs(r.f_best - 2.25) <= 1e-6);
}

/* Rosenbrock with x_0 <= 0.5: the minimum on the box is (0.5, 0.25),
 * f = 0.25, on the bound. */
static void test_bounded_rosenbrock_ends_on_the_bound_and_stays_inside(void **state)
{
    (void)state;
    const double lo[2] = {-2.0, -2.0}, hi[2] = {0.5, 2.0}, xs[2] = {0.5, 0.25};
    double x0[2] = {-1.2, 1.0}, steps[2] = {0.12, 0.1}, xb[2];
    for (int bounds = 0; bounds < 2; bounds++) {
        fn_ctx c;
        ctx_init(&c, mgh_rosenbrock, 2);
        c.lower = lo;
        c.upper = hi;
        ht_mds_options o;
        ht_mds_options_default(&o);
        o.bounds = bounds ? HT_MDS_PROJECT : HT_MDS_BARRIER;
        o.max_restarts = 10;
        ht_mds_problem p = {2, batch_cb, &c, lo, hi};
        ht_mds_result r;
        assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, &r, NULL, 0));
        print_message("  %s: f - 0.25 = %.2e, |x - x*| = %.2e, %zu evaluations, "
                      "%zu restarts\n",
                      bounds ? "project" : "barrier", r.f_best - 0.25,
                      dist_inf(xb, xs, 2), r.evaluations, r.restarts);
        assert_true(xb[0] <= 0.5);
        assert_true(fabs(r.f_best - 0.25) <= 1e-8);
        assert_true(dist_inf(xb, xs, 2) <= 1e-6);
    }
}

/* A start on the upper bound: the start vertices go the other way. */
static void test_start_vertices_flip_inside_the_box(void **state)
{
    (void)state;
    const double lo[2] = {0.0, 0.0}, hi[2] = {1.0, 1.0};
    double x0[2] = {1.0, 0.5}, steps[2] = {0.25, 0.25}, xb[2];
    fn_ctx c;
    ctx_init(&c, box_quadratic, 2);
    c.lower = lo;
    c.upper = hi;
    ht_mds_problem p = {2, batch_cb, &c, lo, hi};
    ht_mds_options o;
    ht_mds_options_default(&o);
    o.max_iterations = 1;
    assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, NULL, NULL, 0));
    assert_int_equal(3, c.first_batch_k);
    const double want[6] = {1.0, 0.5, 0.75, 0.5, 1.0, 0.75};
    for (int i = 0; i < 6; i++)
        assert_true(c.first_batch[i] == want[i]);
}

/* The result is the best point ever evaluated, also when the budget ends the
 * run mid-way and in the speculative mode, whose extra points may beat the
 * simplex. */
static void test_result_is_the_best_point_ever_evaluated(void **state)
{
    (void)state;
    double x0[3] = {-1.0, 0.0, 0.0}, steps[3] = {0.1, 0.1, 0.1}, xb[3];
    const size_t budgets[4] = {4, 37, 500, 5000};
    for (int mode = 0; mode < 2; mode++)
        for (int b = 0; b < 4; b++) {
            fn_ctx c;
            ctx_init(&c, mgh_helical, 3);
            ht_mds_options o;
            ht_mds_options_default(&o);
            o.mode = mode ? HT_MDS_SPECULATIVE : HT_MDS_SEQUENTIAL;
            o.max_evaluations = budgets[b];
            ht_mds_problem p = {3, batch_cb, &c, NULL, NULL};
            ht_mds_result r;
            assert_int_equal(HT_OK,
                             ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, &r, NULL, 0));
            assert_int_equal(HT_MDS_STOP_MAX_EVALUATIONS, r.stop);
            assert_true(r.evaluations + r.reused <= budgets[b]);
            /* it stopped because the next batch (n or 3n) did not fit */
            assert_true(r.evaluations + r.reused + (mode ? 9 : 3) > budgets[b]);
            assert_int_equal(r.evaluations, c.evals);
            assert_true(r.f_best == c.seen_min);
            assert_memory_equal(xb, c.seen_x, sizeof xb);
        }
}

/* f = (x_0 - 2)^2 + x_1^2 where x_0 <= 1 and NaN beyond: the NaN region is
 * treated like the barrier, so the search ends at (1, 0). */
static double nan_beyond_one(const double *x, size_t n)
{
    (void)n;
    if (x[0] > 1.0)
        return NAN;
    return (x[0] - 2.0) * (x[0] - 2.0) + x[1] * x[1];
}

static void test_nan_from_the_callback_counts_as_infeasible(void **state)
{
    (void)state;
    double x0[2] = {0.0, 0.3}, steps[2] = {0.3, 0.3}, xb[2];
    fn_ctx c;
    ctx_init(&c, nan_beyond_one, 2);
    ht_mds_problem p = {2, batch_cb, &c, NULL, NULL};
    ht_mds_result r;
    assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &r, NULL, 0));
    assert_true(isfinite(r.f_best));
    assert_true(xb[0] <= 1.0);
    assert_true(fabs(xb[0] - 1.0) <= 1e-7 && fabs(xb[1]) <= 1e-7);
    assert_true(fabs(r.f_best - 1.0) <= 1e-7);
}

static double always_nan(const double *x, size_t n)
{
    (void)x;
    (void)n;
    return NAN;
}

static void test_all_nan_start_simplex_is_infeasible(void **state)
{
    (void)state;
    double x0[2] = {0.0, 0.0}, steps[2] = {1.0, 1.0}, xb[2];
    fn_ctx c;
    ctx_init(&c, always_nan, 2);
    ht_mds_problem p = {2, batch_cb, &c, NULL, NULL};
    ht_mds_result r;
    assert_int_equal(HT_ERR_INFEASIBLE,
                     ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &r, NULL, 0));
    assert_int_equal(3, r.evaluations);
}

static void test_stopping_tests_fire_as_documented(void **state)
{
    (void)state;
    const size_t n = 5;
    double x0[5] = {0}, steps[5] = {0.5, 0.5, 0.5, 0.5, 0.5}, xb[5];
    ht_mds_problem p = {n, batch_cb, NULL, NULL, NULL};
    ht_mds_options o;
    ht_mds_result r;
    fn_ctx c;

    /* target: stops as soon as the best f <= f_target */
    ctx_init(&c, quadratic, n);
    p.user = &c;
    ht_mds_options_default(&o);
    o.f_target = 1e-3;
    assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, &r, NULL, 0));
    assert_int_equal(HT_MDS_STOP_TARGET, r.stop);
    assert_true(r.f_best <= 1e-3);

    /* size: exactly 2^(expansions - contractions), and the last iteration
     * (a contraction, the only step that shrinks) started above size_tol */
    ctx_init(&c, quadratic, n);
    ht_mds_options_default(&o);
    o.size_tol = 1e-5;
    assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, &r, NULL, 0));
    assert_int_equal(HT_MDS_STOP_SIZE, r.stop);
    assert_true(r.size_rel == ldexp(1.0, (int)r.expansions - (int)r.contractions));
    assert_true(r.size_rel <= 1e-5 && 2.0 * r.size_rel > 1e-5);

    /* f spread */
    ctx_init(&c, quadratic, n);
    ht_mds_options_default(&o);
    o.f_tol = 1e-6;
    assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, &r, NULL, 0));
    assert_int_equal(HT_MDS_STOP_F_SPREAD, r.stop);

    /* iterations */
    ctx_init(&c, quadratic, n);
    ht_mds_options_default(&o);
    o.max_iterations = 7;
    assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, &r, NULL, 0));
    assert_int_equal(HT_MDS_STOP_MAX_ITERATIONS, r.stop);
    assert_int_equal(7, r.iterations);
    assert_int_equal(n + 1 + 7 * 2 * n, r.evaluations + r.reused);

    assert_string_equal("none", ht_mds_stop_name(HT_MDS_STOP_NONE));
    assert_string_equal("target", ht_mds_stop_name(HT_MDS_STOP_TARGET));
    assert_string_equal("size", ht_mds_stop_name(HT_MDS_STOP_SIZE));
    assert_string_equal("f_spread", ht_mds_stop_name(HT_MDS_STOP_F_SPREAD));
    assert_string_equal("max_iterations", ht_mds_stop_name(HT_MDS_STOP_MAX_ITERATIONS));
    assert_string_equal("max_evaluations",
                        ht_mds_stop_name(HT_MDS_STOP_MAX_EVALUATIONS));
    assert_string_equal("unknown", ht_mds_stop_name((ht_mds_stop)99));
}

static void test_callback_error_aborts_with_the_best_so_far(void **state)
{
    (void)state;
    double x0[2] = {1.0, 1.0}, steps[2] = {0.1, 0.1}, xb[2];
    fn_ctx c;
    ctx_init(&c, mgh_beale, 2);
    c.fail_at_call = 6;
    ht_mds_problem p = {2, batch_cb, &c, NULL, NULL};
    ht_mds_result r;
    char err[256] = "";
    assert_int_equal(HT_ERR_CALLBACK,
                     ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &r, err, sizeof err));
    assert_non_null(strstr(err, "callback"));
    assert_int_equal(6, r.batches);
    assert_int_equal(HT_MDS_STOP_NONE, r.stop);
    assert_true(r.f_best == c.seen_min);
    assert_memory_equal(xb, c.seen_x, sizeof xb);
}

/* A caller's simplex equal to the right-angled one gives the same run. */
static void test_caller_simplex_matches_right_angled_start(void **state)
{
    (void)state;
    double x0[2] = {1.0, 1.0}, steps[2] = {0.1, 0.1}, xa[2], xs[2];
    double S[6] = {1.0, 1.0, 1.1, 1.0, 1.0, 1.1};
    ht_mds_result ra, rs;
    fn_ctx c;
    ctx_init(&c, mgh_beale, 2);
    ht_mds_problem p = {2, batch_cb, &c, NULL, NULL};
    assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xa, &ra, NULL, 0));
    ctx_init(&c, mgh_beale, 2);
    assert_int_equal(HT_OK, ht_mds_minimize_simplex(&p, S, NULL, NULL, 0, xs, &rs, NULL, 0));
    assert_int_equal(ra.evaluations, rs.evaluations);
    assert_true(ra.f_best == rs.f_best);
    assert_memory_equal(xa, xs, sizeof xa);
    assert_true(dist_inf(xs, (const double[]){3.0, 0.5}, 2) <= 1e-6);
}

/* With a caller workspace the search allocates nothing, by construction: the
 * interposed malloc counts zero calls. Without one it allocates once. */
static void test_run_with_workspace_allocates_nothing(void **state)
{
    (void)state;
#if MDS_COUNT_ALLOCS
    const size_t n = 5;
    double x0[5] = {0}, steps[5] = {0.5, 0.5, 0.5, 0.5, 0.5}, xb[5];
    for (int mode = 0; mode < 2; mode++) {
        ht_mds_options o;
        ht_mds_options_default(&o);
        o.mode = mode ? HT_MDS_SPECULATIVE : HT_MDS_SEQUENTIAL;
        size_t size = ht_mds_workspace_size(n, &o);
        assert_true(size > 0);
        double *work = malloc(size);
        assert_non_null(work);
        fn_ctx c;
        ctx_init(&c, quadratic, n);
        const double lo[5] = {-1, -1, -1, -1, -1}, hi[5] = {1, 1, 1, 1, 1};
        ht_mds_problem p = {n, batch_cb, &c, lo, hi};
        ht_mds_result r;
        size_t before = alloc_count;
        assert_int_equal(HT_OK,
                         ht_mds_minimize(&p, x0, steps, &o, work, size, xb, &r, NULL, 0));
        assert_int_equal(before, alloc_count);
        assert_true(r.evaluations > 100); /* a real run, with skipped points */
        ctx_init(&c, quadratic, n);
        before = alloc_count;
        assert_int_equal(HT_OK, ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, &r, NULL, 0));
        assert_int_equal(before + 1, alloc_count);
        free(work);
    }
#else
    skip();
#endif
}

static void test_misuse_gets_exact_statuses(void **state)
{
    (void)state;
    fn_ctx c;
    ctx_init(&c, quadratic, 2);
    double x0[2] = {0.0, 0.0}, steps[2] = {0.5, 0.5}, xb[2];
    const double lo[2] = {-1.0, -1.0}, hi[2] = {1.0, 1.0};
    ht_mds_problem p = {2, batch_cb, &c, NULL, NULL};
    ht_mds_options o;
    char err[256];

#define EXPECT(status, call, needle)                                           \
    do {                                                                       \
        err[0] = '\0';                                                         \
        assert_int_equal(status, call);                                        \
        assert_non_null(strstr(err, needle));                                  \
    } while (0)

    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(NULL, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "prob");
    p.n = 0;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "n is 0");
    p.n = 2;
    p.fn = NULL;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "callback");
    p.fn = batch_cb;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, NULL, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "x0");
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, NULL, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "steps");
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, NULL, NULL, err, sizeof err),
           "x_best");
    x0[1] = NAN;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "x0[1]");
    x0[1] = INFINITY;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "x0[1]");
    x0[1] = 0.0;
    steps[0] = 0.0;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "steps[0]");
    steps[0] = NAN;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "steps[0]");
    steps[0] = 0.5;

    /* bounds */
    p.lower = lo;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "upper");
    const double lo_bad[2] = {-1.0, 2.0};
    p.lower = lo_bad;
    p.upper = hi;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "lower[1]");
    p.lower = lo;
    x0[0] = 1.5;
    EXPECT(HT_ERR_INFEASIBLE,
           ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "x0[0]");
    x0[0] = 0.0;
    assert_int_equal(0, c.calls); /* nothing above reached the callback */

    /* options */
    ht_mds_options_default(&o);
    o.mode = (ht_mds_mode)7;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, NULL, err, sizeof err), "mode");
    ht_mds_options_default(&o);
    o.mu = 1.0;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, NULL, err, sizeof err), "mu");
    ht_mds_options_default(&o);
    o.theta = 1.0;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, NULL, err, sizeof err), "theta");
    ht_mds_options_default(&o);
    o.size_tol = -1.0;
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, NULL, err, sizeof err),
           "size_tol");
    ht_mds_options_default(&o);
    o.max_evaluations = 2; /* < n + 1 */
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, &o, NULL, 0, xb, NULL, err, sizeof err),
           "max_evaluations");

    /* workspace */
    assert_int_equal(0, ht_mds_workspace_size(0, NULL));
    assert_int_equal(0, ht_mds_workspace_size(SIZE_MAX / 2, NULL));
    size_t need = ht_mds_workspace_size(2, NULL);
    double work[256];
    assert_true(need <= sizeof work);
    EXPECT(HT_ERR_SIZE,
           ht_mds_minimize(&p, x0, steps, NULL, work, need - 1, xb, NULL, err, sizeof err),
           "work_size");
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize(&p, x0, steps, NULL, (char *)work + 1, need, xb, NULL, err,
                           sizeof err),
           "aligned");

    /* caller simplex */
    const double degenerate[6] = {0.0, 0.0, 0.5, 0.5, 0.25, 0.25};
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize_simplex(&p, degenerate, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "degenerate");
    const double outside[6] = {0.0, 0.0, 0.5, 0.0, 0.0, 1.5};
    EXPECT(HT_ERR_INFEASIBLE,
           ht_mds_minimize_simplex(&p, outside, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "vertex 2");
    const double nan_vertex[6] = {0.0, 0.0, NAN, 0.0, 0.0, 0.5};
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize_simplex(&p, nan_vertex, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "vertex 1");
    EXPECT(HT_ERR_INVALID_ARG,
           ht_mds_minimize_simplex(&p, NULL, NULL, NULL, 0, xb, NULL, err, sizeof err),
           "simplex");
    assert_int_equal(0, c.calls);
#undef EXPECT
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rosenbrock_reaches_1e10_in_120k_evals),
        cmocka_unit_test(test_beale_reaches_1e12_in_4k_evals),
        cmocka_unit_test(test_helical_valley_reaches_1e10_in_50k_evals),
        cmocka_unit_test(test_powell_singular_reaches_1e8_in_300k_evals),
        cmocka_unit_test(test_wood_reaches_1e10_in_200k_evals),
        cmocka_unit_test(test_ext_rosenbrock_8_reaches_1e6_in_1m_evals),
        cmocka_unit_test(test_ext_rosenbrock_20_reaches_1e2_in_2m_evals),
        cmocka_unit_test(test_ext_powell_8_reaches_1e6_in_160k_evals),
        cmocka_unit_test(test_ext_powell_20_reaches_1e6_in_1_2m_evals),
        cmocka_unit_test(test_trigonometric_10_reaches_its_local_min_in_16k_evals),
        cmocka_unit_test(test_speculative_and_sequential_reach_the_same_minimum),
        cmocka_unit_test(test_reuse_evaluates_fewer_points_on_the_same_search),
        cmocka_unit_test(test_minimum_on_a_bound_ends_on_the_bound),
        cmocka_unit_test(test_barrier_without_restarts_stalls_short_of_the_bound),
        cmocka_unit_test(test_bounded_rosenbrock_ends_on_the_bound_and_stays_inside),
        cmocka_unit_test(test_start_vertices_flip_inside_the_box),
        cmocka_unit_test(test_result_is_the_best_point_ever_evaluated),
        cmocka_unit_test(test_nan_from_the_callback_counts_as_infeasible),
        cmocka_unit_test(test_all_nan_start_simplex_is_infeasible),
        cmocka_unit_test(test_stopping_tests_fire_as_documented),
        cmocka_unit_test(test_callback_error_aborts_with_the_best_so_far),
        cmocka_unit_test(test_caller_simplex_matches_right_angled_start),
        cmocka_unit_test(test_run_with_workspace_allocates_nothing),
        cmocka_unit_test(test_misuse_gets_exact_statuses),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
