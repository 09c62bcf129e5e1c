/* Small helpers shared by every module: error text and aligned memory. */
#ifndef HT_UTIL_H
#define HT_UTIL_H

#include <stdarg.h>
#include <stddef.h>

#include "handtrack.h"

#if defined(__GNUC__) || defined(__clang__)
#define HT_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define HT_PRINTF(f, a)
#endif

/* Formats into err (when err and err_len are non-zero) and returns s, so a
 * caller can write `return ht_fail(err, len, HT_ERR_IO, "...", ...);`. */
ht_status ht_fail(char *err, size_t err_len, ht_status s, const char *fmt, ...)
    HT_PRINTF(4, 5);
ht_status ht_vfail(char *err, size_t err_len, ht_status s, const char *fmt,
                   va_list ap);

/* Memory aligned to `align` bytes (a power of two, >= sizeof(void *)),
 * size rounded up to a multiple of align. Free with ht_aligned_free(). */
void *ht_aligned_alloc(size_t align, size_t size);
void ht_aligned_free(void *p);

/* Text of an errno value into buf (strerror_r, so it is thread-safe, unlike
 * strerror); returns buf. */
const char *ht_strerror(int errnum, char *buf, size_t len);

/* The index of the smallest of v[0 .. n - 1] (n >= 1), the first of
 * equals. */
size_t ht_argmin(const double *v, size_t n);

/* min and max of two values that are not NaN, inlined: libm's fmin and
 * fmax are calls, which profiles of tracking found in the per-pose
 * geometry code. */
static inline double ht_min2(double a, double b)
{
    return b < a ? b : a;
}

static inline double ht_max2(double a, double b)
{
    return b > a ? b : a;
}

/* Monotonic clock in seconds. */
double ht_now_s(void);

#endif
