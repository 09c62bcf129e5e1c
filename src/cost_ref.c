/* Plain-C costs: the volume lookups of F (the fallback without OpenCL and
 * the oracle of the kernel), and the exact baselines d1, d2 and the
 * silhouette cost. See cost.h for the definitions and the bounds. */
#include "cost.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "util.h"

/* ---- F: lookups ------------------------------------------------------- */

void cost_vparams_of(const vol_grid *g, cost_vparams *p)
{
    const int n[3] = {g->nx, g->ny, g->nz};
    for (int k = 0; k < 3; k++) {
        p->n[k] = n[k];
        p->lo[k] = (float)g->origin_mm[k];
        p->hi[k] = (float)(g->origin_mm[k] + g->voxel_mm * n[k]);
    }
    p->inv_voxel = (float)(1.0 / g->voxel_mm);
    p->pitch = g->pitch;
}

static int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

static inline float clampf(float v, float lo, float hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* Keep every operation here in step with kernels/cost.cl: same order, float,
 * no fused multiply-add (ISO C mode compiles with -ffp-contract=off; the
 * kernel says FP_CONTRACT OFF), no division. Grid coordinates are >= 0 after
 * the clamp, so truncation to int is their floor. */
static inline float lookup_p(const cost_vparams *p, const float *data, cost_lookup lk,
                             const float x[3])
{
    const float qx = clampf(x[0], p->lo[0], p->hi[0]);
    const float qy = clampf(x[1], p->lo[1], p->hi[1]);
    const float qz = clampf(x[2], p->lo[2], p->hi[2]);
    const float dx = x[0] - qx, dy = x[1] - qy, dz = x[2] - qz;
    const float out = sqrtf(dx * dx + dy * dy + dz * dz);
    const float gx = (qx - p->lo[0]) * p->inv_voxel;
    const float gy = (qy - p->lo[1]) * p->inv_voxel;
    const float gz = (qz - p->lo[2]) * p->inv_voxel;
    const size_t row = (size_t)p->pitch, slab = (size_t)p->pitch * (size_t)p->n[1];
    if (lk == COST_LOOKUP_NEAREST) {
        const int ix = clampi((int)gx, 0, p->n[0] - 1);
        const int iy = clampi((int)gy, 0, p->n[1] - 1);
        const int iz = clampi((int)gz, 0, p->n[2] - 1);
        return out + data[(size_t)iz * slab + (size_t)iy * row + (size_t)ix];
    }
    const float cx = clampf(gx - 0.5f, 0.0f, (float)(p->n[0] - 1));
    const float cy = clampf(gy - 0.5f, 0.0f, (float)(p->n[1] - 1));
    const float cz = clampf(gz - 0.5f, 0.0f, (float)(p->n[2] - 1));
    const int x0 = (int)cx, y0 = (int)cy, z0 = (int)cz;
    const int x1 = x0 + 1 < p->n[0] ? x0 + 1 : x0;
    const int y1 = y0 + 1 < p->n[1] ? y0 + 1 : y0;
    const int z1 = z0 + 1 < p->n[2] ? z0 + 1 : z0;
    const float tx = cx - (float)x0, ty = cy - (float)y0, tz = cz - (float)z0;
    const float *s0 = data + (size_t)z0 * slab, *s1 = data + (size_t)z1 * slab;
    const size_t r0 = (size_t)y0 * row, r1 = (size_t)y1 * row;
    const float c00 = s0[r0 + x0] + tx * (s0[r0 + x1] - s0[r0 + x0]);
    const float c10 = s0[r1 + x0] + tx * (s0[r1 + x1] - s0[r1 + x0]);
    const float c01 = s1[r0 + x0] + tx * (s1[r0 + x1] - s1[r0 + x0]);
    const float c11 = s1[r1 + x0] + tx * (s1[r1 + x1] - s1[r1 + x0]);
    const float c0 = c00 + ty * (c10 - c00);
    const float c1 = c01 + ty * (c11 - c01);
    return out + (c0 + tz * (c1 - c0));
}

float cost_lookup_ref(const vol_grid *g, const float *data, cost_lookup lk,
                      const float x[3])
{
    cost_vparams p;
    cost_vparams_of(g, &p);
    return lookup_p(&p, data, lk, x);
}

/* Model pixel: finite depth > 0 (NaN fails both tests). */
static int is_model(float z)
{
    return z > 0.0f && z < INFINITY;
}

typedef struct tile_view {
    const float *px; /* pixel (0, 0) of the tile */
    int w, h, pitch, u0, v0;
    float cx, cy, ifx, ify;
} tile_view;

static void tile_view_of(const cost_batch *b, size_t k, tile_view *t)
{
    const size_t col = k % (size_t)b->layout.cols, row = k / (size_t)b->layout.cols;
    t->w = b->roi.w;
    t->h = b->roi.h;
    t->pitch = b->layout.pitch;
    t->px = b->tiles + row * (size_t)b->roi.h * (size_t)b->layout.pitch + col * (size_t)b->roi.w;
    t->u0 = b->roi.u0;
    t->v0 = b->roi.v0;
    t->cx = (float)b->cam->cx;
    t->cy = (float)b->cam->cy;
    t->ifx = (float)(1.0 / b->cam->fx);
    t->ify = (float)(1.0 / b->cam->fy);
}

/* X = (u - cx) Z / fx, as the kernel computes it. */
static void back_project(const tile_view *t, int x, int y, float z, float p[3])
{
    p[0] = ((float)(t->u0 + x) - t->cx) * z * t->ifx;
    p[1] = ((float)(t->v0 + y) - t->cy) * z * t->ify;
    p[2] = z;
}

size_t cost_tile_points(const cost_batch *b, size_t k, float *xyz)
{
    tile_view t;
    tile_view_of(b, k, &t);
    size_t n = 0;
    for (int y = 0; y < t.h; y++) {
        const float *r = t.px + (size_t)y * (size_t)t.pitch;
        for (int x = 0; x < t.w; x++)
            if (is_model(r[x])) {
                back_project(&t, x, y, r[x], xyz + 3 * n);
                n++;
            }
    }
    return n;
}

void cost_f_tile_ref(const cost_batch *b, size_t k, const vol_grid *g, const float *data,
                     cost_lookup lk, double *sum, long *count)
{
    double unused;
    cost_fd_tile_ref(b, k, g, data, lk, NULL, 0.0f, sum, count, &unused);
}

float cost_data_term_ref(float zo, float zb, float tau_mm)
{
    const float v = tau_mm - fabsf(zo - zb);
    return v > 0.0f ? v : 0.0f;
}

void cost_fd_tile_ref(const cost_batch *b, size_t k, const vol_grid *g, const float *data,
                      cost_lookup lk, const uint16_t *depth, float tau_mm, double *sum,
                      long *count, double *data_sum)
{
    tile_view t;
    cost_vparams p;
    tile_view_of(b, k, &t);
    cost_vparams_of(g, &p);
    const size_t W = (size_t)b->cam->width;
    double s = 0, ds = 0;
    long c = 0;
    for (int y = 0; y < t.h; y++) {
        const float *r = t.px + (size_t)y * (size_t)t.pitch;
        const uint16_t *o = depth ? depth + (size_t)(t.v0 + y) * W + (size_t)t.u0 : NULL;
        for (int x = 0; x < t.w; x++)
            if (is_model(r[x])) {
                float q[3];
                back_project(&t, x, y, r[x], q);
                s += lookup_p(&p, data, lk, q);
                c++;
                if (o && o[x] > 0)
                    ds += cost_data_term_ref((float)o[x], r[x], tau_mm);
            }
    }
    *sum = s;
    *count = c;
    *data_sum = ds;
}

/* ---- the observed cloud for d1 and d2 --------------------------------- */

struct cost_cloud {
    size_t n;
    float *pts;        /* xyz, grouped by grid cell                   */
    size_t *start;     /* cells + 1 offsets (in points) into pts      */
    float *shuffled;   /* xyz in a fixed random order (Hausdorff)     */
    double lo[3];      /* grid corner                                 */
    double cell_mm, inv_cell;
    int g[3];          /* cells per axis                              */
};

/* xorshift64*: a fixed-seed generator for the Hausdorff orders. */
static uint64_t rng_next(uint64_t *s)
{
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ull;
}

static void shuffle_idx(size_t *idx, size_t n, uint64_t seed)
{
    uint64_t s = seed ? seed : 1;
    for (size_t i = 0; i < n; i++)
        idx[i] = i;
    for (size_t i = n; i > 1; i--) {
        size_t j = (size_t)(rng_next(&s) % i);
        size_t tmp = idx[i - 1];
        idx[i - 1] = idx[j];
        idx[j] = tmp;
    }
}

static int cell_axis(const cost_cloud *c, int k, double v)
{
    double f = floor((v - c->lo[k]) * c->inv_cell);
    if (!(f >= 0))
        return 0;
    if (f > c->g[k] - 1)
        return c->g[k] - 1;
    return (int)f;
}

static size_t cell_index(const cost_cloud *c, const int i[3])
{
    return ((size_t)i[2] * (size_t)c->g[1] + (size_t)i[1]) * (size_t)c->g[0] + (size_t)i[0];
}

/* Cells per axis: about CLOUD_POINTS_PER_CELL points per cell of the
 * bounding box (0.5 to 2 timed alike on the paper frame: the clouds are
 * surfaces, so occupied cells hold more), each
 * axis capped so that the grid stays small for thin or degenerate clouds. */
#define CLOUD_POINTS_PER_CELL 0.5
#define CLOUD_MAX_CELLS_AXIS 256

ht_status cost_cloud_create(const float *xyz, size_t n, cost_cloud **out, char *err,
                            size_t err_len)
{
    if (!out)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_cloud_create: out is NULL");
    *out = NULL;
    if (!xyz && n)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_cloud_create: points_xyz is NULL");
    size_t m = 0;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < n; i++) {
        const float *p = xyz + 3 * i;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]))
            continue;
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], p[k]);
            hi[k] = fmax(hi[k], p[k]);
        }
        m++;
    }
    if (m == 0)
        return ht_fail(err, err_len, HT_ERR_EMPTY,
                       "cost_cloud_create: the observed cloud has no finite point (of %zu)", n);
    cost_cloud *c = calloc(1, sizeof *c);
    if (!c)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "cost_cloud_create: out of memory");
    c->n = m;
    double ext = 0, vol = 1;
    for (int k = 0; k < 3; k++) {
        ext = fmax(ext, hi[k] - lo[k]);
        c->lo[k] = lo[k];
    }
    /* cell side from the box volume (a flat axis counts as 1/100 of the
     * largest extent) */
    for (int k = 0; k < 3; k++)
        vol *= fmax(hi[k] - lo[k], ext * 0.01 + 1e-3);
    c->cell_mm = fmax(cbrt(vol * CLOUD_POINTS_PER_CELL / (double)m), 1e-3);
    c->cell_mm = fmax(c->cell_mm, ext / (CLOUD_MAX_CELLS_AXIS - 2));
    size_t cells = 1;
    for (int k = 0; k < 3; k++) {
        c->g[k] = (int)floor((hi[k] - lo[k]) / c->cell_mm) + 1;
        cells *= (size_t)c->g[k];
    }
    c->inv_cell = 1.0 / c->cell_mm;
    c->pts = malloc(3 * m * sizeof *c->pts);
    c->shuffled = malloc(3 * m * sizeof *c->shuffled);
    c->start = calloc(cells + 1, sizeof *c->start);
    size_t *cell_of = malloc(m * sizeof *cell_of);
    size_t *idx = malloc(m * sizeof *idx);
    float *fin = malloc(3 * m * sizeof *fin);
    if (!c->pts || !c->shuffled || !c->start || !cell_of || !idx || !fin) {
        free(cell_of);
        free(idx);
        free(fin);
        cost_cloud_destroy(c);
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "cost_cloud_create: out of memory");
    }
    size_t j = 0;
    for (size_t i = 0; i < n; i++) {
        const float *p = xyz + 3 * i;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]))
            continue;
        memcpy(fin + 3 * j, p, 3 * sizeof *p);
        int ci[3];
        for (int k = 0; k < 3; k++)
            ci[k] = cell_axis(c, k, p[k]);
        cell_of[j] = cell_index(c, ci);
        c->start[cell_of[j] + 1]++;
        j++;
    }
    for (size_t i = 0; i < cells; i++)
        c->start[i + 1] += c->start[i];
    /* counting sort into cells; idx is the fill cursor per cell */
    size_t *cursor = idx;
    size_t *fill = calloc(cells, sizeof *fill);
    if (!fill) {
        free(cell_of);
        free(idx);
        free(fin);
        cost_cloud_destroy(c);
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "cost_cloud_create: out of memory");
    }
    for (size_t i = 0; i < m; i++) {
        size_t at = c->start[cell_of[i]] + fill[cell_of[i]]++;
        memcpy(c->pts + 3 * at, fin + 3 * i, 3 * sizeof *fin);
    }
    free(fill);
    shuffle_idx(cursor, m, 0x9e3779b97f4a7c15ull);
    for (size_t i = 0; i < m; i++)
        memcpy(c->shuffled + 3 * i, fin + 3 * cursor[i], 3 * sizeof *fin);
    free(cell_of);
    free(idx);
    free(fin);
    *out = c;
    return HT_OK;
}

