/* OpenCL backend of the depth renderer: the batch's primitives are
 * ray-cast on the OpenCL device (kernels/render.cl), with the same exact
 * tests on the same float parameters as the OSMesa backend's fragment
 * shaders (render_prims.c packs them for both).
 *
 * Per call: the primitives of every tile go up as one buffer of records
 * (sorted by tile, with each one's pixel box for culling), one launch draws
 * every tile of the grid (cells past the batch come out empty), and the
 * depth lands in the caller's `out`, which backs the output buffer
 * (CL_MEM_USE_HOST_PTR: no copy on a CPU device such as PoCL). The
 * primitives that every pose of the batch draws alike (a finger sweep's
 * palm and other fingers, a finger step's palm) go up once instead, and a
 * first launch draws them into a base tile that every tile starts from:
 * the same depth, bit for bit, for fewer ray tests.
 *
 * Scoring (cl_score(), rd_score()): the same launch in a scoring mode looks
 * every hit up in the distance volume and reduces it per block, so that a
 * batch's costs come back as a few partial sums a tile instead of its depth
 * tiles; the volume and the observed depth are the caller's buffers, so the
 * renderer must live in the caller's OpenCL context (rd_create_in()).
 * Where the batch's poses differ from one another in a few primitives (a
 * finger step moves one finger a pose), the batch is scored as
 * differences, in one launch: its last tile is a reference (each slot's
 * most common record), scored whole; every other tile casts its pose
 * only in the rows and half-rows where its own records or the
 * reference's records they replace may draw, both depths there (the
 * records they share once), and scores only the pixels whose depth
 * changed, as the difference from the reference's values there. The same
 * per-pixel values, added in another order. On a CPU device that launch
 * is score_deltas(): a work-item takes one block through every tile,
 * casting the reference there once (each pixel's nearest hits and their
 * records kept) and then each tile's own records only; elsewhere
 * render_tiles(), a work-item a block and tile (rd_set_delta_items()).
 *
 * The backend has its own OpenCL context, on the device it is given (the
 * tracker's), else the one HT_OPENCL_DEVICE names, else the first; or it
 * borrows the context it is created in. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clctx.h"
#include "render.h"
#include "lookup_cl.h" /* kernels/lookup.cl as ht_kernel_lookup (build tree) */
#include "render_cl.h" /* kernels/render.cl as ht_kernel_render */
#include "render_prims.h"
#include "util.h"

/* As kernels/render.cl */
#define RD_CL_FLOATS 32
/* Rows of a work-item's block (the kernel's RD_BLOCK_ROWS): on a CPU
 * device 16, where a block's culling and each work-group's start cost
 * more than the ray tests of its pixels (blocks of 16 x 16 pixels tracked
 * the paper sequence's first 30 frames in 0.93 of the time of 16 x 4,
 * the same poses; measured on PoCL, see docs/benchmarks.md); elsewhere
 * 4, for more work-items. */
#define RD_CL_BLOCK_ROWS_CPU 16
#define RD_CL_BLOCK_ROWS_OTHER 4
#define RD_CL_MODE_DEPTH 0
/* A scoring launch's tiles (the kernel's dl.w): whole poses, or
 * differences from a reference (one tile being the reference, whole) */
#define RD_CL_WHOLE 0
#define RD_CL_DELTA 1
/* The kernel's RD_MAX_KEPT: the most records of a tile, and of a
 * reference */
#define RD_CL_MAX_KEPT 64
static const cl_int4 no_delta = {{0, 0, 0, RD_CL_WHOLE}};
/* rd_cl.delta_items: every tile of the batch */
#define RD_CL_DELTA_ALL (-1)

/* The most primitives a pose has (its slots: kind by kind, index by index);
 * a delta tile's mask of the reference's records has 64 bits */
enum { PER_POSE = HM_MAX_SPHERES + HM_MAX_CONES + HM_MAX_PATCHES };
_Static_assert(PER_POSE <= 64, "a delta tile's mask holds 64 reference records");
_Static_assert(PER_POSE <= RD_CL_MAX_KEPT, "a tile's records fit the kernel's lists");

typedef struct rd_cl {
    clx_ctx *cl;
    int borrowed;        /* cl is the creator's (rd_create_in()) */
    cl_program prog;
    cl_kernel kernel;
    /* score_deltas, and how many of a delta batch's tiles a work-item of
     * it takes (RD_CL_DELTA_ALL: all, on a CPU device; 0: the batch goes
     * to render_tiles' delta mode instead, a work-item a block and tile,
     * elsewhere) */
    cl_kernel k_deltas;
    int delta_items;
    /* What a call sends the kernel, in one host arena that backs a buffer
     * made for the call (CL_MEM_USE_HOST_PTR: no write command, and no
     * copy on a CPU device such as PoCL), regions at 128-byte multiples:
     * the records (rec, room for every slot of the batch), the tile
     * offsets (tile_first), the shared primitives' records (base_rec; a
     * delta batch's reference records instead) and their tile offsets
     * {0, count} (base_first), a delta batch's per-tile int4s (mask) and
     * its per-block masks of the reference records whose pixel box meets
     * the block (bmask: 2 ints a block, records 0-31 and 32-63). Grown as
     * needed. */
    float *arena;
    size_t arena_cap;    /* floats */
    float *rec, *base_rec;
    int *tile_first, *base_first;
    int *mask; /* a delta batch's int4 a tile: the reference records it replaces, and
                * whether it is the reference */
    int *bmask;
    size_t rec_off, first_off, base_off, base_first_off, mask_off, bmask_off; /* floats in */
    size_t arena_floats; /* this call's */
    /* the base tile the shared primitives are drawn into (device only,
     * grown as needed) */
    cl_mem base_tile;
    size_t base_tile_cap;
    unsigned char *present; /* a flag a slot: drawn in its tile */
    uint32_t *cls;          /* a slot's record's source (fill_records()) */
    size_t present_cap;
    int cpu;             /* a CPU device (PoCL): one work-item a work-group */
    int block_rows;      /* the kernel's RD_BLOCK_ROWS */
    /* scoring: the partials (grown as needed) and their host copy */
    cl_mem parts;
    size_t parts_cap;
    cl_float4 *parts_host;
    int last_delta;      /* the last cl_score() scored differences */
} rd_cl;

