/* The cost stage: the tile buffer, the batched F kernel and the dispatch to
 * the plain-C costs (cost_ref.c). See cost.h. */
#include "cost.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "cost_cl.h"   /* kernels/cost.cl as ht_kernel_cost (build tree) */
#include "lookup_cl.h" /* kernels/lookup.cl as ht_kernel_lookup */
#include "util.h"

struct cost_ctx {
    clx_ctx *cl; /* borrowed; NULL for the C backend */
    size_t max_batch, tile_floats;
    float *tiles; /* COST_TILE_ALIGN-aligned, tile_floats */
    /* OpenCL */
    cl_program prog;
    cl_kernel k_nearest, k_trilinear, k_fd;
    cl_mem parts_mem; /* max_batch * wg_max partials: (sum, count bits, data sum, 0) */
    size_t wg;     /* work-items per pose, a power of two */
    size_t wg_max; /* the most the device and kernels allow */
    /* results and scratch */
    cl_float4 *parts; /* the partials read back, max_batch * wg_max */
    double *sums;
    long *counts;
    double *data_sums;
    int have_last, have_last_data;
    /* the two-sided cost: C = F + weight * D, D truncated at tau_mm */
    double fd_weight, fd_tau_mm;
    float *scratch; /* back-projected model cloud, 3 * scratch_pts */
    size_t scratch_pts;
};

void cost_destroy(cost_ctx *c)
{
    if (!c)
        return;
    if (c->parts_mem)
        clReleaseMemObject(c->parts_mem);
    if (c->k_nearest)
        clReleaseKernel(c->k_nearest);
    if (c->k_trilinear)
        clReleaseKernel(c->k_trilinear);
    if (c->k_fd)
        clReleaseKernel(c->k_fd);
    if (c->prog)
        clReleaseProgram(c->prog);
    ht_aligned_free(c->tiles);
    free(c->parts);
    free(c->sums);
    free(c->counts);
    free(c->data_sums);
    free(c->scratch);
    free(c);
}

/* Largest power of two <= v (v >= 1). */
static size_t pow2_floor(size_t v)
{
    size_t p = 1;
    while (p * 2 <= v)
        p *= 2;
    return p;
}

/* Work-items per pose (one work-group per pose): COST_WG_DEFAULT, each
 * reducing a block of whole tile rows; fewer if the device or the kernel
 * allows fewer. cost_set_work_group() may pick up to COST_WG_MAX. */
#define COST_WG_MAX 256
#define COST_WG_DEFAULT 16

static ht_status setup_cl(cost_ctx *c, char *err, size_t err_len)
{
    clx_ctx *cl = c->cl;
    cl_int rc;
    const char *const src[2] = {ht_kernel_lookup, ht_kernel_cost};
    ht_status s = clx_build_sources(cl, src, 2, "-cl-std=CL1.2", &c->prog, err, err_len);
    if (s != HT_OK)
        return s;
    c->k_nearest = clCreateKernel(c->prog, "cost_f_nearest", &rc);
    if (rc != CL_SUCCESS)
        return clx_fail(err, err_len, "clCreateKernel(cost_f_nearest)", rc);
    c->k_trilinear = clCreateKernel(c->prog, "cost_f_trilinear", &rc);
    if (rc != CL_SUCCESS)
        return clx_fail(err, err_len, "clCreateKernel(cost_f_trilinear)", rc);
    c->k_fd = clCreateKernel(c->prog, "cost_fd_trilinear", &rc);
    if (rc != CL_SUCCESS)
        return clx_fail(err, err_len, "clCreateKernel(cost_fd_trilinear)", rc);
    size_t wg = COST_WG_MAX;
    if (cl->max_work_group && cl->max_work_group < wg)
        wg = cl->max_work_group;
    cl_kernel ks[3] = {c->k_nearest, c->k_trilinear, c->k_fd};
    for (int i = 0; i < 3; i++) {
        size_t kwg = 0;
        rc = clGetKernelWorkGroupInfo(ks[i], cl->device, CL_KERNEL_WORK_GROUP_SIZE,
                                      sizeof kwg, &kwg, NULL);
        if (rc != CL_SUCCESS)
            return clx_fail(err, err_len, "clGetKernelWorkGroupInfo", rc);
        if (kwg && kwg < wg)
            wg = kwg;
    }
    c->wg_max = pow2_floor(wg ? wg : 1);
    c->wg = c->wg_max < COST_WG_DEFAULT ? c->wg_max : COST_WG_DEFAULT;
    const size_t parts = c->max_batch * c->wg_max;
    c->parts = malloc(parts * sizeof *c->parts);
    if (!c->parts)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY,
                       "cost_create: out of memory for %zu partial sums", parts);
    /* sums and counts in one buffer: one read back, one queue command */
    c->parts_mem = clCreateBuffer(cl->context, CL_MEM_WRITE_ONLY, parts * sizeof(cl_float4),
                                  NULL, &rc);
    if (rc != CL_SUCCESS)
        return clx_fail(err, err_len, "clCreateBuffer(partials)", rc);
    return HT_OK;
}

