/* Costs of a batch of rendered poses against one observed frame.
 *
 * The paper's dissimilarity (Ben-Henia & Bouakaz, eq. 3)
 *     F(A, B) = (1/|B|) sum_{b in B} CV[b]
 * where A is the observed cloud, CV its distance volume (volume.h) and B the
 * model cloud of one pose: every rendered tile pixel with depth Z > 0,
 * back-projected with the camera's intrinsics, u = roi.u0 + x, v = roi.v0 + y,
 *     b = ((u - cx) Z / fx, (v - cy) Z / fy, Z).
 * For a whole batch this is one OpenCL kernel launch (kernels/cost.cl): one
 * work-group per pose, each work-item reducing a block of whole tile rows to
 * a float (sum, count); the host adds a pose's partials in double and
 * F = sum / count.
 * A plain-C version of every step is the fallback without OpenCL and the
 * tests' oracle.
 *
 * The two-sided cost reads the observed (segmented) depth image O as well,
 * in the same pass:
 *   HT_COST_FD          F (trilinear) + w D, with the data term
 *                       D = (1/|O|) sum_{o in O} min(|z_o - z_B(o)|, tau),
 *                       tau where the model does not render at o. Only
 *                       pixels where both show need a read:
 *                       D = (tau |O| - S) / |O|,
 *                       S = sum_{model pixels p, O(p) > 0} max(tau - |z_O(p) - z_B(p)|, 0),
 *                       so observed pixels outside the rendered region
 *                       count tau exactly, through |O|. The kernel reduces
 *                       (sum F, count, S) per pose. w = 0 gives F's bits.
 *
 * The baselines read the same tiles and return the same per-pose costs:
 *   HT_COST_D1_MODEL    exact mean distance, model to observation:
 *                       (1/|B|) sum_{b in B} min_{a in A} |a - b|
 *                       (the direction of F)
 *   HT_COST_D2_MODEL    exact directed Hausdorff distance, model to
 *                       observation: max_{b in B} min_{a in A} |a - b|
 *                       (Taha & Hanbury 2015 early break, fixed seed)
 *   HT_COST_D1_DATA     the paper's eq. 1, observation to model:
 *                       (1/|A|) sum_{a in A} min_{b in B} |a - b|
 *   HT_COST_D2_DATA     the paper's eq. 2: max_{a in A} min_{b in B} |a - b|
 *                       (both by exact nearest-neighbour queries in a
 *                       uniform grid over each pose's B)
 *   HT_COST_SILHOUETTE  after Henia et al. 2010: |M xor O| / |M or O|, M the
 *                       model's silhouette (tile pixels > 0) and O the
 *                       observation's (segmented depth > 0) over the whole
 *                       image: observed pixels outside the ROI count as
 *                       disagreement, since no tile can cover them.
 *
 * Lookups (x = a point in camera mm, s = voxel_mm):
 *   nearest    the value of the voxel that contains x (the paper's
 *              CV[bx][by][bz]);
 *   trilinear  interpolation between the 8 voxel centres around x, the grid
 *              coordinate clamped to the outermost centres (default).
 * A point outside the volume's box costs |x - q| + lookup(q), q the point of
 * the box nearest to x.
 *
 * What these values bound. Let D(x) = min_a |x - a| be the exact distance to
 * A, and assume (as vol_build guarantees) that A lies inside the box.
 *   - Inside the box, |lookup(x) - D(x)| <= sqrt(3) s = one voxel diagonal,
 *     for both lookups: half a diagonal because CV holds centre-to-feature-
 *     centre distances (each point of A is within half a diagonal of its
 *     voxel's centre), and half a diagonal for reading CV at a centre near x
 *     (D is 1-Lipschitz; for trilinear, sum_i w_i |c_i - x| <= sqrt(3)/2 s).
 *     So |F - d1| <= sqrt(3) s for a model cloud inside the box.
 *   - Outside the box the cost is NOT a lower bound of D(x). It satisfies
 *         dist(x, box) <= cost(x)                       (a lower bound of D),
 *         D(x) - sqrt(3) s <= cost(x)                   (triangle inequality),
 *         cost(x) <= D(x) + 2 dist(x, box) + sqrt(3) s,
 *     and equals D(x) up to the lookup error when x, q and x's nearest point
 *     of A are collinear. It is continuous across the box surface and grows
 *     at least as fast as the distance to the box, which is what a direct
 *     search needs from a pose drifting out of the volume.
 *   - Nearest lookups of A's own points read feature voxels: F(A, A) = 0
 *     exactly. Trilinear lookups of A's own points read up to sqrt(3/2) s
 *     (the corners of the cell around b are at most a cell diagonal from
 *     b's feature centre; Jensen over the trilinear weights), so
 *     0 <= F_trilinear(A, A) <= sqrt(3/2) s.
 *
 * A pose that renders no pixel costs +INFINITY under every kind, so no pose
 * that renders one can beat it (never 0/0, never NaN).
 *
 * Thread safety: one cost_ctx must not be used by two threads at once. The
 * reference functions and a cost_cloud (after creation) are read-only and
 * may be shared between threads. */