static void cl_destroy(void *state)
{
    rd_cl *st = state;
    if (!st)
        return;
    if (st->base_tile)
        clReleaseMemObject(st->base_tile);
    if (st->parts)
        clReleaseMemObject(st->parts);
    if (st->kernel)
        clReleaseKernel(st->kernel);
    if (st->k_deltas)
        clReleaseKernel(st->k_deltas);
    if (st->prog)
        clReleaseProgram(st->prog);
    if (!st->borrowed)
        clx_destroy(st->cl);
    free(st->parts_host);
    ht_aligned_free(st->arena);
    free(st->present);
    free(st->cls);
    free(st);
}

/* The renderer's program, kernel and fixed buffers, on st->cl. */
static ht_status cl_setup(rd_cl *st, char *err, size_t err_len)
{
    /* lookup.cl first: the scoring mode calls its lookups.
     * -w (an OpenCL build option): PoCL's compiler otherwise prints "22
     * warnings generated." on stderr at the first build, every one
     * clang's ABI note on float16 arguments without AVX-512 (-Wpsabi),
     * which the inlined helpers never pass across a call; the library
     * prints nothing (test_quiet.py) */
    cl_device_type type = 0;
    clGetDeviceInfo(st->cl->device, CL_DEVICE_TYPE, sizeof type, &type, NULL);
    st->cpu = (type & CL_DEVICE_TYPE_CPU) != 0;
    st->block_rows = st->cpu ? RD_CL_BLOCK_ROWS_CPU : RD_CL_BLOCK_ROWS_OTHER;
    char opts[96];
    snprintf(opts, sizeof opts, "-cl-mad-enable -w -DRD_BLOCK_ROWS=%d", st->block_rows);
    const char *const src[2] = {ht_kernel_lookup, ht_kernel_render};
    ht_status s = clx_build_sources(st->cl, src, 2, opts, &st->prog, err, err_len);
    if (s == HT_OK) {
        cl_int rc;
        st->kernel = clCreateKernel(st->prog, "render_tiles", &rc);
        if (rc != CL_SUCCESS)
            s = clx_fail(err, err_len, "clCreateKernel(render_tiles)", rc);
    }
    if (s == HT_OK) {
        cl_int rc;
        st->k_deltas = clCreateKernel(st->prog, "score_deltas", &rc);
        if (rc != CL_SUCCESS)
            s = clx_fail(err, err_len, "clCreateKernel(score_deltas)", rc);
    }
    /* on a CPU device a work-item's block through all the batch's tiles
     * (the reference cast once a block: a finger step of 20 poses in
     * about 0.75 of render_tiles' time, docs/benchmarks.md); elsewhere,
     * where work-items are many and cheap, render_tiles' work-item a
     * block and tile */
    st->delta_items = st->cpu ? RD_CL_DELTA_ALL : 0;
    return s;
}

/* A renderer on its own context (device selector) or, borrowed != NULL,
 * in the caller's. */
static ht_status make(const char *device, clx_ctx *borrowed, void **state, char *err,
                      size_t err_len)
{
    rd_cl *st = calloc(1, sizeof *st);
    if (!st)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory for the renderer");
    ht_status s = HT_OK;
    if (borrowed) {
        st->cl = borrowed;
        st->borrowed = 1;
    } else {
        s = clx_create(device, &st->cl, err, err_len);
    }
    if (s == HT_OK)
        s = cl_setup(st, err, err_len);
    if (s != HT_OK) {
        cl_destroy(st);
        return s;
    }
    *state = st;
    return HT_OK;
}

static ht_status cl_create(const char *device, int fb_w, int fb_h, void **state, char *err,
                           size_t err_len)
{
    (void)fb_w;
    (void)fb_h;
    return make(device, NULL, state, err, err_len);
}

static ht_status cl_create_in(clx_ctx *cl, int fb_w, int fb_h, void **state, char *err,
                              size_t err_len)
{
    (void)fb_w;
    (void)fb_h;
    return make(NULL, cl, state, err, err_len);
}

/* A host array and its device buffer, grown together (doubling from
 * `start`) to hold at least n elements of `size` bytes; the device buffer
 * read-only (the kernel's input) unless `written`; host NULL: the device
 * buffer alone. */
static ht_status grow_buffer(rd_cl *st, void **host, cl_mem *dev, size_t *cap, size_t n,
                             size_t size, size_t start, int written, const char *what,
                             char *err, size_t err_len)
{
    if (n <= *cap)
        return HT_OK;
    size_t c = *cap ? *cap : start;
    while (c < n)
        c *= 2;
    if (host) {
        void *h = realloc(*host, c * size);
        if (!h)
            return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory for %zu %s", c, what);
        *host = h;
    }
    if (*dev)
        clReleaseMemObject(*dev);
    cl_int rc;
    *dev = clCreateBuffer(st->cl->context, written ? CL_MEM_READ_WRITE : CL_MEM_READ_ONLY,
                          c * size, NULL, &rc);
    if (rc != CL_SUCCESS) {
        *dev = NULL;
        *cap = 0;
        char call[64];
        snprintf(call, sizeof call, "clCreateBuffer(%s)", what);
        return clx_fail(err, err_len, call, rc);
    }
    *cap = c;
    return HT_OK;
}

/* A pair of the quad's opposite edges, P -> P + e and Q -> Q + e, as the
 * x-range between them on a horizontal line y: x in [lo[0] + b y, lo[1] +
 * b y]. An edge within atan(1/16) of the horizontal bounds no x (the
 * quad's y-range does); so the slope b stays at most 16, and the bounds'
 * float rounding a few thousandths of a pixel, well inside their
 * RD_ROW_PAD_PX. */
#define RD_ROW_PAD_PX 0.1
static void edge_pair(float *r, const float *P, const float *Q, const float *e)
{
    const double ex = e[0], ey = e[1];
    if (fabs(ex) >= 16.0 * fabs(ey)) {
        r[0] = -1e30f;
        r[1] = 1e30f;
        r[2] = 0.0f;
        return;
    }
    const double b = ex / ey, ap = P[0] - P[1] * b, aq = Q[0] - Q[1] * b;
    r[0] = (float)((ap < aq ? ap : aq) - RD_ROW_PAD_PX);
    r[1] = (float)((ap < aq ? aq : ap) + RD_ROW_PAD_PX);
    r[2] = (float)b;
}