ht_status cost_create(clx_ctx *cl, size_t max_batch, size_t tile_floats, cost_ctx **out,
                      char *err, size_t err_len)
{
    if (!out)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_create: out is NULL");
    *out = NULL;
    if (max_batch == 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_create: max_batch is 0");
    if (tile_floats == 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_create: tile_floats is 0");
    if (max_batch > (size_t)INT32_MAX || tile_floats > SIZE_MAX / (3 * sizeof(float)))
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "cost_create: max_batch %zu or tile_floats %zu over the limit",
                       max_batch, tile_floats);
    cost_ctx *c = calloc(1, sizeof *c);
    if (!c)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "cost_create: out of memory");
    c->cl = cl;
    c->max_batch = max_batch;
    c->tile_floats = tile_floats;
    size_t align = COST_TILE_ALIGN;
    if (cl && cl->mem_base_align_bits / 8 > align)
        align = cl->mem_base_align_bits / 8;
    c->tiles = ht_aligned_alloc(align, tile_floats * sizeof(float));
    c->sums = malloc(max_batch * sizeof *c->sums);
    c->counts = malloc(max_batch * sizeof *c->counts);
    c->data_sums = malloc(max_batch * sizeof *c->data_sums);
    c->fd_weight = 1.0;
    c->fd_tau_mm = 25.0;
    if (!c->tiles || !c->sums || !c->counts || !c->data_sums) {
        cost_destroy(c);
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY,
                       "cost_create: out of memory for %zu tile floats", tile_floats);
    }
    memset(c->tiles, 0, tile_floats * sizeof(float));
    if (cl) {
        ht_status s = setup_cl(c, err, err_len);
        if (s != HT_OK) {
            cost_destroy(c);
            return s;
        }
    }
    *out = c;
    return HT_OK;
}

ht_status cost_tiles_acquire(cost_ctx *c, float **tiles, char *err, size_t err_len)
{
    if (!c || !tiles)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_tiles_acquire: NULL argument");
    /* no map: cost_eval() wraps the array in a buffer for the one launch
     * and releases it before it returns, so the host owns it in between */
    *tiles = c->tiles;
    return HT_OK;
}

size_t cost_set_work_group(cost_ctx *c, size_t wg)
{
    if (!c || !c->cl)
        return 0;
    if (wg >= 1 && wg <= c->wg_max)
        c->wg = pow2_floor(wg);
    return c->wg;
}

size_t cost_tiles_capacity(const cost_ctx *c)
{
    return c ? c->tile_floats : 0;
}

size_t cost_max_batch(const cost_ctx *c)
{
    return c ? c->max_batch : 0;
}

const double *cost_last_sums(const cost_ctx *c)
{
    return c && c->have_last ? c->sums : NULL;
}

const long *cost_last_counts(const cost_ctx *c)
{
    return c && c->have_last ? c->counts : NULL;
}

const double *cost_last_data_sums(const cost_ctx *c)
{
    return c && c->have_last_data ? c->data_sums : NULL;
}

