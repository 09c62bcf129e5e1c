/* Plain-C Meijster EDT: the same three passes as kernels/edt.cl, one line at
 * a time. The test oracle for the kernels and the fallback backend. */
#include <stdlib.h>
#include <string.h>

#include "util.h"
#include "volume.h"

/* Column pass along x, in place: 0 at features and VOL_EDT_INF elsewhere ->
 * squared 1D distance, VOL_EDT_INF on a line without features. */
static void pass_x(int32_t *line, int nx)
{
    int first = -1;
    for (int x = 0; x < nx; x++)
        if (line[x] == 0) {
            first = x;
            break;
        }
    if (first < 0)
        return;
    int32_t d = 0;
    for (int x = first + 1; x < nx; x++) {
        if (line[x] == 0)
            d = 0;
        else
            line[x] = ++d;
    }
    d = -1;
    for (int x = nx - 1; x >= 0; x--) {
        if (line[x] == 0) {
            d = 0;
            continue;
        }
        if (d >= 0)
            d++;
        int32_t v = (x < first) ? d : ((d >= 0 && d < line[x]) ? d : line[x]);
        line[x] = v * v;
    }
}

/* Lower envelope of the parabolas (u - i)^2 + h[i] over the finite h[i]
 * (Meijster's phase 2 with f and Sep), then the backward scan; h is a
 * contiguous copy of the line, the result goes to line[u * stride]. */
static void pass_envelope(const int32_t *h, int32_t *line, size_t stride, int n, int32_t *s,
                          int32_t *sh, int32_t *t)
{
    int q = -1;
    for (int u = 0; u < n; u++) {
        const int32_t hu = h[u];
        if (hu == VOL_EDT_INF)
            continue;
        while (q >= 0) {
            const int32_t a = t[q] - s[q], b = t[q] - u;
            if (a * a + sh[q] > b * b + hu)
                q--;
            else
                break;
        }
        if (q < 0) {
            q = 0;
            s[0] = u;
            sh[0] = hu;
            t[0] = 0;
        } else {
            const int32_t i = s[q];
            const int32_t w = 1 + (u * u - i * i + hu - sh[q]) / (2 * (u - i));
            if (w < n) {
                q++;
                s[q] = u;
                sh[q] = hu;
                t[q] = w;
            }
        }
    }
    if (q < 0)
        return; /* no site: the line stays VOL_EDT_INF */
    /* parabola q is the lowest on u = t[q] .. t[q+1]-1, and t[0] = 0 */
    for (int end = n; q >= 0; q--) {
        const int32_t sq = s[q], hq = sh[q];
        for (int u = t[q]; u < end; u++) {
            const int32_t a = u - sq;
            line[(size_t)u * stride] = a * a + hq;
        }
        end = t[q];
    }
}

ht_status vol_edt_reference(int32_t *g, int nx, int ny, int nz, int pitch)
{
    if (!g || nx < 1 || ny < 1 || nz < 1 || nx > VOL_MAX_SIDE || ny > VOL_MAX_SIDE ||
        nz > VOL_MAX_SIDE || pitch < nx)
        return HT_ERR_INVALID_ARG;
    const size_t row = (size_t)pitch, slice = (size_t)ny * row;
    const int n = ny > nz ? ny : nz;
    int32_t *buf = malloc((size_t)4 * (size_t)n * sizeof *buf);
    if (!buf)
        return HT_ERR_NO_MEMORY;
    int32_t *h = buf, *s = buf + n, *sh = buf + 2 * n, *t = buf + 3 * n;

    for (int z = 0; z < nz; z++)
        for (int y = 0; y < ny; y++)
            pass_x(g + z * slice + y * row, nx);
    /* Row pass along y, per column; neighbouring columns share cache lines. */
    for (int z = 0; z < nz; z++)
        for (int x = 0; x < nx; x++) {
            int32_t *line = g + z * slice + (size_t)x;
            for (int y = 0; y < ny; y++)
                h[y] = line[y * row];
            pass_envelope(h, line, row, ny, s, sh, t);
        }
    /* Depth pass along z on the row pass's result. */
    for (int y = 0; y < ny; y++)
        for (int x = 0; x < nx; x++) {
            int32_t *line = g + y * row + (size_t)x;
            for (int z = 0; z < nz; z++)
                h[z] = line[z * slice];
            pass_envelope(h, line, slice, nz, s, sh, t);
        }
    free(buf);
    return HT_OK;
}