/* One record: the instance's parameters, its quad's pixel box (the pixels
 * whose centres may lie in the quad, clamped to the tile), its kind
 * (RD_SPHERE, RD_CONE, RD_PATCH: the kernel's 0, 1, 2), and the quad's
 * x-range on a row as two edge pairs (edge_pair: the kernel tests a row
 * only against primitives whose quad the row's pixels meet, as the GL
 * rasterizer draws only the quad's pixels). */
static void put_record(float *r, const rd_inst *in, int kind, const rd_roi *roi)
{
    /* the quad's corners are finite (ht_min2/ht_max2: exact on floats) */
    float xlo = in->quad[0], xhi = in->quad[0], ylo = in->quad[1], yhi = in->quad[1];
    for (int c = 1; c < 4; c++) {
        const float x = in->quad[2 * c], y = in->quad[2 * c + 1];
        xlo = (float)ht_min2(xlo, x);
        xhi = (float)ht_max2(xhi, x);
        ylo = (float)ht_min2(ylo, y);
        yhi = (float)ht_max2(yhi, y);
    }
    memcpy(r, in->p, 16 * sizeof(float));
    /* pixel x's centre is at window x + 0.5 */
    const float x0 = floorf(xlo - 0.5f), y0 = floorf(ylo - 0.5f);
    const float x1 = ceilf(xhi - 0.5f), y1 = ceilf(yhi - 0.5f);
    r[16] = (float)ht_max2(0.0, x0);
    r[17] = (float)ht_max2(0.0, y0);
    r[18] = (float)ht_min2(roi->w - 1.0, x1);
    r[19] = (float)ht_min2(roi->h - 1.0, y1);
    r[20] = (float)kind;
    /* strip order: c0 c1 c2 c3 with c0 -> c1 parallel to c2 -> c3, and
     * c0 -> c2 parallel to c1 -> c3 */
    const float *q = in->quad;
    const float e01[2] = {q[2] - q[0], q[3] - q[1]}, e02[2] = {q[4] - q[0], q[5] - q[1]};
    edge_pair(r + 21, q, q + 4, e01);
    edge_pair(r + 24, q, q + 2, e02);
    for (int i = 27; i < RD_CL_FLOATS; i++)
        r[i] = 0.0f;
}

/* Primitive i of kind k of g, and its size: the structs hold doubles only,
 * so equal bytes are equal primitives. */
static const void *prim_of(const hm_geometry *g, int k, int i, size_t *size)
{
    if (k == RD_SPHERE) {
        *size = sizeof g->spheres[i];
        return &g->spheres[i];
    }
    if (k == RD_CONE) {
        *size = sizeof g->cones[i];
        return &g->cones[i];
    }
    *size = sizeof g->patches[i];
    return &g->patches[i];
}

/* Every pose's records into its slots of st->rec (pose g's slot j at
 * g * PER_POSE + j; slots kind by kind, index by index), st->present[] 1
 * where it draws. A primitive equal to the same one of the batch's first
 * pose or of the pose before takes its record (and flag): the same floats
 * (a record does not depend on its tile) for a comparison instead of a
 * projection (*reused counts them). Returns pose 0's slot count;
 * *same_slots: every pose has as many. */
static int fill_records(rd_cl *st, const ht_camera *cam, const rd_roi *roi,
                        const hm_geometry *geoms, size_t n, int *same_slots, size_t *reused)
{
    *reused = 0;
    const rd_view vw = rd_view_of(cam, roi);
    int slots = 0;
    for (int k = 0; k < RD_KINDS; k++)
        slots += rd_prim_count(&geoms[0], k);
    *same_slots = 1;
    for (size_t g = 0; g < n; g++) { /* every slot, pose by pose */
        int j = 0;
        for (int k = 0; k < RD_KINDS; k++) {
            /* the first slot of kind k in pose g, pose 0 and pose g - 1 */
            int first[3] = {j, 0, 0};
            for (int q = 0; q < k; q++) {
                first[1] += rd_prim_count(&geoms[0], q);
                first[2] += g ? rd_prim_count(&geoms[g - 1], q) : 0;
            }
            const size_t from[3] = {g, 0, g ? g - 1 : 0};
            for (int i = 0; i < rd_prim_count(&geoms[g], k); i++, j++) {
                const size_t at = g * PER_POSE + (size_t)j;
                size_t sz, szc;
                const void *pr = prim_of(&geoms[g], k, i, &sz);
                int done = 0;
                for (int c = 1; c < 3 && g && !done; c++) {
                    if (i >= rd_prim_count(&geoms[from[c]], k) || (c == 2 && g == 1))
                        continue;
                    if (memcmp(pr, prim_of(&geoms[from[c]], k, i, &szc), sz) != 0)
                        continue;
                    const size_t ac = from[c] * PER_POSE + (size_t)(first[c] + i);
                    st->present[at] = st->present[ac];
                    st->cls[at] = st->cls[ac];
                    if (st->present[at])
                        memcpy(st->rec + at * RD_CL_FLOATS, st->rec + ac * RD_CL_FLOATS,
                               RD_CL_FLOATS * sizeof(float));
                    done = 1;
                    ++*reused;
                }
                if (done)
                    continue;
                rd_inst in;
                memset(&in, 0, sizeof in); /* a kind's unused parameters compare equal */
                st->cls[at] = (uint32_t)at;
                st->present[at] = (unsigned char)rd_fill(&in, &geoms[g], k, i, (int)g, &vw);
                if (st->present[at])
                    put_record(st->rec + at * RD_CL_FLOATS, &in, k, roi);
            }
        }
        *same_slots &= j == slots;
        memset(st->present + g * PER_POSE + j, 0, (size_t)(PER_POSE - j));
    }
    return slots;
}

/* Packs the records of every pose whose slot is not flagged in `skip`
 * (when skip is NULL: whose st->present[] has RD_DIFFERS set) down into
 * st->rec, tile by tile (st->tile_first[g] is pose g's first); returns
 * their count. In place: the count never passes the slot read. */
