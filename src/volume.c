/* Distance volume: voxelization and the Meijster EDT, on OpenCL
 * (kernels/edt.cl) or with the plain-C reference (edt_ref.c). */
#include "volume.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "edt_cl.h"
#include "util.h"

struct vol_ctx {
    clx_ctx *cl; /* NULL: C backend */
    cl_program prog;
    cl_kernel k_fill, k_mark, k_pass_x, k_lines, k_lines_tile, k_lines_scratch, k_sites;
    int cpu; /* a CPU device: the passes on short site ranges take k_sites */
    int sites_max; /* the most sites k_sites holds: VOL_SITES_MAX on a CPU device */
    cl_mem buf; /* the volume: nz * ny * pitch 32-bit words */
    size_t buf_bytes;
    cl_mem index; /* feature voxel indices of the points */
    size_t index_bytes;
    cl_mem scratch; /* parabola stacks of lines longer than VOL_LINE_MAX */
    size_t scratch_bytes;
    vol_line_kernel line_kernel;
    int device_voxelize;
    unsigned fill_run; /* int4 a work-item of edt_fill (see kernels/edt.cl) */
    unsigned fill_run_default;
    cl_ulong max_alloc; /* CL_DEVICE_MAX_MEM_ALLOC_SIZE (0: not known) */

    int32_t *work; /* host grid of squared distances (C backend, host upload) */
    size_t work_cap;
    float *data; /* C backend's volume in mm */
    size_t data_cap;
    uint32_t *idx; /* host copy of the feature voxel indices */
    size_t idx_cap;

    vol_grid grid;
    int have; /* grid describes the volume in buf / data */
};

/* Work-group shapes, measured on PoCL (see tools/bench_edt.c). */
enum { LOCAL_X = 16, LOCAL_LINES = 32, MARK_LOCAL = 64, FILL_LOCAL_GPU = 64 };
/* int4 a work-item of edt_fill on a CPU device (16 KiB of stores) */
enum { FILL_RUN_CPU = 1024 };
/* Most bytes of global scratch for over-long lines at a time. */
#define SCRATCH_LIMIT ((size_t)64 << 20)

void vol_params_default(vol_params *p)
{
    if (!p)
        return;
    p->voxel_mm = 2.0;
    p->margin_mm = 30.0;
    p->max_voxels = (size_t)64 << 20;
}

int vol_pitch_for(int nx)
{
    int p = (nx + 15) / 16 * 16;
    if (p % 128 == 0)
        p += 16;
    return p;
}

const char *vol_backend_name(const vol_ctx *v)
{
    return v && v->cl ? "OpenCL" : "C";
}

void vol_set_line_kernel(vol_ctx *v, vol_line_kernel k)
{
    if (v && k >= VOL_LINES_AUTO && k <= VOL_LINES_SITES)
        v->line_kernel = k;
}

void vol_set_device_voxelize(vol_ctx *v, int on)
{
    if (v)
        v->device_voxelize = on != 0;
}

/* ------------------------------------------------------------------------ */
/* Create / destroy                                                         */
/* ------------------------------------------------------------------------ */

static ht_status make_kernel(vol_ctx *v, const char *name, cl_kernel *k, char *err,
                             size_t len)
{
    cl_int e;
    *k = clCreateKernel(v->prog, name, &e);
    if (!*k)
        return ht_fail(err, len, HT_ERR_OPENCL, "clCreateKernel(%s): %s (%d)", name,
                       clx_error_name(e), (int)e);
    return HT_OK;
}

void vol_set_fill_run(vol_ctx *v, unsigned run)
{
    if (v)
        v->fill_run = run ? run : v->fill_run_default;
}