void cost_cloud_destroy(cost_cloud *c)
{
    if (!c)
        return;
    free(c->pts);
    free(c->start);
    free(c->shuffled);
    free(c);
}

size_t cost_cloud_size(const cost_cloud *c)
{
    return c ? c->n : 0;
}

static double sq_dist(const float *a, const float *b)
{
    double dx = (double)a[0] - (double)b[0];
    double dy = (double)a[1] - (double)b[1];
    double dz = (double)a[2] - (double)b[2];
    return dx * dx + dy * dy + dz * dz;
}

static void scan_cell(const cost_cloud *c, int ix, int iy, int iz, const float x[3],
                      double *best)
{
    const int cell[3] = {ix, iy, iz};
    size_t id = cell_index(c, cell);
    double b = *best;
    for (size_t p = c->start[id]; p < c->start[id + 1]; p++) {
        double d = sq_dist(c->pts + 3 * p, x);
        if (d < b)
            b = d;
    }
    *best = b;
}

/* Exact nearest neighbour by rings of cells around x's (clamped) cell. After
 * ring r, every point not yet seen lies in a cell at Chebyshev index distance
 * > r, so at least `bound` away along one axis; stop once the best squared
 * distance is at most bound^2. The bound is shrunk by a little slack so that
 * a point rounded into a neighbouring cell cannot be missed. */