#define RD_DIFFERS 2
static size_t pack_tiles(rd_cl *st, size_t n, const unsigned char *skip)
{
    size_t m = 0;
    for (size_t g = 0; g < n; g++) {
        st->tile_first[g] = (int)m;
        for (int j = 0; j < PER_POSE; j++) {
            const size_t at = g * PER_POSE + (size_t)j;
            const int keep = skip ? !skip[j] && st->present[at]
                                  : st->present[at] == (1 | RD_DIFFERS);
            if (keep) {
                if (m != at)
                    memcpy(st->rec + m * RD_CL_FLOATS, st->rec + at * RD_CL_FLOATS,
                           RD_CL_FLOATS * sizeof(float));
                m++;
            }
        }
    }
    return m;
}

/* After fill_records(): primitives that every pose of the batch draws with
 * the same record (the same slot) go once into st->base_rec, *nb of them,
 * when the batch has two poses or more; the rest into the tiles
 * (pack_tiles). Returns the tiles' record count. */
static size_t pack_shared(rd_cl *st, size_t n, int slots, int same_slots, size_t *nb)
{
    unsigned char shared[PER_POSE] = {0};
    *nb = 0;
    for (int j = 0; same_slots && n >= 2 && j < slots; j++) {
        shared[j] = st->present[j];
        const float *r0 = st->rec + (size_t)j * RD_CL_FLOATS;
        for (size_t g = 1; g < n && shared[j]; g++) {
            const size_t at = g * PER_POSE + (size_t)j;
            shared[j] = st->present[at] &&
                        !memcmp(st->rec + at * RD_CL_FLOATS, r0, RD_CL_FLOATS * sizeof(float));
        }
        if (shared[j])
            memcpy(st->base_rec + (*nb)++ * RD_CL_FLOATS, r0, RD_CL_FLOATS * sizeof(float));
    }
    return pack_tiles(st, n, shared);
}

/* Whether pose g's slot j holds what pose c's does: both draw nothing
 * there, or both the record of one source (st->cls[]). Equal records
 * projected apart count as different: that costs a difference tile
 * work, not exactness. */
static int same_as(const rd_cl *st, size_t g, size_t c, int j)
{
    const size_t at = g * PER_POSE + (size_t)j, ac = c * PER_POSE + (size_t)j;
    if ((st->present[at] & 1) != (st->present[ac] & 1))
        return 0;
    return !(st->present[at] & 1) || st->cls[at] == st->cls[ac];
}

/* After fill_records(), for a delta batch: the reference, each slot's most
 * common record over the poses (Boyer and Moore's majority vote on the
 * records' sources; any choice is exact, the most common one leaves the
 * fewest differences), into st->base_rec (*nr records); the slots where
 * a pose differs from it flagged RD_DIFFERS in st->present[], and each
 * pose's int4 (the mask of the reference records it replaces, 0, 0) into
 * st->mask. Returns
 * how many records differ, a pose's own and the reference's it replaces,
 * over the batch; *total: the records of all poses. */
static size_t choose_reference(rd_cl *st, size_t n, int slots, size_t *nr, size_t *total)
{
    int index[PER_POSE];
    unsigned char present[PER_POSE];
    size_t from[PER_POSE]; /* the pose whose record the reference has */
    *nr = 0;
    for (int j = 0; j < slots; j++) {
        size_t c = 0, votes = 0;
        for (size_t g = 0; g < n; g++) {
            if (votes == 0) {
                c = g;
                votes = 1;
            } else if (same_as(st, g, c, j)) {
                votes++;
            } else {
                votes--;
            }
        }
        const size_t cj = c * PER_POSE + (size_t)j;
        from[j] = c;
        present[j] = st->present[cj];
        index[j] = -1;
        if (present[j]) {
            index[j] = (int)*nr;
            memcpy(st->base_rec + (*nr)++ * RD_CL_FLOATS, st->rec + cj * RD_CL_FLOATS,
                   RD_CL_FLOATS * sizeof(float));
        }
    }
    size_t differ = 0;
    *total = 0;
    for (size_t g = 0; g < n; g++) {
        uint32_t mk[2] = {0, 0};
        for (int j = 0; j < slots; j++) {
            const size_t at = g * PER_POSE + (size_t)j;
            *total += st->present[at];
            if (same_as(st, g, from[j], j))
                continue;
            st->present[at] |= RD_DIFFERS;
            differ += st->present[at] & 1;
            if (present[j]) {
                mk[index[j] / 32] |= 1u << (index[j] % 32);
                differ++;
            }
        }
        const int t[4] = {(int)mk[0], (int)mk[1], 0, 0};
        memcpy(st->mask + 4 * g, t, sizeof t);
    }
    return differ;
}

static cl_float4 cam_vec(const ht_camera *cam)
{
    const cl_float4 v = {{(float)cam->fx, (float)cam->fy, (float)cam->cx, (float)cam->cy}};
    return v;
}

static cl_int4 roi_vec(const rd_roi *roi)
{
    const cl_int4 v = {{roi->u0, roi->v0, roi->w, roi->h}};
    return v;
}

/* The scoring arguments of a launch; a depth launch (mode 0) passes the
 * primitives' buffer wherever the kernel wants one it does not read. */
typedef struct score_launch {
    cl_int mode;
    cl_float2 inv_f;
    cl_mem vol, obs, parts;
    cl_float4 lo_inv, hi;
    cl_int4 dims;
    cl_int obs_w;
    cl_float tau;
} score_launch;

/* One launch of render_tiles over `tiles` tiles of the ROI: the records
 * and tile offsets at prims_off and first_off floats into the arena. */