ht_status vol_create(clx_ctx *cl, vol_ctx **out, char *err, size_t err_len)
{
    ht_status s;
    char opts[96];
    if (!out)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "vol_create: out is NULL");
    *out = NULL;
    vol_ctx *v = calloc(1, sizeof *v);
    if (!v)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "cannot allocate the volume context");
    v->cl = cl;
    v->line_kernel = VOL_LINES_AUTO;
    v->device_voxelize = 1;
    if (cl) {
        /* the sites kernel's private array (VOL_SITES_MAX int16, 8 KB) is
         * for a CPU device's stack; elsewhere it is built small, and used
         * only when forced (vol_set_line_kernel()) */
        cl_device_type type = 0;
        clGetDeviceInfo(cl->device, CL_DEVICE_TYPE, sizeof type, &type, NULL);
        v->cpu = (type & CL_DEVICE_TYPE_CPU) != 0;
        v->sites_max = v->cpu ? VOL_SITES_MAX : VOL_SITES_MAX_OTHER;
        snprintf(opts, sizeof opts, "-DEDT_LINE_MAX=%d -DEDT_SITES_MAX=%d", VOL_LINE_MAX,
                 v->sites_max);
        if ((s = clx_build(cl, ht_kernel_edt, opts, &v->prog, err, err_len)) != HT_OK ||
            (s = make_kernel(v, "edt_fill", &v->k_fill, err, err_len)) != HT_OK ||
            (s = make_kernel(v, "edt_mark", &v->k_mark, err, err_len)) != HT_OK ||
            (s = make_kernel(v, "edt_pass_x", &v->k_pass_x, err, err_len)) != HT_OK ||
            (s = make_kernel(v, "edt_pass_lines", &v->k_lines, err, err_len)) != HT_OK ||
            (s = make_kernel(v, "edt_pass_lines_tile", &v->k_lines_tile, err, err_len)) !=
                HT_OK ||
            (s = make_kernel(v, "edt_pass_lines_scratch", &v->k_lines_scratch, err,
                             err_len)) != HT_OK ||
            (s = make_kernel(v, "edt_pass_sites", &v->k_sites, err, err_len)) != HT_OK)
            goto fail;
        v->fill_run = v->fill_run_default = v->cpu ? FILL_RUN_CPU : 1;
        if (clGetDeviceInfo(cl->device, CL_DEVICE_MAX_MEM_ALLOC_SIZE, sizeof v->max_alloc,
                            &v->max_alloc, NULL) != CL_SUCCESS)
            v->max_alloc = 0;
    }
    *out = v;
    return HT_OK;
fail:
    vol_destroy(v);
    return s;
}

void vol_destroy(vol_ctx *v)
{
    if (!v)
        return;
    if (v->cl && v->cl->queue)
        clFinish(v->cl->queue);
    cl_kernel ks[] = {v->k_fill, v->k_mark, v->k_pass_x, v->k_lines, v->k_lines_tile,
                      v->k_lines_scratch, v->k_sites};
    for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++)
        if (ks[i])
            clReleaseKernel(ks[i]);
    if (v->prog)
        clReleaseProgram(v->prog);
    cl_mem ms[] = {v->buf, v->index, v->scratch};
    for (size_t i = 0; i < sizeof ms / sizeof ms[0]; i++)
        if (ms[i])
            clReleaseMemObject(ms[i]);
    ht_aligned_free(v->work);
    ht_aligned_free(v->data);
    free(v->idx);
    free(v);
}

/* ------------------------------------------------------------------------ */
/* Geometry                                                                 */
/* ------------------------------------------------------------------------ */

static int point_finite(const float *p)
{
    return isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]);
}

/* Sizes 1 .. VOL_MAX_SIDE, the voxel count within the cap, and the padded
 * grid addressable by 31-bit indices in the kernels. */
static ht_status check_size(int nx, int ny, int nz, double vx, double cap, char *err,
                            size_t len)
{
    const double count = (double)nx * ny * nz;
    if (nx > VOL_MAX_SIDE || ny > VOL_MAX_SIDE || nz > VOL_MAX_SIDE)
        return ht_fail(err, len, HT_ERR_SIZE,
                       "the volume box is %d x %d x %d voxels of %g mm; a side may have "
                       "at most %d voxels",
                       nx, ny, nz, vx, VOL_MAX_SIDE);
    if (count > cap)
        return ht_fail(err, len, HT_ERR_SIZE,
                       "the volume box is %d x %d x %d = %.0f voxels of %g mm, over the "
                       "cap of %.0f voxels (max_voxels); use larger voxels or a smaller "
                       "margin",
                       nx, ny, nz, count, vx, cap);
    if ((double)vol_pitch_for(nx) * ny * nz > 2147483647.0)
        return ht_fail(err, len, HT_ERR_SIZE,
                       "the volume box is %d x %d x %d voxels; with its row padding it "
                       "exceeds 2^31 voxels",
                       nx, ny, nz);
    return HT_OK;
}

/* Voxel count along one axis for a cloud extent. Done in double, and
 * returns VOL_MAX_SIDE + 1 for anything larger, so it cannot overflow. */
static int side_for(double lo, double hi, double margin, double voxel)
{
    const double n = floor((hi - lo + 2.0 * margin) / voxel) + 1.0;
    return n > VOL_MAX_SIDE ? VOL_MAX_SIDE + 1 : (int)n;
}

