/* Distance volume CV of the observed cloud A: voxelize A into a box with a
 * margin, then the exact 3D Euclidean distance transform of Meijster,
 * Roerdink and Hesselink (2000), one pass per axis. OpenCL, or the plain-C
 * reference when no OpenCL context is given. The volume stays where it was
 * computed (device or host) so the cost stage can read it in place. */
#ifndef HT_VOLUME_H
#define HT_VOLUME_H

#include <stddef.h>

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
 * power-of-two sizes do not thrash the cache). Distances in mm, float32. */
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

/* Voxelizes the n points (xyz interleaved, mm) and runs the EDT. Points that
 * are not finite are skipped; HT_ERR_EMPTY when none is left. HT_ERR_SIZE,
 * before any allocation, when the box exceeds p->max_voxels. */
ht_status vol_build(vol_ctx *v, const float *points_xyz, size_t n, const vol_params *p,
                    vol_grid *grid, char *err, size_t err_len);

/* Copies the last volume to dst as nx * ny * nz floats, [z][y][x], unpadded. */
ht_status vol_read(vol_ctx *v, float *dst, char *err, size_t err_len);

/* The last volume in place: the device buffer (OpenCL backend, else NULL)
 * and the host array (C backend, else NULL), both in the padded layout. */
cl_mem vol_device_buffer(const vol_ctx *v);
const float *vol_host_data(const vol_ctx *v);
const vol_grid *vol_last_grid(const vol_ctx *v);

/* Plain-C Meijster EDT in place on squared distances: `g` holds nx*ny*nz
 * values in the padded layout, 0 at feature voxels and a value >= the largest
 * possible squared distance elsewhere (vol_edt_infinity()). On return each
 * voxel holds its squared distance, in voxel units, to the nearest feature
 * voxel. The test oracle and the fallback. */
void vol_edt_reference(float *g, int nx, int ny, int nz, int pitch);
float vol_edt_infinity(int nx, int ny, int nz);

#endif
