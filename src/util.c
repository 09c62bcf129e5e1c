#define _POSIX_C_SOURCE 200809L
#include "util.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

ht_status ht_vfail(char *err, size_t err_len, ht_status s, const char *fmt, va_list ap)
{
    if (err && err_len > 0)
        vsnprintf(err, err_len, fmt, ap);
    return s;
}

ht_status ht_fail(char *err, size_t err_len, ht_status s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    ht_vfail(err, err_len, s, fmt, ap);
    va_end(ap);
    return s;
}

void *ht_aligned_alloc(size_t align, size_t size)
{
    void *p = NULL;
    if (size == 0)
        size = align;
    size = (size + align - 1) / align * align;
    if (posix_memalign(&p, align, size) != 0)
        return NULL;
    return p;
}

void ht_aligned_free(void *p)
{
    free(p);
}

double ht_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

const char *ht_strerror(int errnum, char *buf, size_t len)
{
    if (!buf || len == 0)
        return "";
    if (strerror_r(errnum, buf, len) != 0)
        snprintf(buf, len, "error %d", errnum);
    return buf;
}

size_t ht_argmin(const double *v, size_t n)
{
    size_t best = 0;
    for (size_t i = 1; i < n; i++)
        if (v[i] < v[best])
            best = i;
    return best;
}