ht_status vol_layout(const float *pts, size_t n, const vol_params *p, vol_grid *g,
                     size_t *n_finite, char *err, size_t len)
{
    vol_params def;
    if (!p) {
        vol_params_default(&def);
        p = &def;
    }
    if (!g)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "vol_layout: grid is NULL");
    if (!isfinite(p->voxel_mm) || !(p->voxel_mm > 0))
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "voxel_mm %g must be finite and > 0", p->voxel_mm);
    if (!isfinite(p->margin_mm) || p->margin_mm < 0)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "margin_mm %g must be finite and >= 0", p->margin_mm);
    if (p->max_voxels == 0)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "max_voxels must be > 0");
    if (n == 0)
        return ht_fail(err, len, HT_ERR_EMPTY, "the point cloud is empty");
    if (!pts)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "points_xyz is NULL (%zu points)", n);
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    size_t used = 0;
    for (size_t i = 0; i < n; i++) {
        const float *q = pts + 3 * i;
        if (!point_finite(q))
            continue;
        used++;
        for (int k = 0; k < 3; k++) {
            if (q[k] < lo[k])
                lo[k] = q[k];
            if (q[k] > hi[k])
                hi[k] = q[k];
        }
    }
    if (used == 0)
        return ht_fail(err, len, HT_ERR_EMPTY,
                       "none of the %zu points of the cloud is finite", n);
    int side[3];
    for (int k = 0; k < 3; k++)
        side[k] = side_for(lo[k], hi[k], p->margin_mm, p->voxel_mm);
    ht_status s = check_size(side[0], side[1], side[2], p->voxel_mm, (double)p->max_voxels,
                             err, len);
    if (s != HT_OK)
        return s;
    g->nx = side[0];
    g->ny = side[1];
    g->nz = side[2];
    g->pitch = vol_pitch_for(g->nx);
    for (int k = 0; k < 3; k++)
        g->origin_mm[k] = lo[k] - p->margin_mm;
    g->voxel_mm = p->voxel_mm;
    if (n_finite)
        *n_finite = used;
    return HT_OK;
}

/* Voxel of a finite point along one axis, clamped into the box (the box
 * holds every point by construction; the clamp only guards rounding). */
static int cell(float c, double origin, double voxel, int n)
{
    double f = floor(((double)c - origin) / voxel);
    return f < 0 ? 0 : f >= n ? n - 1 : (int)f;
}

/* The voxel (x, y, z) of point q; 0 when q has a coordinate that is not
 * finite (such points mark nothing). */
static int voxel_of(const float *q, const vol_grid *g, int *x, int *y, int *z)
{
    if (!point_finite(q))
        return 0;
    *x = cell(q[0], g->origin_mm[0], g->voxel_mm, g->nx);
    *y = cell(q[1], g->origin_mm[1], g->voxel_mm, g->ny);
    *z = cell(q[2], g->origin_mm[2], g->voxel_mm, g->nz);
    return 1;
}

/* Rows y0..y1 of slices z0..z1: the box of the feature voxels in y and z
 * (empty when y0 > y1). */
typedef struct feature_box {
    int y0, y1, z0, z1;
} feature_box;

/* Padded linear indices of the feature voxels and their box; returns how
 * many. */
static size_t point_indices(const float *pts, size_t n, const vol_grid *g, uint32_t *idx,
                            feature_box *box)
{
    size_t m = 0;
    feature_box b = {g->ny, -1, g->nz, -1};
    for (size_t i = 0; i < n; i++) {
        int x, y, z;
        if (!voxel_of(pts + 3 * i, g, &x, &y, &z))
            continue;
        idx[m++] = (uint32_t)(((size_t)z * g->ny + y) * g->pitch + x);
        b.y0 = y < b.y0 ? y : b.y0;
        b.y1 = y > b.y1 ? y : b.y1;
        b.z0 = z < b.z0 ? z : b.z0;
        b.z1 = z > b.z1 ? z : b.z1;
    }
    *box = b;
    return m;
}

void vol_occupancy(const float *pts, size_t n, const vol_grid *g, uint8_t *occ)
{
    for (size_t i = 0; i < n; i++) {
        int x, y, z;
        if (!voxel_of(pts + 3 * i, g, &x, &y, &z))
            continue;
        occ[((size_t)z * g->ny + y) * g->nx + x] = 1;
    }
}

/* ------------------------------------------------------------------------ */
/* Host memory                                                              */
/* ------------------------------------------------------------------------ */

static ht_status reserve_host(void **p, size_t *cap, size_t count, size_t elem, char *err,
                              size_t len, const char *what)
{
    if (count <= *cap)
        return HT_OK;
    void *q = ht_aligned_alloc(128, count * elem);
    if (!q)
        return ht_fail(err, len, HT_ERR_NO_MEMORY, "cannot allocate %zu bytes for the %s",
                       count * elem, what);
    ht_aligned_free(*p);
    *p = q;
    *cap = count;
    return HT_OK;
}