#ifndef HT_COST_H
#define HT_COST_H

#include <stddef.h>
#include <stdint.h>

#include "clctx.h"
#include "handtrack.h"
#include "render.h"
#include "volume.h"

/* Alignment of cost_tiles_acquire()'s buffer and the alignment a caller's own
 * tile array needs to be read without a copy (CL_MEM_USE_HOST_PTR: PoCL
 * wants CL_DEVICE_MEM_BASE_ADDR_ALIGN, 1024 bits). A caller's array that is
 * not aligned still works, through one copy per evaluation. */
#define COST_TILE_ALIGN 128

typedef enum cost_lookup { COST_LOOKUP_NEAREST = 0, COST_LOOKUP_TRILINEAR } cost_lookup;

/* The distance volume of A as the cost stage reads it: its geometry and the
 * data in vol_grid's padded layout, on the device, on the host, or both.
 * From a vol_ctx: cost_volume_from(); in tests: filled by hand. */
typedef struct cost_volume {
    vol_grid grid;
    cl_mem device;     /* read by the OpenCL backend; NULL if none  */
    const float *host; /* read by the C backend; NULL if none       */
} cost_volume;

/* The last volume of v (device buffer or host data, whichever it has);
 * a zero grid when v has none. Inline, so that the cost module itself does
 * not depend on a vol_ctx (its tests give volumes directly). */
static inline void cost_volume_from(const vol_ctx *v, cost_volume *out)
{
    const vol_grid *g = vol_last_grid(v);
    const vol_grid zero = {0, 0, 0, 0, {0, 0, 0}, 0};
    out->grid = g ? *g : zero;
    out->device = vol_device_buffer(v);
    out->host = vol_host_data(v);
}

/* The observed cloud A prepared for the exact baselines d1 and d2: a uniform
 * grid over A for exact nearest-neighbour queries, and A in a fixed random
 * order for the Hausdorff early break. Built once per frame. */
typedef struct cost_cloud cost_cloud;

/* Points that are not finite are skipped; HT_ERR_EMPTY when none is left. */
ht_status cost_cloud_create(const float *points_xyz, size_t n, cost_cloud **out,
                            char *err, size_t err_len);
void cost_cloud_destroy(cost_cloud *c);
size_t cost_cloud_size(const cost_cloud *c);

/* The segmented observed depth as the two-sided cost reads it: the image
 * (camera size, mm, > 0 = hand) on the host, the same on the device (or
 * NULL), and its number of hand pixels |O|. From cost_depth_make(). */
typedef struct cost_depth {
    const uint16_t *host;
    cl_mem device;
    size_t count;
} cost_depth;

/* Everything a frame offers the costs. Each kind needs its members:
 * F_* the volume, D1/D2 the cloud, SILHOUETTE the segmented depth image
 * (cam->width * cam->height values, > 0 = hand), FD the volume and the
 * depth. */
typedef struct cost_observation {
    const cost_volume *volume;
    const cost_cloud *cloud;
    const uint16_t *mask_depth_mm;
    const cost_depth *depth;
} cost_observation;

/* A rendered batch, as rd_render() wrote it (render.h's tile layout). */
typedef struct cost_batch {
    const ht_camera *cam;
    rd_roi roi;
    rd_layout layout;
    const float *tiles; /* layout.floats floats */
    size_t n;           /* poses in the batch, 1..max_batch */
} cost_batch;

typedef struct cost_ctx cost_ctx;

/* cl: NULL for the plain-C backend, else the OpenCL context (borrowed: it
 * must outlive the cost_ctx); the kernels are built here. max_batch: most
 * poses one cost_eval() takes (>= 1). tile_floats: the capacity of the tile
 * buffer (>= 1), e.g. the renderer's fb_w * fb_h. */
ht_status cost_create(clx_ctx *cl, size_t max_batch, size_t tile_floats,
                      cost_ctx **out, char *err, size_t err_len);
void cost_destroy(cost_ctx *c);

/* The context's tile buffer (COST_TILE_ALIGN-aligned, tile_floats floats),
 * ready for the host to write: render into it, then call cost_eval() with
 * batch.tiles set to it, which the OpenCL backend then reads in place
 * (CL_MEM_USE_HOST_PTR, through a buffer object made for that one launch
 * and released before cost_eval() returns, so that the host owns the array
 * between calls without a map or unmap). The same pointer is returned
 * every time. */