static cl_int launch(rd_cl *st, cl_mem arena, size_t prims_off, size_t first_off,
                     cl_float4 camv, cl_int4 roiv, cl_int2 grid, cl_mem base, cl_int base_pitch,
                     cl_mem dst, size_t tiles, const score_launch *sc, cl_int4 dl)
{
    const score_launch depth = {RD_CL_MODE_DEPTH, {{0, 0}}, arena, arena, arena,
                                {{0, 0, 0, 0}}, {{0, 0, 0, 0}}, {{0, 0, 0, 0}}, 0, 0};
    if (!sc)
        sc = &depth;
    const cl_int2 at = {{(cl_int)prims_off, (cl_int)first_off}};
    cl_uint a = 0;
    cl_int rc = clSetKernelArg(st->kernel, a++, sizeof arena, &arena);
    rc |= clSetKernelArg(st->kernel, a++, sizeof at, &at);
    rc |= clSetKernelArg(st->kernel, a++, sizeof camv, &camv);
    rc |= clSetKernelArg(st->kernel, a++, sizeof roiv, &roiv);
    rc |= clSetKernelArg(st->kernel, a++, sizeof grid, &grid);
    rc |= clSetKernelArg(st->kernel, a++, sizeof base, &base);
    rc |= clSetKernelArg(st->kernel, a++, sizeof base_pitch, &base_pitch);
    rc |= clSetKernelArg(st->kernel, a++, sizeof dst, &dst);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->mode, &sc->mode);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->inv_f, &sc->inv_f);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->vol, &sc->vol);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->lo_inv, &sc->lo_inv);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->hi, &sc->hi);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->dims, &sc->dims);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->obs, &sc->obs);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->obs_w, &sc->obs_w);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->tau, &sc->tau);
    rc |= clSetKernelArg(st->kernel, a++, sizeof sc->parts, &sc->parts);
    rc |= clSetKernelArg(st->kernel, a++, sizeof dl, &dl);
    const cl_int bm_at = (cl_int)st->bmask_off;
    rc |= clSetKernelArg(st->kernel, a++, sizeof bm_at, &bm_at);
    if (rc != CL_SUCCESS)
        return CL_INVALID_KERNEL_ARGS;
    /* on a CPU device, one work-item a work-group: PoCL compiles a kernel
     * for each local size it runs, and left to choose, it picks one per ROI
     * and batch (and each block is work enough); elsewhere the driver's */
    static const size_t one[3] = {1, 1, 1};
    const size_t gs[3] = {(size_t)(roiv.s[2] + 15) / 16,
                          (size_t)(roiv.s[3] + st->block_rows - 1) / (size_t)st->block_rows,
                          tiles};
    return clEnqueueNDRangeKernel(st->cl->queue, st->kernel, 3, NULL, gs, st->cpu ? one : NULL,
                                  0, NULL, NULL);
}

/* The blocks of a scoring launch over the ROI (its partials a tile). */
static size_t score_blocks(const rd_cl *st, const rd_roi *roi)
{
    return (size_t)((roi->w + 15) / 16) *
           (size_t)((roi->h + st->block_rows - 1) / st->block_rows);
}

/* f rounded up to a multiple of 32 floats (128 bytes). */
static size_t align32(size_t f)
{
    return (f + 31) / 32 * 32;
}

/* What every call does first: the arena laid out for the n poses and
 * `cells` + 1 tile offsets (grown as needed), then every pose's records
 * filled into their slots (fill_records(): returns the slot count,
 * *same_slots, *reused). */
static ht_status prepare_fill(rd_cl *st, const ht_camera *cam, const rd_roi *roi,
                              const hm_geometry *geoms, size_t n, size_t cells, int *slots,
                              int *same_slots, size_t *reused, char *err, size_t err_len)
{
    st->rec_off = 0;
    st->first_off = align32(n * PER_POSE * RD_CL_FLOATS);
    st->base_off = align32(st->first_off + cells + 1);
    st->base_first_off = align32(st->base_off + PER_POSE * RD_CL_FLOATS);
    st->mask_off = align32(st->base_first_off + 2);
    st->bmask_off = align32(st->mask_off + 4 * (n + 1));
    st->arena_floats = align32(st->bmask_off + 2 * score_blocks(st, roi));
    if (st->arena_floats > st->arena_cap) {
        size_t c = st->arena_cap ? st->arena_cap : 8192;
        while (c < st->arena_floats)
            c *= 2;
        float *a = ht_aligned_alloc(128, c * sizeof(float));
        if (!a)
            return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory for %zu records", n);
        ht_aligned_free(st->arena);
        st->arena = a;
        st->arena_cap = c;
    }
    st->rec = st->arena + st->rec_off;
    st->tile_first = (int *)(st->arena + st->first_off);
    st->base_rec = st->arena + st->base_off;
    st->base_first = (int *)(st->arena + st->base_first_off);
    st->mask = (int *)(st->arena + st->mask_off);
    st->bmask = (int *)(st->arena + st->bmask_off);
    if (st->present_cap < n * PER_POSE) {
        unsigned char *pr = realloc(st->present, n * PER_POSE);
        if (pr)
            st->present = pr;
        uint32_t *cl = realloc(st->cls, n * PER_POSE * sizeof *cl);
        if (cl)
            st->cls = cl;
        if (!pr || !cl)
            return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory for the renderer");
        st->present_cap = n * PER_POSE;
    }
    *slots = fill_records(st, cam, roi, geoms, n, same_slots, reused);
    return HT_OK;
}

/* The tiles' offsets past the m packed records, nb base records, the base
 * tile's room when nb > 0 (w x h floats), and a buffer made over the
 * arena (*arena, released by the caller once the call's commands have
 * run). */
static ht_status finish_arena(rd_cl *st, const rd_roi *roi, size_t n, size_t cells, size_t m,
                              size_t nb, cl_mem *arena, char *err, size_t err_len)
{
    for (size_t g = n; g <= cells; g++) /* the grid's empty cells, and the end */
        st->tile_first[g] = (int)m;
    st->base_first[0] = 0;
    st->base_first[1] = (int)nb;
    if (nb) {
        ht_status s = grow_buffer(st, NULL, &st->base_tile, &st->base_tile_cap,
                                  (size_t)roi->w * (size_t)roi->h, sizeof(float), 4096, 1,
                                  "base tile", err, err_len);
        if (s != HT_OK)
            return s;
    }
    cl_int rc;
    *arena = clCreateBuffer(st->cl->context, CL_MEM_READ_ONLY | CL_MEM_USE_HOST_PTR,
                            st->arena_floats * sizeof(float), st->arena, &rc);
    if (rc != CL_SUCCESS) {
        *arena = NULL;
        return clx_fail(err, err_len, "clCreateBuffer(primitives)", rc);
    }
    return HT_OK;
}

/* After prepare_fill(), the batch as whole tiles: the records packed with
 * the shared primitives apart (pack_shared()), the buffer made, and the
 * shared primitives drawn into the base tile. *nb: how many were shared
 * (0: no base tile). */