ht_status cost_set_data_term(cost_ctx *c, double weight, double tau_mm)
{
    if (!c || !isfinite(weight) || weight < 0 || !isfinite(tau_mm) || !(tau_mm > 0))
        return HT_ERR_INVALID_ARG;
    c->fd_weight = weight;
    c->fd_tau_mm = tau_mm;
    return HT_OK;
}

ht_status cost_depth_make(cost_ctx *c, const ht_camera *cam, const uint16_t *mask,
                          cost_depth *out, char *err, size_t err_len)
{
    if (!c || !cam || !mask || !out)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_depth_make: NULL argument");
    memset(out, 0, sizeof *out);
    if (cam->width <= 0 || cam->height <= 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_depth_make: bad camera size");
    out->host = mask;
    out->count = cost_mask_count(cam, mask);
    if (c->cl) {
        cl_int rc;
        const size_t bytes = (size_t)cam->width * (size_t)cam->height * sizeof *mask;
        out->device = clCreateBuffer(c->cl->context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR,
                                     bytes, (void *)mask, &rc);
        if (rc != CL_SUCCESS) {
            out->device = NULL;
            return clx_fail(err, err_len, "clCreateBuffer(observed depth)", rc);
        }
    }
    return HT_OK;
}

void cost_depth_release(cost_depth *d)
{
    if (d && d->device) {
        clReleaseMemObject(d->device);
        d->device = NULL;
    }
}

static ht_status check_batch(const cost_ctx *c, const cost_batch *b, char *err,
                             size_t err_len)
{
    if (!b->cam || !b->tiles)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_eval: batch.%s is NULL",
                       b->cam ? "tiles" : "cam");
    if (!(b->cam->fx > 0) || !(b->cam->fy > 0) || !isfinite(b->cam->fx) ||
        !isfinite(b->cam->fy) || !isfinite(b->cam->cx) || !isfinite(b->cam->cy) ||
        b->cam->width <= 0 || b->cam->height <= 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_eval: bad camera intrinsics");
    if (b->n == 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_eval: batch size is 0");
    if (b->n > c->max_batch)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "cost_eval: batch of %zu poses, the context takes at most %zu", b->n,
                       c->max_batch);
    const rd_roi *r = &b->roi;
    if (r->w <= 0 || r->h <= 0 || r->w > HT_MAX_IMAGE_SIDE || r->h > HT_MAX_IMAGE_SIDE ||
        r->u0 < -HT_MAX_IMAGE_SIDE || r->u0 > HT_MAX_IMAGE_SIDE ||
        r->v0 < -HT_MAX_IMAGE_SIDE || r->v0 > HT_MAX_IMAGE_SIDE)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "cost_eval: bad ROI %dx%d at (%d, %d)", r->w, r->h, r->u0, r->v0);
    const rd_layout *l = &b->layout;
    if (l->cols <= 0 || l->rows <= 0 || (size_t)l->cols * (size_t)l->rows < b->n)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "cost_eval: tile grid %dx%d holds fewer than %zu tiles", l->cols,
                       l->rows, b->n);
    if ((long long)l->pitch != (long long)l->cols * r->w)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "cost_eval: layout pitch %d is not cols * roi.w = %d * %d", l->pitch,
                       l->cols, r->w);
    size_t need = (size_t)l->pitch * (size_t)l->rows * (size_t)r->h;
    if (l->floats != need)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "cost_eval: layout says %zu floats, pitch * rows * roi.h is %zu",
                       l->floats, need);
    if (b->tiles == c->tiles && l->floats > c->tile_floats)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "cost_eval: the batch needs %zu tile floats, the buffer holds %zu",
                       l->floats, c->tile_floats);
    if (need > (size_t)INT32_MAX)
        return ht_fail(err, err_len, HT_ERR_SIZE, "cost_eval: %zu tile floats over the limit",
                       need);
    return HT_OK;
}