ht_status cost_tiles_acquire(cost_ctx *c, float **tiles, char *err, size_t err_len);
size_t cost_tiles_capacity(const cost_ctx *c);
size_t cost_max_batch(const cost_ctx *c);

/* Costs of the batch's poses under `kind` into costs[0..n-1]. F runs on the
 * OpenCL device when the context has one and the volume has a device
 * buffer, else in C on volume->host; the baselines run in C.
 * HT_ERR_INVALID_ARG: NULL pointers, n == 0, an unknown kind, a missing
 * observation member, a bad ROI. HT_ERR_SIZE: n > max_batch, a layout whose
 * grid holds fewer than n tiles or whose pitch is not cols * roi.w, or
 * layout.floats over the tile capacity (for the context's own buffer) or
 * not equal to pitch * rows * roi.h. */
ht_status cost_eval(cost_ctx *c, ht_cost kind, const cost_observation *obs,
                    const cost_batch *batch, double *costs, char *err, size_t err_len);

/* A batch's per-pose sums as a scoring renderer returns them (rd_score()),
 * each array max_batch long: cost_eval_poses() fills the context's own,
 * cost_score_poses() a caller's. */
typedef struct cost_sums {
    double *sums;
    long *counts;
    double *data_sums;
} cost_sums;

/* Whether cost_eval_poses() has renderer r score `kind` against obs (F,
 * FD and the silhouette with their buffers on the device, r the ray caster
 * in c's OpenCL context) rather than render depth tiles. */
int cost_scores_in_renderer(const cost_ctx *c, const rd_renderer *r, ht_cost kind,
                            const cost_observation *obs);

/* cost_eval_poses() where the renderer scores, with the sums in the
 * caller's m instead of the context's (cost_last_sums() does not see
 * them): so that another thread can score batches with its own renderer
 * while this context's owner scores its own. The renderer was made with
 * rd_create_in() on cl, the context's OpenCL context with a command queue
 * of its own (a copy of c's clx_ctx but for the queue), so that the two
 * threads' launches run side by side. It reads c only. HT_ERR_UNSUPPORTED
 * when the renderer cannot score `kind` there (cost_eval_poses() would
 * render depth tiles into the context's buffer instead). */
ht_status cost_score_poses(const cost_ctx *c, const clx_ctx *cl, rd_renderer *r, ht_cost kind,
                           const cost_observation *obs, const ht_camera *cam,
                           const rd_roi *roi, const hm_geometry *geoms, size_t n,
                           const cost_sums *m, double *costs, char *err, size_t err_len);

/* The arguments with which cost_eval_poses() has a renderer score in
 * `mode`: the context's OpenCL context and data term's tau, obs's volume
 * (every mode but the silhouette) and observed depth (FD, the silhouette)
 * on the device; whole 0 (the renderer may score differences). */
void cost_score_args(const cost_ctx *c, rd_score_mode mode, const cost_observation *obs,
                     rd_score_args *a);

/* Costs of n poses' geometry under `kind`, rendered by r over the ROI, into
 * costs[0..n-1]. Where the renderer can score in this context's OpenCL
 * context (rd_can_score(): the ray caster made with rd_create_in() on the
 * context given to cost_create()) and the kind is F, FD or the silhouette
 * with their buffers on the device, it does, and no depth tile is made:
 * the same per-pixel values, summed in another order. Otherwise the poses
 * are rendered into the context's tile buffer and scored by cost_eval().
 * n: at most cost_max_batch() and the tiles of roi size that the
 * renderer's framebuffer holds. The silhouette reads obs->depth when it is
 * set (its count and device copy), else mask_depth_mm. *render_s (may be
 * NULL) receives the seconds spent rendering, apart from the costs; a
 * scoring renderer's time is all render. Returns 1 in *scored (may be
 * NULL) when the renderer scored. */
ht_status cost_eval_poses(cost_ctx *c, rd_renderer *r, ht_cost kind,
                          const cost_observation *obs, const ht_camera *cam, const rd_roi *roi,
                          const hm_geometry *geoms, size_t n, double *costs, double *render_s,
                          int *scored, char *err, size_t err_len);

/* The observed depth of a frame for HT_COST_FD: counts its hand pixels and,
 * with an OpenCL backend, copies it to a device buffer once (the kernel
 * then reads it for every pose of every batch). `mask` (cam size) must
 * outlive *out; release the buffer with cost_depth_release(). */
ht_status cost_depth_make(cost_ctx *c, const ht_camera *cam, const uint16_t *mask,
                          cost_depth *out, char *err, size_t err_len);
void cost_depth_release(cost_depth *d);