double cost_cloud_nearest_sq(const cost_cloud *c, const float x[3])
{
    int ci[3], rmax = 0;
    double xd[3];
    for (int k = 0; k < 3; k++) {
        xd[k] = x[k];
        ci[k] = cell_axis(c, k, xd[k]);
        int far = ci[k] > c->g[k] - 1 - ci[k] ? ci[k] : c->g[k] - 1 - ci[k];
        if (far > rmax)
            rmax = far;
    }
    const double slack = 1e-4 * c->cell_mm;
    double best = INFINITY;
    for (int r = 0; r <= rmax; r++) {
        int lo[3], hi[3];
        for (int k = 0; k < 3; k++) {
            lo[k] = ci[k] - r < 0 ? 0 : ci[k] - r;
            hi[k] = ci[k] + r > c->g[k] - 1 ? c->g[k] - 1 : ci[k] + r;
        }
        for (int iz = lo[2]; iz <= hi[2]; iz++) {
            int dz = abs(iz - ci[2]);
            for (int iy = lo[1]; iy <= hi[1]; iy++) {
                int dy = abs(iy - ci[1]);
            if (dz == r || dy == r) {
                for (int ix = lo[0]; ix <= hi[0]; ix++)
                    scan_cell(c, ix, iy, iz, x, &best);
            } else {
                /* inside the ring's cube only its two x faces are new */
                if (ci[0] - r >= 0)
                    scan_cell(c, ci[0] - r, iy, iz, x, &best);
                if (r > 0 && ci[0] + r <= c->g[0] - 1)
                    scan_cell(c, ci[0] + r, iy, iz, x, &best);
            }
        }
    }
        /* distance to the nearest unvisited cell */
        double bound = INFINITY;
        for (int k = 0; k < 3; k++) {
            if (ci[k] + r + 1 <= c->g[k] - 1) {
                double up = c->lo[k] + (ci[k] + r + 1) * c->cell_mm - xd[k];
                bound = fmin(bound, up);
            }
            if (ci[k] - r - 1 >= 0) {
                double down = xd[k] - (c->lo[k] + (ci[k] - r) * c->cell_mm);
                bound = fmin(bound, down);
            }
        }
        if (bound == INFINITY)
            break;
        bound -= slack;
        if (bound > 0 && best <= bound * bound)
            break;
    }
    return best;
}