/* The kernels index the volume with ints: at most INT32_MAX floats. */
static ht_status check_int_indices(const vol_grid *g, const char *who, char *err,
                                   size_t err_len)
{
    if ((size_t)g->pitch * (size_t)g->ny * (size_t)g->nz > (size_t)INT32_MAX)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "%s: volume %dx%dx%d (pitch %d) over the kernel's int indices", who,
                       g->nx, g->ny, g->nz, g->pitch);
    return HT_OK;
}

/* One launch of kernel k (F or FD) over the batch; fills sums, counts and,
 * for FD (obs != NULL), data_sums. */
static ht_status eval_kernel_cl(cost_ctx *c, const cost_volume *vol, cl_kernel k,
                                cl_mem obs, const cost_batch *b, char *err, size_t err_len)
{
    clx_ctx *cl = c->cl;
    cl_int rc;
    cl_mem tiles = NULL;
    ht_status s = HT_OK;
    const size_t bytes = b->layout.floats * sizeof(float);
    const vol_grid *g = &vol->grid;
    if ((s = check_int_indices(g, "cost_eval", err, err_len)) != HT_OK)
        return s;
    /* The tiles, read in place (CL_MEM_USE_HOST_PTR) when aligned, as the
     * context's own buffer always is, else copied once. Making the buffer
     * is no queue command: a map and unmap of a long-lived buffer instead
     * cost two queue round trips, 70-200 us on PoCL, more than a 60-pose
     * launch's work of 0.6 ms can spare. */
    cl_mem_flags fl = CL_MEM_READ_ONLY |
                      ((uintptr_t)b->tiles % COST_TILE_ALIGN == 0 ? CL_MEM_USE_HOST_PTR
                                                                  : CL_MEM_COPY_HOST_PTR);
    tiles = clCreateBuffer(cl->context, fl, bytes, (void *)b->tiles, &rc);
    if (rc != CL_SUCCESS)
        return clx_fail(err, err_len, "clCreateBuffer(tiles)", rc);
    cost_vparams p;
    cost_vparams_of(g, &p);
    const cl_int cols = b->layout.cols, pitch = b->layout.pitch, w = b->roi.w, h = b->roi.h,
                 u0 = b->roi.u0, v0 = b->roi.v0;
    const cl_float4 cam = {{(float)b->cam->cx, (float)b->cam->cy, (float)(1.0 / b->cam->fx),
                            (float)(1.0 / b->cam->fy)}};
    const cl_float4 lo_inv = {{p.lo[0], p.lo[1], p.lo[2], p.inv_voxel}};
    const cl_float4 hi = {{p.hi[0], p.hi[1], p.hi[2], 0.0f}};
    const cl_int4 dims = {{p.n[0], p.n[1], p.n[2], p.pitch}};
    /* F's kernels do not read obs: any buffer will do */
    const cl_mem obs_arg = obs ? obs : c->parts_mem;
    const cl_int obs_w = b->cam->width;
    const cl_float tau = (cl_float)c->fd_tau_mm;
    int a = 0;
    rc = clSetKernelArg(k, a++, sizeof tiles, &tiles);
    rc |= clSetKernelArg(k, a++, sizeof cols, &cols);
    rc |= clSetKernelArg(k, a++, sizeof pitch, &pitch);
    rc |= clSetKernelArg(k, a++, sizeof w, &w);
    rc |= clSetKernelArg(k, a++, sizeof h, &h);
    rc |= clSetKernelArg(k, a++, sizeof u0, &u0);
    rc |= clSetKernelArg(k, a++, sizeof v0, &v0);
    rc |= clSetKernelArg(k, a++, sizeof cam, &cam);
    rc |= clSetKernelArg(k, a++, sizeof vol->device, &vol->device);
    rc |= clSetKernelArg(k, a++, sizeof lo_inv, &lo_inv);
    rc |= clSetKernelArg(k, a++, sizeof hi, &hi);
    rc |= clSetKernelArg(k, a++, sizeof dims, &dims);
    rc |= clSetKernelArg(k, a++, sizeof obs_arg, &obs_arg);
    rc |= clSetKernelArg(k, a++, sizeof obs_w, &obs_w);
    rc |= clSetKernelArg(k, a++, sizeof tau, &tau);
    rc |= clSetKernelArg(k, a++, sizeof c->parts_mem, &c->parts_mem);
    if (rc != CL_SUCCESS) {
        s = ht_fail(err, err_len, HT_ERR_OPENCL, "cost: clSetKernelArg failed");
        goto done;
    }
    const size_t global[2] = {c->wg, b->n}, local[2] = {c->wg, 1};
    rc = clEnqueueNDRangeKernel(cl->queue, k, 2, NULL, global, local, 0, NULL, NULL);
    if (rc != CL_SUCCESS) {
        s = clx_fail(err, err_len, "clEnqueueNDRangeKernel(cost_f)", rc);
        goto done;
    }
    const size_t parts = b->n * c->wg;
    rc = clEnqueueReadBuffer(cl->queue, c->parts_mem, CL_TRUE, 0, parts * sizeof(cl_float4),
                             c->parts, 0, NULL, NULL);
    if (rc != CL_SUCCESS) {
        s = clx_fail(err, err_len, "clEnqueueReadBuffer(partials)", rc);
        goto done;
    }
    /* a pose's partials in double: float only within a block of rows */
    for (size_t i = 0; i < b->n; i++) {
        double sum = 0, dsum = 0;
        long count = 0;
        for (size_t j = i * c->wg; j < (i + 1) * c->wg; j++) {
            int32_t n_j;
            memcpy(&n_j, &c->parts[j].s[1], sizeof n_j); /* the kernel's as_float(count) */
            sum += c->parts[j].s[0];
            count += n_j;
            dsum += c->parts[j].s[2];
        }
        c->sums[i] = sum;
        c->counts[i] = count;
        c->data_sums[i] = dsum;
    }
done:
    clReleaseMemObject(tiles);
    return s;
}