static ht_status prepare_shared(rd_cl *st, const ht_camera *cam, const rd_roi *roi, size_t n,
                                size_t cells, int slots, int same_slots, cl_mem *arena,
                                size_t *nb, char *err, size_t err_len)
{
    *arena = NULL;
    const size_t m = pack_shared(st, n, slots, same_slots, nb);
    ht_status s = finish_arena(st, roi, n, cells, m, *nb, arena, err, err_len);
    if (s != HT_OK || !*nb)
        return s;
    /* the shared primitives into the base tile (a grid of one) */
    const cl_int2 one_tile = {{1, roi->w}};
    const cl_int rc = launch(st, *arena, st->base_off, st->base_first_off, cam_vec(cam),
                             roi_vec(roi), one_tile, *arena, 0, st->base_tile, 1, NULL, no_delta);
    return rc == CL_SUCCESS ? HT_OK : clx_fail(err, err_len, "render_tiles", rc);
}

/* cl_render() once the batch is packed: every tile's own primitives drawn
 * into `out` (over the base tile when there is one), then mapped for the
 * host. */
static ht_status render_batch(rd_cl *st, const ht_camera *cam, const rd_roi *roi,
                              const rd_layout *layout, cl_mem arena, size_t nb, float *out,
                              char *err, size_t err_len)
{
    cl_command_queue q = st->cl->queue;
    const size_t cells = (size_t)layout->cols * (size_t)layout->rows;
    const size_t bytes = layout->floats * sizeof(float);
    cl_int rc = CL_SUCCESS;
    cl_mem dst = clCreateBuffer(st->cl->context, CL_MEM_WRITE_ONLY | CL_MEM_USE_HOST_PTR, bytes,
                                out, &rc);
    if (rc != CL_SUCCESS)
        return clx_fail(err, err_len, "clCreateBuffer(depth tiles)", rc);
    const cl_int2 grid = {{layout->cols, layout->pitch}};
    rc = launch(st, arena, st->rec_off, st->first_off, cam_vec(cam), roi_vec(roi), grid,
                nb ? st->base_tile : arena, nb ? roi->w : 0, dst, cells, NULL, no_delta);
    if (rc != CL_SUCCESS) {
        clFinish(q);
        clReleaseMemObject(dst);
        return clx_fail(err, err_len, "render_tiles", rc);
    }
    /* the depth in `out` for the host: map (no copy with USE_HOST_PTR on a
     * CPU device), unmap */
    void *p = clEnqueueMapBuffer(q, dst, CL_TRUE, CL_MAP_READ, 0, bytes, 0, NULL, NULL, &rc);
    if (rc == CL_SUCCESS)
        rc = clEnqueueUnmapMemObject(q, dst, p, 0, NULL, NULL);
    const cl_int done = clFinish(q);
    if (rc == CL_SUCCESS)
        rc = done;
    clReleaseMemObject(dst);
    return rc == CL_SUCCESS ? HT_OK : clx_fail(err, err_len, "reading the depth tiles", rc);
}

/* The arena's buffer goes once its commands have run: after a call that
 * waited for the queue (a blocking read, a finish) they have; after an
 * error, wait. */
static void release_arena(rd_cl *st, cl_mem arena, ht_status s)
{
    if (!arena)
        return;
    if (s != HT_OK)
        clFinish(st->cl->queue);
    clReleaseMemObject(arena);
}

static ht_status cl_render(void *state, const ht_camera *cam, const rd_roi *roi,
                           const rd_layout *layout, const hm_geometry *geoms, size_t n,
                           float *out, char *err, size_t err_len)
{
    rd_cl *st = state;
    const size_t cells = (size_t)layout->cols * (size_t)layout->rows;
    size_t nb = 0;
    cl_mem arena = NULL;
    int slots = 0, same_slots = 0;
    size_t reused = 0;
    ht_status s = prepare_fill(st, cam, roi, geoms, n, cells, &slots, &same_slots, &reused, err,
                               err_len);
    if (s == HT_OK)
        s = prepare_shared(st, cam, roi, n, cells, slots, same_slots, &arena, &nb, err, err_len);
    if (s == HT_OK)
        s = render_batch(st, cam, roi, layout, arena, nb, out, err, err_len);
    release_arena(st, arena, s);
    return s;
}

static int cl_scores_in(const void *state, const clx_ctx *cl)
{
    const rd_cl *st = state;
    return cl && st->cl == cl;
}

/* A scoring launch's arguments for a->mode. */
static score_launch score_args(const rd_cl *st, const ht_camera *cam, const rd_score_args *a,
                               cl_mem arena)
{
    const score_launch sc = {
        (cl_int)a->mode,
        {{(cl_float)(1.0 / cam->fx), (cl_float)(1.0 / cam->fy)}},
        a->volume ? a->volume : arena,
        a->observed ? a->observed : arena,
        st->parts,
        {{a->lo[0], a->lo[1], a->lo[2], a->inv_voxel}},
        {{a->hi[0], a->hi[1], a->hi[2], 0.0f}},
        {{a->n[0], a->n[1], a->n[2], a->pitch}},
        cam->width,
        a->tau_mm,
    };
    return sc;
}

/* Room for `tiles` tiles of partials. */
static ht_status grow_parts(rd_cl *st, size_t tiles, size_t blocks, char *err, size_t err_len)
{
    void *host = st->parts_host;
    ht_status s = grow_buffer(st, &host, &st->parts, &st->parts_cap, tiles * blocks,
                              sizeof(cl_float4), 1024, 1, "partial sums", err, err_len);
    st->parts_host = host;
    return s;
}

/* Tile t's partials (read back) added in double, block by block, onto
 * *sum, *count and *data (the silhouette's pixels both show, as a count,
 * for RD_SCORE_SILHOUETTE). */
static void add_partials(const rd_cl *st, size_t t, size_t blocks, int mode, double *sum,
                         long *count, double *data)
{
    long c_all = 0, both = 0;
    double s_all = 0, d_all = 0;
    for (size_t b = t * blocks; b < (t + 1) * blocks; b++) {
        const cl_float4 *p = &st->parts_host[b];
        int32_t c, o;
        memcpy(&c, &p->s[1], sizeof c); /* the kernel's as_float(count) */
        memcpy(&o, &p->s[2], sizeof o);
        s_all += p->s[0];
        c_all += c;
        d_all += p->s[2];
        both += o;
    }
    *sum += s_all;
    *count += c_all;
    *data += mode == RD_SCORE_SILHOUETTE ? (double)both : d_all;
}