const float *cost_cloud_points(const cost_cloud *c)
{
    return c ? c->pts : NULL;
}

double cost_d2_data_ref(const cost_cloud *b, const float *a, size_t na)
{
    if (!b || na == 0)
        return INFINITY;
    double m = 0;
    for (size_t i = 0; i < na; i++) {
        const double d = cost_cloud_nearest_sq(b, a + 3 * i);
        if (d > m)
            m = d;
    }
    return sqrt(m);
}

double cost_d1_ref(const cost_cloud *a, const float *b, size_t nb)
{
    if (nb == 0)
        return INFINITY;
    double s = 0;
    for (size_t i = 0; i < nb; i++)
        s += sqrt(cost_cloud_nearest_sq(a, b + 3 * i));
    return s / (double)nb;
}

/* Taha & Hanbury (2015), as scipy's directed_hausdorff: both sets in a
 * random order; the inner loop over A stops as soon as the running minimum
 * falls below the current maximum, since that b cannot raise the maximum. */
double cost_d2_ref(const cost_cloud *a, const float *b, size_t nb)
{
    if (nb == 0)
        return INFINITY;
    size_t *order = malloc(nb * sizeof *order);
    if (order)
        shuffle_idx(order, nb, 0x2545f4914f6cdd1dull);
    /* without memory for the order, B in its own order: slower, as exact */
    const size_t na = a->n;
    const float *pa = a->shuffled;
    double cmax = 0;
    for (size_t ii = 0; ii < nb; ii++) {
        const float *pb = b + 3 * (order ? order[ii] : ii);
        double cmin = INFINITY;
        int broke = 0;
        for (size_t j = 0; j < na; j++) {
            double d = sq_dist(pa + 3 * j, pb);
            if (d < cmax) {
                broke = 1;
                break;
            }
            if (d < cmin)
                cmin = d;
        }
        if (!broke && cmin > cmax)
            cmax = cmin;
    }
    free(order);
    return sqrt(cmax);
}

