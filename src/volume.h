/* Distance volume CV of the observed cloud A: voxelize A into a box with a
 * margin, then the exact 3D Euclidean distance transform of Meijster,
 * Roerdink and Hesselink (2000), one pass per axis. OpenCL, or the plain-C
 * reference when no OpenCL context is given. The volume stays where it was
 * computed (device or host) so the cost stage can read it in place. */
#ifndef HT_VOLUME_H
#define HT_VOLUME_H

#include <stddef.h>
#include <stdint.h>

#include "clctx.h"
#include "handtrack.h"

typedef struct vol_params {
    double voxel_mm;    /* cubic voxel side, > 0 (default 2)  */
    double margin_mm;   /* box margin around A, >= 0 (default 30) */
    size_t max_voxels;  /* cap on nx * ny * nz (default 64 Mi)  */
} vol_params;

void vol_params_default(vol_params *p);

/* Geometry of a computed volume. Voxel (x, y, z) has its centre at
 * origin_mm + voxel_mm * (x + 0.5, y + 0.5, z + 0.5), and its distance at
 * data[(z * ny + y) * pitch + x], pitch >= nx (rows padded so that
 * power-of-two sizes do not thrash the cache; see vol_pitch_for()).
 * Distances in mm, float32. */
typedef struct vol_grid {
    int nx, ny, nz;
    int pitch;
    double origin_mm[3];
    double voxel_mm;
} vol_grid;

typedef struct vol_ctx vol_ctx;

/* cl: NULL for the plain-C backend, else the context to run on (borrowed:
 * it must outlive the vol_ctx). */
ht_status vol_create(clx_ctx *cl, vol_ctx **out, char *err, size_t err_len);
void vol_destroy(vol_ctx *v);

/* Voxelizes the n points (xyz interleaved, mm) and runs the EDT. p NULL:
 * vol_params_default(). The box is the bounding box of the finite points
 * grown by margin_mm on every side: origin = min - margin, and
 * n = floor((max - min + 2 margin) / voxel) + 1 voxels per axis; a point
 * marks the voxel floor((p - origin) / voxel). Points with a coordinate that
 * is not finite are skipped; HT_ERR_EMPTY when none is left (or n is 0).
 * HT_ERR_INVALID_ARG for voxel_mm <= 0, margin_mm < 0, non-finite
 * parameters or max_voxels 0. HT_ERR_SIZE, before any allocation, when the
 * box exceeds p->max_voxels or a side exceeds VOL_MAX_SIDE.
 * On the OpenCL backend the work is enqueued on cl->queue and not waited
 * for: kernels enqueued after it on that (in-order) queue see the volume. */
ht_status vol_build(vol_ctx *v, const float *points_xyz, size_t n, const vol_params *p,
                    vol_grid *grid, char *err, size_t err_len);

/* Waits until the work vol_build() enqueued has run (OpenCL; nothing to
 * wait for on the C backend), so that its time can be told apart from what
 * comes after it on the queue. */
ht_status vol_finish(vol_ctx *v, char *err, size_t len);

/* Copies the last volume to dst as nx * ny * nz floats, [z][y][x], unpadded
 * (blocking). HT_ERR_STATE when there is no last volume. */
ht_status vol_read(vol_ctx *v, float *dst, char *err, size_t err_len);

/* The last volume in place: the device buffer (OpenCL backend, else NULL)
 * and the host array (C backend, else NULL), both in the padded layout.
 * NULL (and vol_last_grid NULL) when there is no last volume. The buffer may
 * be larger than the grid and is replaced when a later volume outgrows it. */
cl_mem vol_device_buffer(const vol_ctx *v);
const float *vol_host_data(const vol_ctx *v);
const vol_grid *vol_last_grid(const vol_ctx *v);

/* A copy of the last volume that outlives later vol_build() calls (the
 * calibration keeps one per frame): the device buffer copied on the device
 * (enqueued on the queue, so kernels after it see the copy), or the host
 * array copied; padded layout. Release with vol_kept_release(). */
typedef struct vol_kept {
    vol_grid grid;
    cl_mem device; /* OpenCL backend, else NULL */
    float *host;   /* C backend, else NULL */
} vol_kept;
ht_status vol_keep_last(vol_ctx *v, vol_kept *out, char *err, size_t len);
void vol_kept_release(vol_kept *k);

/* Largest accepted side of a volume, in voxels: keeps every squared voxel
 * distance (at most nx^2 + ny^2 + nz^2) and every intermediate of the EDT in
 * an int32. */
#define VOL_MAX_SIDE 16384
/* "No feature voxel seen yet" in a grid of squared distances: the bits of
 * a float +infinity, larger than any squared distance (<= 3 * 16384^2). */