static int ensure_scratch(cost_ctx *c, size_t pts)
{
    if (pts <= c->scratch_pts)
        return 1;
    float *p = realloc(c->scratch, 3 * pts * sizeof *p);
    if (!p)
        return 0;
    c->scratch = p;
    c->scratch_pts = pts;
    return 1;
}

static const char *kind_name(ht_cost kind)
{
    switch (kind) {
    case HT_COST_F_TRILINEAR: return "F_TRILINEAR";
    case HT_COST_F_NEAREST: return "F_NEAREST";
    case HT_COST_D1_MODEL: return "D1_MODEL";
    case HT_COST_D2_MODEL: return "D2_MODEL";
    case HT_COST_SILHOUETTE: return "SILHOUETTE";
    case HT_COST_FD: return "FD";
    case HT_COST_D1_DATA: return "D1_DATA";
    case HT_COST_D2_DATA: return "D2_DATA";
    }
    return "?";
}

static ht_status check_volume(ht_cost kind, const cost_volume *v, char *err, size_t err_len)
{
    if (!v || (!v->device && !v->host))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "cost_eval(%s): the observation has no distance volume",
                       kind_name(kind));
    const vol_grid *g = &v->grid;
    if (g->nx <= 0 || g->ny <= 0 || g->nz <= 0 || g->pitch < g->nx ||
        !(g->voxel_mm > 0) || !isfinite(g->voxel_mm))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "cost_eval(%s): bad volume grid %dx%dx%d pitch %d voxel %g mm",
                       kind_name(kind), g->nx, g->ny, g->nz, g->pitch, g->voxel_mm);
    return HT_OK;
}

/* F (depth NULL) or FD: sums, counts and data sums of the batch, on the
 * device when both the context and the observation have one, else in C. */
static ht_status eval_volume_costs(cost_ctx *c, ht_cost kind, const cost_volume *v,
                                   const cost_depth *depth, const cost_batch *b, char *err,
                                   size_t err_len)
{
    const cost_lookup lk = kind == HT_COST_F_NEAREST ? COST_LOOKUP_NEAREST
                                                     : COST_LOOKUP_TRILINEAR;
    if (c->cl && v->device && (!depth || depth->device)) {
        cl_kernel k = depth ? c->k_fd : lk == COST_LOOKUP_NEAREST ? c->k_nearest
                                                                   : c->k_trilinear;
        return eval_kernel_cl(c, v, k, depth ? depth->device : NULL, b, err, err_len);
    }
    if (!v->host)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "cost_eval(%s): the volume is on an OpenCL device and this "
                       "cost context has none (C backend): pass its host data",
                       kind_name(kind));
    for (size_t k = 0; k < b->n; k++)
        cost_fd_tile_ref(b, k, &v->grid, v->host, lk, depth ? depth->host : NULL,
                         (float)c->fd_tau_mm, &c->sums[k], &c->counts[k], &c->data_sums[k]);
    return HT_OK;
}