/* One scoring launch of `tiles` tiles over the ROI (records and offsets as
 * the arena holds them; base and base_pitch as launch()'s, dl its kind),
 * and its partials read back into st->parts_host, *blocks a tile. */
static ht_status score_tiles(rd_cl *st, const ht_camera *cam, const rd_roi *roi,
                             const rd_score_args *a, cl_mem arena, size_t tiles, cl_mem base,
                             cl_int base_pitch, cl_int4 dl, size_t *blocks, char *err,
                             size_t err_len)
{
    *blocks = score_blocks(st, roi);
    ht_status s = grow_parts(st, tiles, *blocks, err, err_len);
    if (s != HT_OK)
        return s;
    const score_launch sc = score_args(st, cam, a, arena);
    const cl_int2 grid = {{(cl_int)tiles, (cl_int)tiles * roi->w}}; /* one row, unused */
    cl_int rc = launch(st, arena, st->rec_off, st->first_off, cam_vec(cam), roi_vec(roi), grid,
                       base, base_pitch, arena, tiles, &sc, dl);
    if (rc == CL_SUCCESS)
        rc = clEnqueueReadBuffer(st->cl->queue, st->parts, CL_TRUE, 0,
                                 tiles * *blocks * sizeof(cl_float4), st->parts_host, 0, NULL,
                                 NULL);
    if (rc != CL_SUCCESS)
        return clx_fail(err, err_len,
                        dl.s[3] == RD_CL_DELTA ? "render_tiles (scoring differences)"
                                               : "render_tiles (scoring)",
                        rc);
    return HT_OK;
}

/* After prepare_shared(): the scoring launch, the partials read back and
 * added. */
static ht_status score_batch(rd_cl *st, const ht_camera *cam, const rd_roi *roi, size_t n,
                             const rd_score_args *a, cl_mem arena, size_t nb,
                             double *sums, long *counts, double *datas, char *err,
                             size_t err_len)
{
    size_t blocks = 0;
    ht_status s = score_tiles(st, cam, roi, a, arena, n, nb ? st->base_tile : arena,
                              nb ? roi->w : 0, no_delta, &blocks, err, err_len);
    if (s != HT_OK)
        return s;
    for (size_t k = 0; k < n; k++) {
        sums[k] = datas[k] = 0;
        counts[k] = 0;
        add_partials(st, k, blocks, a->mode, &sums[k], &counts[k], &datas[k]);
    }
    return HT_OK;
}

/* After choose_reference(): for each block of the launch (16 x
 * st->block_rows pixels, row-major, as the kernel's blocks), the mask of
 * the reference's nr records whose pixel box meets it, into st->bmask;
 * the test is the kernel's box_meets(), on the same floats, so that a
 * block keeps the records it kept when it tested each one itself. */
static void block_masks(rd_cl *st, const rd_roi *roi, size_t nr)
{
    const int gx = (roi->w + 15) / 16, gy = (roi->h + st->block_rows - 1) / st->block_rows;
    for (int j = 0; j < gy; j++) {
        const float by = (float)(j * st->block_rows), by1 = by + (float)(st->block_rows - 1);
        for (int i = 0; i < gx; i++) {
            const float bx = (float)(i * 16), bx1 = bx + 15.0f;
            uint32_t mk[2] = {0, 0};
            for (size_t r = 0; r < nr; r++) {
                const float *p = st->base_rec + r * RD_CL_FLOATS;
                if (!(p[16] > bx1 || p[18] < bx || p[17] > by1 || p[19] < by))
                    mk[r / 32] |= 1u << (r % 32);
            }
            const int t[2] = {(int)mk[0], (int)mk[1]};
            memcpy(st->bmask + 2 * ((size_t)j * (size_t)gx + (size_t)i), t, sizeof t);
        }
    }
}

/* The smallest stride >= 0.618 n that is coprime to n (1 for n <= 2):
 * score_deltas() takes its blocks that far apart. */
static int block_stride(int n)
{
    int st = (int)(0.618 * n);
    for (st = st < 1 ? 1 : st;; st++) {
        int a = st, b = n;
        while (b) {
            const int t = a % b;
            a = b;
            b = t;
        }
        if (a == 1)
            return st;
    }
}

/* A delta batch's launch of score_deltas (n + 1 tiles, the last the
 * reference; st->delta_items of them a work-item), its partials read
 * back into st->parts_host. */