#define VOL_EDT_INF 0x7f800000

/* The row pitch (in voxels) used for a volume nx voxels wide: nx rounded up
 * to 16 (64-byte rows), plus 16 when that is a multiple of 128 voxels (512
 * bytes), so that walking a column does not map every row onto the same few
 * cache sets. Voxels x >= nx of a row (the padding) hold +infinity. */
int vol_pitch_for(int nx);

/* Plain-C Meijster EDT in place on squared distances: `g` holds
 * nz * ny * pitch values in the padded layout, 0 at feature voxels and
 * VOL_EDT_INF elsewhere. On return each voxel (x < nx) holds its squared
 * distance, in voxel units, to the nearest feature voxel (VOL_EDT_INF when
 * there is no feature voxel at all). Sides must be 1 .. VOL_MAX_SIDE. The
 * test oracle for the kernels, and the fallback backend. HT_ERR_NO_MEMORY
 * when its line buffers cannot be allocated. */
ht_status vol_edt_reference(int32_t *g, int nx, int ny, int nz, int pitch);

/* Internal entry point for tests and benchmarks: the EDT of a given occupancy
 * grid on v's backend (OpenCL kernels or vol_edt_reference). occ: nx*ny*nz
 * bytes [z][y][x], non-zero = feature voxel. d2: nx*ny*nz squared distances
 * in voxel units [z][y][x] (VOL_EDT_INF everywhere when occ has no feature).
 * Reuses v's buffers: afterwards v has no last volume (vol_read says so). */
ht_status vol_edt_squared(vol_ctx *v, const uint8_t *occ, int nx, int ny, int nz,
                          int32_t *d2, char *err, size_t err_len);

/* The geometry vol_build would use for these points (same checks and
 * statuses, nothing allocated); *n_finite receives the number of points
 * used (may be NULL). */
ht_status vol_layout(const float *points_xyz, size_t n, const vol_params *p,
                     vol_grid *grid, size_t *n_finite, char *err, size_t err_len);
/* Marks the feature voxels of the points in occ (grid->nx * ny * nz bytes,
 * [z][y][x], unpadded, zeroed by the caller) with 1, as vol_build does. */
void vol_occupancy(const float *points_xyz, size_t n, const vol_grid *grid, uint8_t *occ);

/* "OpenCL" or "C". */
const char *vol_backend_name(const vol_ctx *v);

/* Tuning and test knobs of the OpenCL backend (no effect on the C one).
 * The row and depth passes have four kernels: TILE stages each work-group's
 * lines in local memory (the default where the tile fits the device's local
 * memory and the line fits VOL_LINE_MAX), PRIVATE reads the lines in place
 * with the parabola stacks in private memory (line <= VOL_LINE_MAX), SCRATCH
 * keeps the stacks in global memory (any length). AUTO picks the first that
 * fits; a forced kernel that does not fit a line falls back to SCRATCH.
 * device_voxelize: 1 (default) fills the grid and marks the feature voxels
 * with kernels, 0 does it on the host and uploads the grid. */
#define VOL_LINE_MAX 1024
/* SITES (AUTO's choice on a CPU device where it fits) takes 16 lines at
 * once, each output the least over every site of the pass's feature range
 * (at most VOL_SITES_MAX sites on a CPU device, VOL_SITES_MAX_OTHER on
 * others, lines at most VOL_SITES_LINE_MAX long: the same integers as the
 * envelope); where it does not fit, forced or not, the pass goes on as
 * AUTO does on other devices. */
#define VOL_SITES_MAX 128
#define VOL_SITES_MAX_OTHER 16
#define VOL_SITES_LINE_MAX 2896
typedef enum vol_line_kernel {
    VOL_LINES_AUTO = 0,
    VOL_LINES_TILE,
    VOL_LINES_PRIVATE,
    VOL_LINES_SCRATCH,
    VOL_LINES_SITES
} vol_line_kernel;
void vol_set_line_kernel(vol_ctx *v, vol_line_kernel k);
void vol_set_device_voxelize(vol_ctx *v, int on);
/* int4 a work-item of the grid's fill kernel (edt_fill): 0 the device's
 * default (a run of 1024 on a CPU device, else 1, in groups of 64). */
void vol_set_fill_run(vol_ctx *v, unsigned run);

/* The size of a device buffer made for `asked` bytes: a quarter more, so
 * that a volume growing by a few voxels a frame does not make a new buffer
 * each frame (a fresh buffer's first touch costs its page faults), but no
 * more than max_alloc (the device's CL_DEVICE_MAX_MEM_ALLOC_SIZE; 0: no
 * limit) unless asked is more already. */
size_t vol_buffer_bytes(size_t asked, unsigned long long max_alloc);

#endif
