/* Depth map -> observed point cloud (camera mm), and the PLY and .npy
 * writers for clouds and float arrays. */
#include "pointcloud.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "image_io.h"
#include "util.h"

ht_status ht_depth_to_points(const ht_camera *cam, const uint16_t *depth_mm, double min_mm,
                             double max_mm, float *points_xyz, size_t capacity,
                             size_t *count)
{
    if (count)
        *count = 0;
    if (!cam || !depth_mm || !count || (capacity > 0 && !points_xyz))
        return HT_ERR_INVALID_ARG;
    if (ht_camera_check(cam, NULL, 0) != HT_OK)
        return HT_ERR_INVALID_ARG;
    if (isnan(min_mm) || isnan(max_mm) || (max_mm > 0 && min_mm > max_mm))
        return HT_ERR_INVALID_ARG;

    const int w = cam->width, h = cam->height;
    const int upper = max_mm > 0;
    size_t n = 0;
    for (int v = 0; v < h; v++) {
        const uint16_t *row = depth_mm + (size_t)v * (size_t)w;
        for (int u = 0; u < w; u++) {
            if (row[u] == 0)
                continue; /* no data, whatever min_mm says */
            const double z = row[u];
            if (z < min_mm || (upper && z > max_mm))
                continue;
            if (n < capacity) {
                double q[3];
                pc_back_project(cam, u, v, z, q);
                float *p = points_xyz + 3 * n;
                p[0] = (float)q[0];
                p[1] = (float)q[1];
                p[2] = (float)q[2];
            }
            n++;
        }
    }
    *count = n;
    return HT_OK;
}

static void put_f32_le(unsigned char *b, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    b[0] = (unsigned char)(u & 0xff);
    b[1] = (unsigned char)((u >> 8) & 0xff);
    b[2] = (unsigned char)((u >> 16) & 0xff);
    b[3] = (unsigned char)((u >> 24) & 0xff);
}

/* Writes n floats little-endian, in blocks; stops at the first error (the
 * commit reports it through ferror). */
static void write_f32_le(FILE *fp, const float *v, size_t n)
{
    unsigned char buf[4096];
    const size_t per_block = sizeof buf / 4;
    for (size_t i = 0; i < n && !ferror(fp); i += per_block) {
        size_t m = n - i < per_block ? n - i : per_block;
        for (size_t k = 0; k < m; k++)
            put_f32_le(buf + 4 * k, v[i + k]);
        if (fwrite(buf, 4, m, fp) != m)
            break;
    }
}

ht_status io_write_ply(const char *path, const float *xyz, size_t n, io_ply_format format,
                       char *err, size_t err_len)
{
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "PLY path is NULL");
    if (n > 0 && !xyz)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "PLY points are NULL");
    if (format != IO_PLY_ASCII && format != IO_PLY_BINARY_LE)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "unknown PLY format %d",
                       (int)format);
    for (size_t i = 0; i < 3 * n; i++)
        if (!isfinite(xyz[i]))
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "PLY point %zu has a non-finite coordinate", i / 3);

    io_atomic f;
    ht_status s = io_atomic_open(&f, path, err, err_len);
    if (s != HT_OK)
        return s;
    fprintf(f.fp,
            "ply\n"
            "format %s 1.0\n"
            "comment handtrack %s, camera frame, mm\n"
            "element vertex %zu\n"
            "property float x\n"
            "property float y\n"
            "property float z\n"
            "end_header\n",
            format == IO_PLY_ASCII ? "ascii" : "binary_little_endian",
            HT_VERSION_STRING, n);
    if (format == IO_PLY_ASCII) {
        for (size_t i = 0; i < n && !ferror(f.fp); i++)
            fprintf(f.fp, "%.9g %.9g %.9g\n", (double)xyz[3 * i], (double)xyz[3 * i + 1],
                    (double)xyz[3 * i + 2]);
    } else {
        write_f32_le(f.fp, xyz, 3 * n);
    }
    return io_atomic_commit(&f, err, err_len);
}

ht_status io_write_npy_f32(const char *path, const float *data, int ndim,
                           const size_t *shape, char *err, size_t err_len)
{
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, ".npy path is NULL");
    if (ndim < 0 || ndim > IO_NPY_MAX_DIMS)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, ".npy ndim %d is not in 0..%d",
                       ndim, IO_NPY_MAX_DIMS);
    if (ndim > 0 && !shape)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, ".npy shape is NULL");

    /* The header dict as NumPy writes it: {'descr': '<f4', 'fortran_order':
     * False, 'shape': (2, 3), }; a 1-tuple keeps its comma: (5,). */
    char header[64 + IO_NPY_MAX_DIMS * 24 + 64];
    size_t len = (size_t)snprintf(header, sizeof header,
                                  "{'descr': '<f4', 'fortran_order': False, 'shape': (");
    size_t total = 1;
    for (int i = 0; i < ndim; i++) {
        if (shape[i] != 0 && total > SIZE_MAX / 4 / shape[i])
            return ht_fail(err, err_len, HT_ERR_SIZE, ".npy shape is too large");
        total *= shape[i];
        len += (size_t)snprintf(header + len, sizeof header - len, "%s%zu",
                                i ? ", " : "", shape[i]);
    }
    len += (size_t)snprintf(header + len, sizeof header - len, "%s), }",
                            ndim == 1 ? "," : "");
    if (total > 0 && !data)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, ".npy data is NULL");
    /* magic (6) + version (2) + HEADER_LEN (2) + dict + padding + '\n' */
    size_t padded = (10 + len + 1 + 63) / 64 * 64;
    size_t header_len = padded - 10;
    memset(header + len, ' ', header_len - 1 - len);
    header[header_len - 1] = '\n';

    io_atomic f;
    ht_status s = io_atomic_open(&f, path, err, err_len);
    if (s != HT_OK)
        return s;
    const unsigned char pre[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0,
                                   (unsigned char)(header_len & 0xff),
                                   (unsigned char)(header_len >> 8)};
    fwrite(pre, 1, sizeof pre, f.fp);
    fwrite(header, 1, header_len, f.fp);
    write_f32_le(f.fp, data, total);
    return io_atomic_commit(&f, err, err_len);
}