/* F or FD (depth != NULL) of n poses from m's sums, counts and data sums. */
static void volume_costs_of(const cost_ctx *c, const cost_sums *m, const cost_depth *depth,
                            size_t n, double *costs)
{
    /* D = (tau |O| - S) / |O|: every observed pixel costs tau unless a
     * model pixel at it, inside the ROI, says less */
    const double tau = c->fd_tau_mm, w = c->fd_weight, no = (double)(depth ? depth->count : 0);
    for (size_t k = 0; k < n; k++) {
        costs[k] = m->counts[k] > 0 ? m->sums[k] / (double)m->counts[k] : INFINITY;
        if (depth && no > 0)
            costs[k] += w * ((tau * no - m->data_sums[k]) / no);
    }
}

static void volume_costs(cost_ctx *c, const cost_depth *depth, size_t n, double *costs)
{
    c->have_last = 1;
    c->have_last_data = depth != NULL;
    const cost_sums own = {c->sums, c->counts, c->data_sums};
    volume_costs_of(c, &own, depth, n, costs);
}

ht_status cost_eval(cost_ctx *c, ht_cost kind, const cost_observation *obs,
                    const cost_batch *b, double *costs, char *err, size_t err_len)
{
    if (!c || !obs || !b || !costs)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_eval: NULL argument");
    if ((int)kind < HT_COST_F_TRILINEAR || (int)kind > HT_COST_LAST)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_eval: unknown cost kind %d",
                       (int)kind);
    ht_status s = check_batch(c, b, err, err_len);
    if (s != HT_OK)
        return s;
    const size_t n = b->n;
    switch (kind) {
    case HT_COST_F_TRILINEAR:
    case HT_COST_F_NEAREST:
    case HT_COST_FD: {
        const cost_depth *depth = NULL;
        if ((s = check_volume(kind, obs->volume, err, err_len)) != HT_OK)
            return s;
        if (kind == HT_COST_FD) {
            depth = obs->depth;
            if (!depth || !depth->host)
                return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                               "cost_eval(FD): the observation has no observed depth");
            const rd_roi *r = &b->roi;
            if (r->u0 < 0 || r->v0 < 0 || r->u0 + r->w > b->cam->width ||
                r->v0 + r->h > b->cam->height)
                return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                               "cost_eval(FD): ROI %dx%d at (%d, %d) is not inside the "
                               "%dx%d image", r->w, r->h, r->u0, r->v0, b->cam->width,
                               b->cam->height);
        }
        if ((s = eval_volume_costs(c, kind, obs->volume, depth, b, err, err_len)) != HT_OK)
            return s;
        volume_costs(c, depth, n, costs);
        return HT_OK;
    }
    case HT_COST_D1_MODEL:
    case HT_COST_D2_MODEL:
    case HT_COST_D1_DATA:
    case HT_COST_D2_DATA: {
        if (!obs->cloud)
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "cost_eval(%s): the observation has no cloud", kind_name(kind));
        if (!ensure_scratch(c, (size_t)b->roi.w * (size_t)b->roi.h))
            return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "cost_eval: out of memory");
        for (size_t k = 0; k < n; k++) {
            size_t nb = cost_tile_points(b, k, c->scratch);
            if (kind == HT_COST_D1_MODEL) {
                costs[k] = cost_d1_ref(obs->cloud, c->scratch, nb);
            } else if (kind == HT_COST_D2_MODEL) {
                costs[k] = cost_d2_ref(obs->cloud, c->scratch, nb);
            } else {
                /* the paper's direction: a grid over this pose's B, queried
                 * by every point of A */
                cost_cloud *bc = NULL;
                if (nb > 0 && (s = cost_cloud_create(c->scratch, nb, &bc, err, err_len)) != HT_OK &&
                    s != HT_ERR_EMPTY)
                    return s;
                const float *a = cost_cloud_points(obs->cloud);
                const size_t na = cost_cloud_size(obs->cloud);
                costs[k] = !bc                     ? INFINITY
                           : kind == HT_COST_D1_DATA ? cost_d1_ref(bc, a, na)
                                                     : cost_d2_data_ref(bc, a, na);
                cost_cloud_destroy(bc);
            }
        }
        return HT_OK;
    }
    case HT_COST_SILHOUETTE: {
        if (!obs->mask_depth_mm)
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "cost_eval(SILHOUETTE): the observation has no segmented depth");
        /* the observed depth's count when it was made of this mask
         * (cost_depth_make()): no scan of the whole image a batch */
        const size_t total = obs->depth && obs->depth->host == obs->mask_depth_mm
                                 ? obs->depth->count
                                 : cost_mask_count(b->cam, obs->mask_depth_mm);
        for (size_t k = 0; k < n; k++)
            costs[k] = cost_silhouette_tile_ref(b, k, obs->mask_depth_mm, total);
        return HT_OK;
    }
    }
    return HT_ERR_INVALID_ARG;
}