/* The two-sided cost's weight w >= 0 and truncation tau > 0 (mm); defaults
 * 1 and 25. HT_ERR_INVALID_ARG when out of range. */
ht_status cost_set_data_term(cost_ctx *c, double weight, double tau_mm);

/* Tuning knob of the OpenCL backend: work-items per pose, each taking
 * ceil(roi.h / wg) rows (rounded down to a power of two, at most what the
 * device allows; default 16). Returns the size now in use; 0 for the C
 * backend. */
size_t cost_set_work_group(cost_ctx *c, size_t wg);

/* Per-pose sums and model-pixel counts of the last F or FD evaluation (n
 * values each), for throughput figures. NULL before the first one. The
 * data sums S of the last FD evaluation (NULL before one). */
const double *cost_last_sums(const cost_ctx *c);
const long *cost_last_counts(const cost_ctx *c);
const double *cost_last_data_sums(const cost_ctx *c);

/* ---- plain-C reference (cost_ref.c): the fallback and the tests' oracle */

/* The volume and camera as the kernel and the C lookup both see them:
 * float values derived once from the double geometry, so that both compute
 * the same float operations on the same inputs. */
typedef struct cost_vparams {
    float lo[3], hi[3]; /* the box: origin and origin + voxel_mm * n */
    float inv_voxel;    /* 1 / voxel_mm */
    int n[3], pitch;
} cost_vparams;
void cost_vparams_of(const vol_grid *g, cost_vparams *p);

/* One lookup at x (camera mm) with the outside rule above. data: the padded
 * layout of g. Computed in float with the same operations as the kernel. */
float cost_lookup_ref(const vol_grid *g, const float *data, cost_lookup lk,
                      const float x[3]);

/* Back-projects tile k of the batch into xyz (capacity roi.w * roi.h points)
 * and returns the number of model pixels. */
size_t cost_tile_points(const cost_batch *b, size_t k, float *xyz);

/* F's sum and count for tile k, one pose, in C (double accumulation):
 * cost_fd_tile_ref() without the depth image. */
void cost_f_tile_ref(const cost_batch *b, size_t k, const vol_grid *g,
                     const float *data, cost_lookup lk, double *sum, long *count);

/* FD's three sums for tile k, one pose, in C (double accumulation): F's
 * sum and count, and the data sum S over the model pixels where `depth`
 * (the whole camera image) is > 0 of max(tau - |z_O - z_B|, 0), each term
 * in float as the kernel has it. depth NULL: F alone, S = 0. */
void cost_fd_tile_ref(const cost_batch *b, size_t k, const vol_grid *g, const float *data,
                      cost_lookup lk, const uint16_t *depth, float tau_mm, double *sum,
                      long *count, double *data_sum);
/* The per-pixel data term: max(tau - |zo - zb|, 0) in float (zo > 0). */
float cost_data_term_ref(float zo, float zb, float tau_mm);

/* The exact baselines for one model cloud B (xyz, nb points): mean and max
 * over B of the distance to the nearest point of A. +INFINITY when nb == 0.
 * Squared distances are computed in double from the float coordinates, so
 * the results equal a brute-force loop written the same way, bit for bit. */
double cost_d1_ref(const cost_cloud *a, const float *b_xyz, size_t nb);
double cost_d2_ref(const cost_cloud *a, const float *b_xyz, size_t nb);
/* Squared distance (double) from x to the nearest point of A, exact. */
double cost_cloud_nearest_sq(const cost_cloud *a, const float x[3]);
/* The paper's direction for one model cloud B given as a grid of its own
 * (cost_cloud_create() over B): max over the points of A (xyz, na) of the
 * distance to the nearest point of B, double; +INFINITY when B is NULL (no
 * model pixel). The mean (d1) is cost_d1_ref() with the roles swapped:
 * cost_d1_ref(B's grid, A's points, na). */
double cost_d2_data_ref(const cost_cloud *b, const float *a_xyz, size_t na);
/* A's finite points in the fixed order of the cloud (n = cost_cloud_size()). */
const float *cost_cloud_points(const cost_cloud *c);

/* Silhouette cost of tile k against the observed mask (the whole image). */
double cost_silhouette_tile_ref(const cost_batch *b, size_t k,
                                const uint16_t *mask_depth_mm, size_t observed_total);
/* The silhouette cost of a pose with `model` model pixels, `both` of them
 * observed, against `observed_total` observed pixels in all; +INFINITY
 * when model is 0. */
double cost_silhouette_of(size_t model, size_t both, size_t observed_total);
/* Pixels > 0 in the whole segmented image. */
size_t cost_mask_count(const ht_camera *cam, const uint16_t *mask_depth_mm);

#endif