static ht_status reserve_idx(vol_ctx *v, size_t count, char *err, size_t len)
{
    if (count <= v->idx_cap && v->idx)
        return HT_OK;
    uint32_t *q = malloc((count ? count : 1) * sizeof *q);
    if (!q)
        return ht_fail(err, len, HT_ERR_NO_MEMORY,
                       "cannot allocate the voxel indices of %zu points", count);
    free(v->idx);
    v->idx = q;
    v->idx_cap = count;
    return HT_OK;
}

static void fill_inf(int32_t *g, size_t count)
{
    for (size_t i = 0; i < count; i++)
        g[i] = VOL_EDT_INF;
}

/* Squared distances -> mm for the C backend; padding gets +infinity. */
static void to_mm(const int32_t *d2, float *mm, const vol_grid *g)
{
    const float vx = (float)g->voxel_mm;
    const size_t rows = (size_t)g->ny * g->nz;
    for (size_t r = 0; r < rows; r++) {
        const int32_t *src = d2 + r * g->pitch;
        float *dst = mm + r * g->pitch;
        for (int x = 0; x < g->nx; x++)
            dst[x] = src[x] == VOL_EDT_INF ? INFINITY : sqrtf((float)src[x]) * vx;
        for (int x = g->nx; x < g->pitch; x++)
            dst[x] = INFINITY;
    }
}

/* ------------------------------------------------------------------------ */
/* OpenCL                                                                   */
/* ------------------------------------------------------------------------ */

#define CL_TRY(call, what)                                                               \
    do {                                                                                 \
        cl_int e_ = (call);                                                              \
        if (e_ != CL_SUCCESS)                                                            \
            return ht_fail(err, len, HT_ERR_OPENCL, "%s: %s (%d)", what,                 \
                           clx_error_name(e_), (int)e_);                                 \
    } while (0)

size_t vol_buffer_bytes(size_t asked, unsigned long long max_alloc)
{
    const size_t more = asked + asked / 4;
    if (max_alloc == 0 || more <= max_alloc)
        return more;
    return asked > max_alloc ? asked : (size_t)max_alloc;
}

static ht_status reserve_dev(vol_ctx *v, cl_mem *m, size_t *cap, size_t bytes, char *err,
                             size_t len, const char *what)
{
    cl_int e;
    if (bytes <= *cap && *m)
        return HT_OK;
    if (*m)
        clReleaseMemObject(*m);
    *m = NULL;
    *cap = 0;
    /* the fill of a fresh 3 MB volume took 3-5 ms on PoCL against 0.4-0.7
     * ms in place */
    bytes = vol_buffer_bytes(bytes, v->max_alloc);
    *m = clCreateBuffer(v->cl->context, CL_MEM_READ_WRITE, bytes ? bytes : 4, NULL, &e);
    if (!*m)
        return ht_fail(err, len, HT_ERR_OPENCL, "clCreateBuffer(%s, %zu bytes): %s (%d)",
                       what, bytes, clx_error_name(e), (int)e);
    *cap = bytes;
    return HT_OK;
}

static size_t round_up(size_t n, size_t m)
{
    return (n + m - 1) / m * m;
}

static ht_status run2(vol_ctx *v, cl_kernel k, size_t g0, size_t g1, size_t l0,
                      const char *name, char *err, size_t len)
{
    const size_t gs[2] = {round_up(g0, l0), g1}, ls[2] = {l0, 1};
    CL_TRY(clEnqueueNDRangeKernel(v->cl->queue, k, 2, NULL, gs, ls, 0, NULL, NULL), name);
    return HT_OK;
}

static ht_status set_line_args(cl_kernel k, cl_mem buf, int na, int nb, int b_stride, int n,
                               int stride, float voxel_mm, char *err, size_t len)
{
    CL_TRY(clSetKernelArg(k, 0, sizeof(cl_mem), &buf), "clSetKernelArg");
    CL_TRY(clSetKernelArg(k, 1, sizeof(int), &na), "clSetKernelArg");
    CL_TRY(clSetKernelArg(k, 2, sizeof(int), &nb), "clSetKernelArg");
    CL_TRY(clSetKernelArg(k, 3, sizeof(int), &b_stride), "clSetKernelArg");
    CL_TRY(clSetKernelArg(k, 4, sizeof(int), &n), "clSetKernelArg");
    CL_TRY(clSetKernelArg(k, 5, sizeof(int), &stride), "clSetKernelArg");
    CL_TRY(clSetKernelArg(k, 6, sizeof(float), &voxel_mm), "clSetKernelArg");
    return HT_OK;
}