static ht_status launch_deltas(rd_cl *st, const ht_camera *cam, const rd_roi *roi,
                               const rd_score_args *a, cl_mem arena, size_t n, cl_int4 dl,
                               size_t blocks, char *err, size_t err_len)
{
    const score_launch sc = score_args(st, cam, a, arena);
    const cl_int2 at = {{(cl_int)st->rec_off, (cl_int)st->first_off}};
    const cl_float4 camv = cam_vec(cam);
    const cl_int4 roiv = roi_vec(roi);
    const cl_int tiles = (cl_int)(n + 1);
    const cl_int per = st->delta_items > 0 && st->delta_items < tiles ? st->delta_items : tiles;
    const cl_int bm_at = (cl_int)st->bmask_off;
    const cl_int gx = (roi->w + 15) / 16, gy = (roi->h + st->block_rows - 1) / st->block_rows;
    const cl_int stride = block_stride(gx * gy);
    cl_kernel k = st->k_deltas;
    cl_uint i = 0;
    cl_int rc = clSetKernelArg(k, i++, sizeof arena, &arena);
    rc |= clSetKernelArg(k, i++, sizeof at, &at);
    rc |= clSetKernelArg(k, i++, sizeof camv, &camv);
    rc |= clSetKernelArg(k, i++, sizeof roiv, &roiv);
    rc |= clSetKernelArg(k, i++, sizeof sc.mode, &sc.mode);
    rc |= clSetKernelArg(k, i++, sizeof sc.inv_f, &sc.inv_f);
    rc |= clSetKernelArg(k, i++, sizeof sc.vol, &sc.vol);
    rc |= clSetKernelArg(k, i++, sizeof sc.lo_inv, &sc.lo_inv);
    rc |= clSetKernelArg(k, i++, sizeof sc.hi, &sc.hi);
    rc |= clSetKernelArg(k, i++, sizeof sc.dims, &sc.dims);
    rc |= clSetKernelArg(k, i++, sizeof sc.obs, &sc.obs);
    rc |= clSetKernelArg(k, i++, sizeof sc.obs_w, &sc.obs_w);
    rc |= clSetKernelArg(k, i++, sizeof sc.tau, &sc.tau);
    rc |= clSetKernelArg(k, i++, sizeof sc.parts, &sc.parts);
    rc |= clSetKernelArg(k, i++, sizeof dl, &dl);
    rc |= clSetKernelArg(k, i++, sizeof bm_at, &bm_at);
    rc |= clSetKernelArg(k, i++, sizeof tiles, &tiles);
    rc |= clSetKernelArg(k, i++, sizeof per, &per);
    rc |= clSetKernelArg(k, i++, sizeof gx, &gx);
    rc |= clSetKernelArg(k, i++, sizeof gy, &gy);
    rc |= clSetKernelArg(k, i++, sizeof stride, &stride);
    if (rc != CL_SUCCESS)
        return clx_fail(err, err_len, "score_deltas' arguments", CL_INVALID_KERNEL_ARGS);
    /* one work-item a work-group on a CPU device, as launch() */
    static const size_t one[1] = {1};
    const size_t gs[1] = {(size_t)gx * (size_t)gy * (size_t)((tiles + per - 1) / per)};
    rc = clEnqueueNDRangeKernel(st->cl->queue, k, 1, NULL, gs, st->cpu ? one : NULL, 0, NULL,
                                NULL);
    if (rc == CL_SUCCESS)
        rc = clEnqueueReadBuffer(st->cl->queue, st->parts, CL_TRUE, 0,
                                 (size_t)tiles * blocks * sizeof(cl_float4), st->parts_host, 0,
                                 NULL, NULL);
    return rc == CL_SUCCESS ? HT_OK : clx_fail(err, err_len, "score_deltas", rc);
}

/* After choose_reference(), the batch as differences from the reference
 * (nr records in st->base_rec), in one launch of n + 1 tiles: the poses'
 * own records packed into tiles 0 .. n - 1, and tile n the reference,
 * scored whole; each pose's cost is the reference's plus its
 * differences. */
static ht_status score_delta(rd_cl *st, const ht_camera *cam, const rd_roi *roi, size_t n,
                             size_t nr, const rd_score_args *a, cl_mem *arena, double *sums,
                             long *counts, double *datas, char *err, size_t err_len)
{
    const size_t m = pack_tiles(st, n, NULL);
    block_masks(st, roi, nr);
    const int ref_tile[4] = {0, 0, 1, 0};
    memcpy(st->mask + 4 * n, ref_tile, sizeof ref_tile);
    ht_status s = finish_arena(st, roi, n, n + 1, m, 0, arena, err, err_len);
    const cl_int4 dl = {{(cl_int)st->base_off, (cl_int)nr, (cl_int)st->mask_off, RD_CL_DELTA}};
    size_t blocks = score_blocks(st, roi);
    if (s == HT_OK && st->delta_items != 0) {
        s = grow_parts(st, n + 1, blocks, err, err_len);
        if (s == HT_OK)
            s = launch_deltas(st, cam, roi, a, *arena, n, dl, blocks, err, err_len);
    } else if (s == HT_OK) {
        s = score_tiles(st, cam, roi, a, *arena, n + 1, *arena, 0, dl, &blocks, err, err_len);
    }
    if (s != HT_OK)
        return s;
    double ref_sum = 0, ref_data = 0;
    long ref_count = 0;
    add_partials(st, n, blocks, a->mode, &ref_sum, &ref_count, &ref_data);
    for (size_t k = 0; k < n; k++) {
        sums[k] = ref_sum;
        counts[k] = ref_count;
        datas[k] = ref_data;
        add_partials(st, k, blocks, a->mode, &sums[k], &counts[k], &datas[k]);
    }
    return HT_OK;
}

/* The batch scored: as differences from a reference when its poses
 * differ in few records (a record that differs counts twice, the pose's
 * and the reference's it replaces; at most as many as the batch's
 * records), else in one launch (after the base tile's, if any). Partials
 * of blocks of 16 x st->block_rows pixels, added per tile here in double,
 * block by block. */
static ht_status cl_score(void *state, const ht_camera *cam, const rd_roi *roi,
                          const hm_geometry *geoms, size_t n, const rd_score_args *a,
                          double *sums, long *counts, double *data, char *err,
                          size_t err_len)
{
    rd_cl *st = state;
    size_t nb = 0, nr = 0, total = 0;
    cl_mem arena = NULL;
    int slots = 0, same_slots = 0;
    st->last_delta = 0;
    /* room for n + 1 tiles: a delta batch's reference is one */
    size_t reused = 0;
    ht_status s = prepare_fill(st, cam, roi, geoms, n, n + 1, &slots, &same_slots, &reused, err,
                               err_len);
    if (s != HT_OK)
        return s;
    /* a batch whose poses share no primitive with their neighbours (a
     * palm step's) is scored whole without looking for a reference */
    st->last_delta = !a->whole && n >= 2 && reused > 0 && same_slots &&
                     choose_reference(st, n, slots, &nr, &total) <= total;
    if (st->last_delta) {
        s = score_delta(st, cam, roi, n, nr, a, &arena, sums, counts, data, err, err_len);
    } else {
        s = prepare_shared(st, cam, roi, n, n, slots, same_slots, &arena, &nb, err, err_len);
        if (s == HT_OK)
            s = score_batch(st, cam, roi, n, a, arena, nb, sums, counts, data, err, err_len);
    }
    release_arena(st, arena, s);
    return s;
}

static int cl_scored_as_differences(const void *state)
{
    return ((const rd_cl *)state)->last_delta;
}

static void cl_set_delta_items(void *state, int items)
{
    ((rd_cl *)state)->delta_items = items < 0 ? RD_CL_DELTA_ALL : items;
}

const rd_backend rd_backend_cl = {
    .name = "opencl",
    .create = cl_create,
    .create_in = cl_create_in,
    .destroy = cl_destroy,
    .render = cl_render,
    .scores_in = cl_scores_in,
    .score = cl_score,
    .scored_as_differences = cl_scored_as_differences,
    .set_delta_items = cl_set_delta_items,
};