/* The renderer's scoring mode for kind, when kind has one and its
 * observation is on this context's device; 0 when it does not. */
static rd_score_mode score_mode(const cost_ctx *c, ht_cost kind, const cost_observation *obs)
{
    if (!c->cl)
        return 0;
    const int device_volume = obs->volume && obs->volume->device;
    const int device_depth = obs->depth && obs->depth->device;
    switch (kind) {
    case HT_COST_F_NEAREST: return device_volume ? RD_SCORE_F_NEAREST : 0;
    case HT_COST_F_TRILINEAR: return device_volume ? RD_SCORE_F_TRILINEAR : 0;
    case HT_COST_FD: return device_volume && device_depth ? RD_SCORE_FD : 0;
    case HT_COST_SILHOUETTE: return device_depth ? RD_SCORE_SILHOUETTE : 0;
    default: return 0;
    }
}

void cost_score_args(const cost_ctx *c, rd_score_mode mode, const cost_observation *obs,
                     rd_score_args *a)
{
    memset(a, 0, sizeof *a);
    a->mode = mode;
    a->cl = c->cl;
    if (mode != RD_SCORE_SILHOUETTE) {
        cost_vparams p;
        cost_vparams_of(&obs->volume->grid, &p);
        a->volume = obs->volume->device;
        memcpy(a->lo, p.lo, sizeof a->lo);
        memcpy(a->hi, p.hi, sizeof a->hi);
        a->inv_voxel = p.inv_voxel;
        memcpy(a->n, p.n, sizeof a->n);
        a->pitch = p.pitch;
    }
    if (mode == RD_SCORE_FD || mode == RD_SCORE_SILHOUETTE)
        a->observed = obs->depth->device;
    a->tau_mm = (float)c->fd_tau_mm;
}

/* The scoring renderer's part of cost_eval_poses() (mode != 0), its sums
 * into m. */
static ht_status score_in_renderer(const cost_ctx *c, const clx_ctx *cl, rd_renderer *r,
                                   ht_cost kind, rd_score_mode mode, const cost_observation *obs,
                                   const ht_camera *cam, const rd_roi *roi,
                                   const hm_geometry *geoms, size_t n, const cost_sums *m,
                                   double *costs, char *err, size_t err_len)
{
    ht_status s;
    if (mode != RD_SCORE_SILHOUETTE &&
        ((s = check_volume(kind, obs->volume, err, err_len)) != HT_OK ||
         (s = check_int_indices(&obs->volume->grid, "cost_eval_poses", err, err_len)) !=
             HT_OK))
        return s;
    rd_score_args a;
    cost_score_args(c, mode, obs, &a);
    a.cl = cl;
    if ((s = rd_score(r, cam, roi, geoms, n, &a, m->sums, m->counts, m->data_sums, err,
                      err_len)) != HT_OK)
        return s;
    if (mode == RD_SCORE_SILHOUETTE)
        for (size_t k = 0; k < n; k++)
            costs[k] = cost_silhouette_of((size_t)m->counts[k], (size_t)m->data_sums[k],
                                          obs->depth->count);
    else
        volume_costs_of(c, m, mode == RD_SCORE_FD ? obs->depth : NULL, n, costs);
    return HT_OK;
}