/* The pass on 16 lines at once over the sites s0 .. s1 (edt_pass_sites). */
static ht_status run_sites(vol_ctx *v, int na, int nb, int b_lo, int b_stride, int n,
                           int stride, float voxel_mm, int s0, int s1, char *err, size_t len)
{
    cl_kernel k = v->k_sites;
    ht_status s = set_line_args(k, v->buf, na, nb, b_stride, n, stride, voxel_mm, err, len);
    if (s != HT_OK)
        return s;
    CL_TRY(clSetKernelArg(k, 7, sizeof(int), &b_lo), "clSetKernelArg");
    CL_TRY(clSetKernelArg(k, 8, sizeof(int), &s0), "clSetKernelArg");
    CL_TRY(clSetKernelArg(k, 9, sizeof(int), &s1), "clSetKernelArg");
    /* one work-item a work-group on a CPU device, as the ray caster */
    const size_t gs[2] = {(size_t)(na + 15) / 16, (size_t)(nb - b_lo)}, ls[2] = {1, 1};
    CL_TRY(clEnqueueNDRangeKernel(v->cl->queue, k, 2, NULL, gs, ls, 0, NULL, NULL),
           "edt_pass_sites");
    return HT_OK;
}

/* One line pass (rows or depth) over lines a + b * b_stride, for b = b_lo ..
 * nb - 1, whose sites (values below EDT_INF) all lie in s0 .. s1 (none when
 * s0 > s1). */
static ht_status run_lines(vol_ctx *v, int na, int nb, int b_lo, int b_stride, int n,
                           int stride, float voxel_mm, int s0, int s1, char *err, size_t len)
{
    ht_status s;
    const int fits_sites = s0 <= s1 && s1 - s0 < v->sites_max && n <= VOL_SITES_LINE_MAX;
    if (fits_sites && ((v->line_kernel == VOL_LINES_AUTO && v->cpu) ||
                       v->line_kernel == VOL_LINES_SITES))
        return run_sites(v, na, nb, b_lo, b_stride, n, stride, voxel_mm, s0, s1, err, len);
    const size_t tile_bytes = (size_t)LOCAL_LINES * (size_t)n * sizeof(cl_int);
    const int fits_private = n <= VOL_LINE_MAX;
    const int fits_tile = fits_private && tile_bytes <= v->cl->local_mem_bytes &&
                          LOCAL_LINES <= v->cl->max_work_group;
    /* SITES that does not fit: as AUTO on another device */
    const vol_line_kernel want =
        v->line_kernel == VOL_LINES_SITES ? VOL_LINES_AUTO : v->line_kernel;
    if (fits_tile && (want == VOL_LINES_AUTO || want == VOL_LINES_TILE)) {
        cl_kernel k = v->k_lines_tile;
        if ((s = set_line_args(k, v->buf, na, nb, b_stride, n, stride, voxel_mm, err, len)) !=
            HT_OK)
            return s;
        CL_TRY(clSetKernelArg(k, 7, sizeof(int), &b_lo), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 8, tile_bytes, NULL), "clSetKernelArg(tile)");
        return run2(v, k, (size_t)na, (size_t)(nb - b_lo), LOCAL_LINES, "edt_pass_lines_tile",
                    err, len);
    }
    if (fits_private && want != VOL_LINES_SCRATCH) {
        cl_kernel k = v->k_lines;
        if ((s = set_line_args(k, v->buf, na, nb, b_stride, n, stride, voxel_mm, err, len)) !=
            HT_OK)
            return s;
        CL_TRY(clSetKernelArg(k, 7, sizeof(int), &b_lo), "clSetKernelArg");
        return run2(v, k, (size_t)na, (size_t)(nb - b_lo), LOCAL_LINES, "edt_pass_lines", err,
                    len);
    }
    /* Over-long lines: stacks in global scratch, a chunk of b at a time. */
    const size_t per_b = (size_t)na * 3 * (size_t)n * sizeof(int32_t);
    size_t chunk = SCRATCH_LIMIT / per_b;
    if (chunk < 1)
        chunk = 1;
    if (chunk > (size_t)(nb - b_lo))
        chunk = (size_t)(nb - b_lo);
    if ((s = reserve_dev(v, &v->scratch, &v->scratch_bytes, chunk * per_b, err, len,
                         "EDT scratch")) != HT_OK)
        return s;
    cl_kernel k = v->k_lines_scratch;
    if ((s = set_line_args(k, v->buf, na, nb, b_stride, n, stride, voxel_mm, err, len)) != HT_OK)
        return s;
    CL_TRY(clSetKernelArg(k, 7, sizeof(cl_mem), &v->scratch), "clSetKernelArg");
    for (size_t b0 = (size_t)b_lo; b0 < (size_t)nb; b0 += chunk) {
        const int b0i = (int)b0;
        const size_t nbc = (size_t)nb - b0 < chunk ? (size_t)nb - b0 : chunk;
        CL_TRY(clSetKernelArg(k, 8, sizeof(int), &b0i), "clSetKernelArg");
        if ((s = run2(v, k, (size_t)na, nbc, LOCAL_LINES, "edt_pass_lines_scratch", err,
                      len)) != HT_OK)
            return s;
    }
    return HT_OK;
}