/* ---- silhouette --------------------------------------------------------- */

size_t cost_mask_count(const ht_camera *cam, const uint16_t *mask)
{
    size_t n = 0, all = (size_t)cam->width * (size_t)cam->height;
    for (size_t i = 0; i < all; i++)
        n += mask[i] > 0;
    return n;
}

double cost_silhouette_tile_ref(const cost_batch *b, size_t k, const uint16_t *mask,
                                size_t observed_total)
{
    tile_view t;
    tile_view_of(b, k, &t);
    const int W = b->cam->width, H = b->cam->height;
    size_t model = 0, both = 0;
    for (int y = 0; y < t.h; y++) {
        const float *r = t.px + (size_t)y * (size_t)t.pitch;
        const int v = t.v0 + y;
        for (int x = 0; x < t.w; x++) {
            const int u = t.u0 + x;
            int o = u >= 0 && u < W && v >= 0 && v < H && mask[(size_t)v * (size_t)W + (size_t)u] > 0;
            int m = is_model(r[x]);
            model += (size_t)m;
            both += (size_t)(m & o);
        }
    }
    return cost_silhouette_of(model, both, observed_total);
}

double cost_silhouette_of(size_t model, size_t both, size_t observed_total)
{
    if (model == 0)
        return INFINITY;
    /* |M xor O| = |M| + |O| - 2 |M and O|, |M or O| = |M| + |O| - |M and O|,
     * with O the whole observed mask, inside the ROI or not */
    double uni = (double)model + (double)observed_total - (double)both;
    double dis = uni - (double)both;
    return dis / uni;
}