int cost_scores_in_renderer(const cost_ctx *c, const rd_renderer *r, ht_cost kind,
                            const cost_observation *obs)
{
    return c && r && obs && rd_can_score(r, c->cl) && score_mode(c, kind, obs) != 0;
}

ht_status cost_score_poses(const cost_ctx *c, const clx_ctx *cl, rd_renderer *r, ht_cost kind,
                           const cost_observation *obs, const ht_camera *cam,
                           const rd_roi *roi, const hm_geometry *geoms, size_t n,
                           const cost_sums *m, double *costs, char *err, size_t err_len)
{
    if (!c || !cl || !r || !obs || !cam || !roi || !geoms || !m || !costs)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_score_poses: NULL argument");
    if (n == 0 || n > c->max_batch)
        return ht_fail(err, err_len, n ? HT_ERR_SIZE : HT_ERR_INVALID_ARG,
                       "cost_score_poses: batch of %zu poses (1..%zu)", n, c->max_batch);
    const rd_score_mode mode = c->cl && cl->context == c->cl->context && rd_can_score(r, cl)
                                   ? score_mode(c, kind, obs)
                                   : 0;
    if (!mode)
        return ht_fail(err, err_len, HT_ERR_UNSUPPORTED,
                       "cost_score_poses: the %s renderer cannot score this cost here",
                       rd_backend_name(r));
    return score_in_renderer(c, cl, r, kind, mode, obs, cam, roi, geoms, n, m, costs, err,
                             err_len);
}

ht_status cost_eval_poses(cost_ctx *c, rd_renderer *r, ht_cost kind,
                          const cost_observation *obs, const ht_camera *cam, const rd_roi *roi,
                          const hm_geometry *geoms, size_t n, double *costs, double *render_s,
                          int *scored, char *err, size_t err_len)
{
    if (!c || !r || !obs || !cam || !roi || !geoms || !costs)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "cost_eval_poses: NULL argument");
    if (n == 0 || n > c->max_batch)
        return ht_fail(err, err_len, n ? HT_ERR_SIZE : HT_ERR_INVALID_ARG,
                       "cost_eval_poses: batch of %zu poses (1..%zu)", n, c->max_batch);
    const double t0 = ht_now_s();
    const rd_score_mode mode = rd_can_score(r, c->cl) ? score_mode(c, kind, obs) : 0;
    if (scored)
        *scored = mode != 0;
    ht_status s;
    if (mode) {
        const cost_sums own = {c->sums, c->counts, c->data_sums};
        s = score_in_renderer(c, c->cl, r, kind, mode, obs, cam, roi, geoms, n, &own, costs,
                              err, err_len);
        if (s == HT_OK && mode != RD_SCORE_SILHOUETTE) {
            c->have_last = 1;
            c->have_last_data = mode == RD_SCORE_FD;
        }
        if (render_s)
            *render_s = ht_now_s() - t0;
        return s;
    }
    float *tiles = NULL;
    rd_layout lay;
    if ((s = cost_tiles_acquire(c, &tiles, err, err_len)) != HT_OK ||
        (s = rd_layout_for(r, roi, n, &lay, err, err_len)) != HT_OK ||
        (s = rd_render(r, cam, roi, geoms, n, tiles, err, err_len)) != HT_OK)
        return s;
    if (render_s)
        *render_s = ht_now_s() - t0;
    const cost_batch b = {cam, *roi, lay, tiles, n};
    return cost_eval(c, kind, obs, &b, costs, err, err_len);
}