/* The three passes on v->buf, which holds 0 / VOL_EDT_INF. voxel_mm > 0:
 * the result in mm (float bits), else squared voxel distances. Rows and
 * slices outside the feature box hold no feature: the column and row passes
 * leave them alone (they stay VOL_EDT_INF until the depth pass). */
static ht_status run_passes(vol_ctx *v, int nx, int ny, int nz, int pitch, float voxel_mm,
                            const feature_box *box, char *err, size_t len)
{
    ht_status s;
    if (box->y0 <= box->y1) {
        cl_kernel k = v->k_pass_x;
        CL_TRY(clSetKernelArg(k, 0, sizeof(cl_mem), &v->buf), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 1, sizeof(int), &nx), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 2, sizeof(int), &ny), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 3, sizeof(int), &box->y0), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 4, sizeof(int), &box->y1), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 5, sizeof(int), &box->z0), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 6, sizeof(int), &box->z1), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 7, sizeof(int), &pitch), "clSetKernelArg");
        if ((s = run2(v, k, (size_t)(box->y1 - box->y0 + 1), (size_t)(box->z1 - box->z0 + 1),
                      LOCAL_X, "edt_pass_x", err, len)) != HT_OK)
            return s;
        /* rows: line (x, z) = x + z * ny * pitch, step pitch, z = z0 .. z1 */
        if ((s = run_lines(v, nx, box->z1 + 1, box->z0, ny * pitch, ny, pitch, 0.0f, box->y0,
                           box->y1, err, len)) != HT_OK)
            return s;
    }
    /* depth: line (x, y) = x + y * pitch, step ny * pitch, every y */
    return run_lines(v, nx, ny, 0, pitch, nz, ny * pitch, voxel_mm, box->z0, box->z1, err,
                     len);
}

static ht_status build_opencl(vol_ctx *v, const vol_grid *g, size_t m,
                              const feature_box *box, char *err, size_t len)
{
    ht_status s;
    const size_t words = (size_t)g->nz * g->ny * g->pitch;
    if ((s = reserve_dev(v, &v->buf, &v->buf_bytes, words * 4, err, len, "volume")) !=
        HT_OK)
        return s;
    if (v->device_voxelize) {
        const cl_uint mu = (cl_uint)m;
        if ((s = reserve_dev(v, &v->index, &v->index_bytes, m * 4, err, len,
                             "voxel indices")) != HT_OK)
            return s;
        const cl_uint n4 = (cl_uint)(words / 4), run = v->fill_run; /* pitch % 16 == 0 */
        const size_t fl = run > 1 ? 1 : FILL_LOCAL_GPU, fg = round_up((n4 + run - 1) / run, fl);
        CL_TRY(clSetKernelArg(v->k_fill, 0, sizeof(cl_mem), &v->buf), "clSetKernelArg");
        CL_TRY(clSetKernelArg(v->k_fill, 1, sizeof(cl_uint), &n4), "clSetKernelArg");
        CL_TRY(clSetKernelArg(v->k_fill, 2, sizeof(cl_uint), &run), "clSetKernelArg");
        CL_TRY(clEnqueueNDRangeKernel(v->cl->queue, v->k_fill, 1, NULL, &fg, &fl, 0, NULL, NULL),
               "edt_fill");
        /* blocking: v->idx is rewritten by the next build */
        CL_TRY(clEnqueueWriteBuffer(v->cl->queue, v->index, CL_TRUE, 0, m * 4, v->idx, 0,
                                    NULL, NULL),
               "clEnqueueWriteBuffer(voxel indices)");
        cl_kernel k = v->k_mark;
        CL_TRY(clSetKernelArg(k, 0, sizeof(cl_mem), &v->buf), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 1, sizeof(cl_mem), &v->index), "clSetKernelArg");
        CL_TRY(clSetKernelArg(k, 2, sizeof(cl_uint), &mu), "clSetKernelArg");
        const size_t gs = round_up(m, MARK_LOCAL), ls = MARK_LOCAL;
        CL_TRY(clEnqueueNDRangeKernel(v->cl->queue, k, 1, NULL, &gs, &ls, 0, NULL, NULL),
               "edt_mark");
    } else {
        if ((s = reserve_host((void **)&v->work, &v->work_cap, words, sizeof(int32_t), err,
                              len, "EDT grid")) != HT_OK)
            return s;
        fill_inf(v->work, words);
        for (size_t i = 0; i < m; i++)
            v->work[v->idx[i]] = 0;
        CL_TRY(clEnqueueWriteBuffer(v->cl->queue, v->buf, CL_TRUE, 0, words * 4, v->work, 0,
                                    NULL, NULL),
               "clEnqueueWriteBuffer(volume)");
    }
    return run_passes(v, g->nx, g->ny, g->nz, g->pitch, (float)g->voxel_mm, box, err, len);
}

