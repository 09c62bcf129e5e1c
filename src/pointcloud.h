/* Observed point clouds: the back-projection of a depth map is the public
 * ht_depth_to_points(); this header adds the writers the CLI uses to hand a
 * cloud (or any float array) to other tools. Both write atomically (see
 * io_atomic in image_io.h). */
#ifndef HT_POINTCLOUD_H
#define HT_POINTCLOUD_H

#include <stddef.h>

#include "handtrack.h"

/* The one back-projection of the observed frame (ht_depth_to_points(), the
 * tracker's segmentation, ht_segment_hand()): pixel (u, v) at camera depth
 * z mm is p = ((u - cx) z / fx, (v - cy) z / fy, z), in double, so that
 * every stage that turns pixels into points agrees to the bit. */
static inline void pc_back_project(const ht_camera *cam, double u, double v, double z,
                                   double p[3])
{
    p[0] = (u - cam->cx) * z / cam->fx;
    p[1] = (v - cam->cy) * z / cam->fy;
    p[2] = z;
}

typedef enum io_ply_format {
    IO_PLY_ASCII = 0,     /* "%.9g" per coordinate: reads back bit-exact */
    IO_PLY_BINARY_LE = 1  /* float32 little-endian, whatever the host   */
} io_ply_format;

/* PLY point cloud: one "vertex" element with float properties x, y, z.
 * n may be 0 (then xyz may be NULL). HT_ERR_INVALID_ARG for a non-finite
 * coordinate (most PLY readers reject nan), HT_ERR_IO on write errors. */
ht_status io_write_ply(const char *path, const float *xyz, size_t n, io_ply_format format,
                       char *err, size_t err_len);

/* Largest ndim io_write_npy_f32() accepts (NumPy's own limit before 2.0). */
#define IO_NPY_MAX_DIMS 32

/* NumPy .npy format version 1.0: descr '<f4', C order, the header padded
 * with spaces and ended by '\n' so that the data starts at a multiple of 64
 * bytes. ndim 0..IO_NPY_MAX_DIMS (0 is a scalar: one value); data may be NULL
 * only when the shape holds no element. */
ht_status io_write_npy_f32(const char *path, const float *data, int ndim,
                           const size_t *shape, char *err, size_t err_len);

#endif