/* ------------------------------------------------------------------------ */
/* Entry points                                                             */
/* ------------------------------------------------------------------------ */

ht_status vol_build(vol_ctx *v, const float *pts, size_t n, const vol_params *p,
                    vol_grid *grid, char *err, size_t len)
{
    vol_grid g;
    size_t used = 0;
    ht_status s;
    if (!v)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "vol_build: context is NULL");
    v->have = 0;
    if ((s = vol_layout(pts, n, p, &g, &used, err, len)) != HT_OK)
        return s;
    if ((s = reserve_idx(v, used, err, len)) != HT_OK)
        return s;
    feature_box box;
    const size_t m = point_indices(pts, n, &g, v->idx, &box);
    const size_t words = (size_t)g.nz * g.ny * g.pitch;
    if (v->cl) {
        if ((s = build_opencl(v, &g, m, &box, err, len)) != HT_OK)
            return s;
    } else {
        if ((s = reserve_host((void **)&v->work, &v->work_cap, words, sizeof(int32_t), err,
                              len, "EDT grid")) != HT_OK ||
            (s = reserve_host((void **)&v->data, &v->data_cap, words, sizeof(float), err,
                              len, "distance volume")) != HT_OK)
            return s;
        fill_inf(v->work, words);
        for (size_t i = 0; i < m; i++)
            v->work[v->idx[i]] = 0;
        if ((s = vol_edt_reference(v->work, g.nx, g.ny, g.nz, g.pitch)) != HT_OK)
            return ht_fail(err, len, s, "vol_edt_reference: %s", ht_status_string(s));
        to_mm(v->work, v->data, &g);
    }
    v->grid = g;
    v->have = 1;
    if (grid)
        *grid = g;
    return HT_OK;
}

ht_status vol_finish(vol_ctx *v, char *err, size_t len)
{
    if (!v)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "vol_finish: context is NULL");
    if (v->cl) {
        const cl_int rc = clFinish(v->cl->queue);
        if (rc != CL_SUCCESS)
            return ht_fail(err, len, HT_ERR_OPENCL, "vol_finish: clFinish failed: %s (%d)",
                           clx_error_name(rc), (int)rc);
    }
    return HT_OK;
}

ht_status vol_read(vol_ctx *v, float *dst, char *err, size_t len)
{
    if (!v || !dst)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "vol_read: %s is NULL",
                       v ? "dst" : "context");
    if (!v->have)
        return ht_fail(err, len, HT_ERR_STATE, "vol_read: no volume has been built");
    const vol_grid *g = &v->grid;
    if (v->cl) {
        const size_t origin[3] = {0, 0, 0};
        const size_t region[3] = {(size_t)g->nx * 4, (size_t)g->ny, (size_t)g->nz};
        CL_TRY(clEnqueueReadBufferRect(v->cl->queue, v->buf, CL_TRUE, origin, origin, region,
                                       (size_t)g->pitch * 4, (size_t)g->pitch * g->ny * 4,
                                       (size_t)g->nx * 4, (size_t)g->nx * g->ny * 4, dst, 0,
                                       NULL, NULL),
               "clEnqueueReadBufferRect(volume)");
        return HT_OK;
    }
    const size_t rows = (size_t)g->ny * g->nz;
    for (size_t r = 0; r < rows; r++)
        memcpy(dst + r * g->nx, v->data + r * g->pitch, (size_t)g->nx * sizeof(float));
    return HT_OK;
}

ht_status vol_keep_last(vol_ctx *v, vol_kept *out, char *err, size_t len)
{
    if (!v || !out)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "vol_keep_last: NULL argument");
    memset(out, 0, sizeof *out);
    if (!v->have)
        return ht_fail(err, len, HT_ERR_STATE, "vol_keep_last: no volume has been built");
    const vol_grid *g = &v->grid;
    const size_t bytes = (size_t)g->pitch * (size_t)g->ny * (size_t)g->nz * sizeof(float);
    out->grid = *g;
    if (v->cl) {
        cl_int rc;
        out->device = clCreateBuffer(v->cl->context, CL_MEM_READ_ONLY, bytes, NULL, &rc);
        if (rc != CL_SUCCESS) {
            out->device = NULL;
            return ht_fail(err, len, HT_ERR_OPENCL, "vol_keep_last: clCreateBuffer: %s (%d)",
                           clx_error_name(rc), (int)rc);
        }
        rc = clEnqueueCopyBuffer(v->cl->queue, v->buf, out->device, 0, 0, bytes, 0, NULL, NULL);
        if (rc != CL_SUCCESS) {
            vol_kept_release(out);
            return ht_fail(err, len, HT_ERR_OPENCL, "vol_keep_last: clEnqueueCopyBuffer: %s (%d)",
                           clx_error_name(rc), (int)rc);
        }
        return HT_OK;
    }
    out->host = malloc(bytes);
    if (!out->host)
        return ht_fail(err, len, HT_ERR_NO_MEMORY, "vol_keep_last: out of memory for %zu bytes",
                       bytes);
    memcpy(out->host, v->data, bytes);
    return HT_OK;
}

void vol_kept_release(vol_kept *k)
{
    if (!k)
        return;
    if (k->device)
        clReleaseMemObject(k->device);
    free(k->host);
    memset(k, 0, sizeof *k);
}

cl_mem vol_device_buffer(const vol_ctx *v)
{
    return v && v->have && v->cl ? v->buf : NULL;
}

const float *vol_host_data(const vol_ctx *v)
{
    return v && v->have && !v->cl ? v->data : NULL;
}

const vol_grid *vol_last_grid(const vol_ctx *v)
{
    return v && v->have ? &v->grid : NULL;
}

ht_status vol_edt_squared(vol_ctx *v, const uint8_t *occ, int nx, int ny, int nz,
                          int32_t *d2, char *err, size_t len)
{
    ht_status s;
    if (!v || !occ || !d2)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "vol_edt_squared: %s is NULL",
                       !v ? "context" : !occ ? "occ" : "d2");
    if (nx < 1 || ny < 1 || nz < 1)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "vol_edt_squared: size %d x %d x %d is not positive", nx, ny, nz);
    if ((s = check_size(nx, ny, nz, 1.0, 2147483647.0, err, len)) != HT_OK)
        return s;
    v->have = 0;
    const int pitch = vol_pitch_for(nx);
    const size_t words = (size_t)nz * ny * pitch;
    if ((s = reserve_host((void **)&v->work, &v->work_cap, words, sizeof(int32_t), err, len,
                          "EDT grid")) != HT_OK)
        return s;
    fill_inf(v->work, words);
    feature_box box = {ny, -1, nz, -1};
    for (size_t r = 0; r < (size_t)ny * nz; r++)
        for (int x = 0; x < nx; x++)
            if (occ[r * nx + x]) {
                v->work[r * pitch + x] = 0;
                const int y = (int)(r % (size_t)ny), z = (int)(r / (size_t)ny);
                box.y0 = y < box.y0 ? y : box.y0;
                box.y1 = y > box.y1 ? y : box.y1;
                box.z0 = z < box.z0 ? z : box.z0;
                box.z1 = z > box.z1 ? z : box.z1;
            }
    if (!v->cl) {
        if ((s = vol_edt_reference(v->work, nx, ny, nz, pitch)) != HT_OK)
            return ht_fail(err, len, s, "vol_edt_reference: %s", ht_status_string(s));
        for (size_t r = 0; r < (size_t)ny * nz; r++)
            memcpy(d2 + r * nx, v->work + r * pitch, (size_t)nx * sizeof *d2);
        return HT_OK;
    }
    if ((s = reserve_dev(v, &v->buf, &v->buf_bytes, words * 4, err, len, "volume")) != HT_OK)
        return s;
    CL_TRY(clEnqueueWriteBuffer(v->cl->queue, v->buf, CL_TRUE, 0, words * 4, v->work, 0,
                                NULL, NULL),
           "clEnqueueWriteBuffer(volume)");
    if ((s = run_passes(v, nx, ny, nz, pitch, 0.0f, &box, err, len)) != HT_OK)
        return s;
    const size_t origin[3] = {0, 0, 0};
    const size_t region[3] = {(size_t)nx * 4, (size_t)ny, (size_t)nz};
    CL_TRY(clEnqueueReadBufferRect(v->cl->queue, v->buf, CL_TRUE, origin, origin, region,
                                   (size_t)pitch * 4, (size_t)pitch * ny * 4, (size_t)nx * 4,
                                   (size_t)nx * ny * 4, d2, 0, NULL, NULL),
           "clEnqueueReadBufferRect(EDT)");
    return HT_OK;
}
