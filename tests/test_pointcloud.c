/* Depth map -> point cloud back-projection, and the PLY and .npy writers
 * (their bytes are parsed back here by hand, per the PLY and NumPy specs). */
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "handtrack.h"
#include "pointcloud.h"

#include "tmpdir_fixture.h"

static int setup(void **state)
{
    return tmp_setup(state, "ht_test_pc");
}

static int teardown(void **state)
{
    return tmp_teardown(state);
}

static float get_f32_le(const unsigned char *b)
{
    uint32_t u = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 |
                 (uint32_t)b[3] << 24;
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* ------------------------------------------------------------------------ */
/* Back-projection                                                          */
/* ------------------------------------------------------------------------ */

/* With fx = fy = 256 and Z = 512 every coordinate is an exact small
 * multiple of 2: X = 2 (u - cx), Y = 2 (v - cy). */
static void test_fronto_parallel_plane_back_projects_exactly(void **state)
{
    (void)state;
    ht_camera cam = {17, 13, 256.0, 256.0, 8.0, 6.0};
    uint16_t depth[17 * 13];
    for (int i = 0; i < 17 * 13; i++)
        depth[i] = 512;
    float pts[17 * 13 * 3];
    size_t count = 0;
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, 0, pts, 17 * 13, &count), HT_OK);
    assert_int_equal(count, 17 * 13);
    for (int v = 0; v < 13; v++) {
        for (int u = 0; u < 17; u++) {
            const float *p = pts + 3 * (v * 17 + u);
            assert_true(p[0] == (float)(2 * (u - 8)));
            assert_true(p[1] == (float)(2 * (v - 6)));
            assert_true(p[2] == 512.0f);
        }
    }
}

/* A tilted plane Z = 300 + 3u + 2v under a general camera: every point must
 * project back to its own pixel, and be on the plane. */
static void test_tilted_plane_points_reproject_to_their_pixels(void **state)
{
    (void)state;
    const int w = 64, h = 48;
    ht_camera cam = {w, h, 285.7, 281.3, 31.25, 23.9};
    uint16_t *depth = malloc(sizeof *depth * (size_t)w * h);
    float *pts = malloc(sizeof *pts * 3 * (size_t)w * h);
    assert_non_null(depth);
    assert_non_null(pts);
    for (int v = 0; v < h; v++)
        for (int u = 0; u < w; u++)
            depth[v * w + u] = (uint16_t)(300 + 3 * u + 2 * v);
    size_t count;
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, 0, pts, (size_t)w * h, &count), HT_OK);
    assert_int_equal(count, (size_t)w * h);
    for (int v = 0; v < h; v++) {
        for (int u = 0; u < w; u++) {
            const float *p = pts + 3 * (v * w + u);
            double z = p[2];
            assert_true(z == 300 + 3 * u + 2 * v);
            double pu = p[0] * cam.fx / z + cam.cx;
            double pv = p[1] * cam.fy / z + cam.cy;
            assert_true(fabs(pu - u) < 1e-4);
            assert_true(fabs(pv - v) < 1e-4);
        }
    }
    free(depth);
    free(pts);
}

static void test_depth_range_keeps_only_pixels_inside_in_row_major_order(void **state)
{
    (void)state;
    const int w = 23, h = 19;
    ht_camera cam = {w, h, 100.0, 100.0, 11.0, 9.0};
    uint16_t depth[23 * 19];
    for (int i = 0; i < w * h; i++)
        depth[i] = (uint16_t)((i * 37) % 400); /* includes zeros */
    float pts[23 * 19 * 3];
    struct {
        double lo, hi;
    } ranges[] = {{100, 200}, {0, 0}, {-5, 0}, {150, -1}, {0, 399}, {399, 399}, {1e9, 0}};
    for (size_t r = 0; r < sizeof ranges / sizeof ranges[0]; r++) {
        size_t count = 0;
        assert_int_equal(ht_depth_to_points(&cam, depth, ranges[r].lo, ranges[r].hi, pts,
                                            (size_t)w * h, &count),
                         HT_OK);
        /* brute force: the pixels in range, in order */
        size_t k = 0;
        for (int i = 0; i < w * h; i++) {
            double z = depth[i];
            int in = depth[i] != 0 && z >= ranges[r].lo &&
                     (ranges[r].hi <= 0 || z <= ranges[r].hi);
            if (!in)
                continue;
            assert_true(k < count);
            assert_true(pts[3 * k + 2] == (float)z);
            assert_true(pts[3 * k] == (float)(((i % w) - 11.0) * z / 100.0));
            assert_true(pts[3 * k + 1] == (float)(((i / w) - 9.0) * z / 100.0));
            k++;
        }
        assert_int_equal(k, count);
    }
}

static void test_capacity_zero_counts_and_small_capacity_truncates(void **state)
{
    (void)state;
    ht_camera cam;
    ht_camera_default(&cam);
    const size_t n = (size_t)cam.width * cam.height;
    uint16_t *depth = calloc(n, sizeof *depth);
    assert_non_null(depth);
    size_t valid = 0;
    for (size_t i = 0; i < n; i += 7, valid++)
        depth[i] = (uint16_t)(400 + i % 200);
    size_t count = 12345;
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, 0, NULL, 0, &count), HT_OK);
    assert_int_equal(count, valid);

    float *all = malloc(sizeof *all * 3 * valid);
    assert_non_null(all);
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, 0, all, valid, &count), HT_OK);
    assert_int_equal(count, valid);

    const size_t cap = 100;
    float part[3 * 100 + 3];
    part[300] = part[301] = part[302] = -42.0f;
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, 0, part, cap, &count), HT_OK);
    assert_int_equal(count, valid);
    assert_memory_equal(part, all, sizeof(float) * 3 * cap);
    assert_true(part[300] == -42.0f && part[301] == -42.0f && part[302] == -42.0f);

    /* no valid pixel at all */
    memset(depth, 0, n * sizeof *depth);
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, 0, part, cap, &count), HT_OK);
    assert_int_equal(count, 0);
    free(all);
    free(depth);
}

static void test_depth_to_points_misuse_gets_invalid_arg(void **state)
{
    (void)state;
    ht_camera cam = {4, 3, 100, 100, 2, 1.5};
    uint16_t depth[12] = {500};
    float pts[36];
    size_t count = 7;
    assert_int_equal(ht_depth_to_points(NULL, depth, 0, 0, pts, 12, &count), HT_ERR_INVALID_ARG);
    assert_int_equal(count, 0);
    assert_int_equal(ht_depth_to_points(&cam, NULL, 0, 0, pts, 12, &count), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, 0, pts, 12, NULL), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, 0, NULL, 12, &count),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_to_points(&cam, depth, NAN, 0, pts, 12, &count),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, NAN, pts, 12, &count),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_to_points(&cam, depth, 600, 500, pts, 12, &count),
                     HT_ERR_INVALID_ARG);
    ht_camera bad = cam;
    bad.fx = NAN;
    assert_int_equal(ht_depth_to_points(&bad, depth, 0, 0, pts, 12, &count), HT_ERR_INVALID_ARG);
    bad = cam;
    bad.fy = -100;
    assert_int_equal(ht_depth_to_points(&bad, depth, 0, 0, pts, 12, &count), HT_ERR_INVALID_ARG);
    bad = cam;
    bad.width = 0;
    assert_int_equal(ht_depth_to_points(&bad, depth, 0, 0, pts, 12, &count), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_to_points(&cam, depth, 0, 0, pts, 12, &count), HT_OK);
    assert_int_equal(count, 1);
}

/* ------------------------------------------------------------------------ */
/* PLY                                                                      */
/* ------------------------------------------------------------------------ */

static const char *ply_header(const char *format, size_t n, char *buf, size_t len)
{
    snprintf(buf, len,
             "ply\nformat %s 1.0\ncomment handtrack %s, camera frame, mm\n"
             "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
             "end_header\n",
             format, HT_VERSION_STRING, n);
    return buf;
}

static void test_ply_ascii_has_the_header_and_exact_values(void **state)
{
    fixture *f = *state;
    char err[256], want[512];
    const float xyz[9] = {1.0f, -2.5f, 450.0f, 0.1f, 1e-7f, -3.4028235e38f,
                          16777217.0f, 0.0f, -0.0f};
    const char *path = in_dir(f, "c.ply");
    assert_int_equal(io_write_ply(path, xyz, 3, IO_PLY_ASCII, err, sizeof err), HT_OK);
    size_t len;
    char *text = (char *)read_all(path, &len);
    ply_header("ascii", 3, want, sizeof want);
    assert_memory_equal(text, want, strlen(want));
    /* three lines of three numbers that parse back to the same floats */
    char *p = text + strlen(want);
    for (int i = 0; i < 9; i++) {
        char *end;
        float v = strtof(p, &end);
        assert_true(end != p);
        assert_memory_equal(&v, &xyz[i], sizeof v);
        assert_true(*end == (i % 3 == 2 ? '\n' : ' '));
        p = end + 1;
    }
    assert_int_equal(*p, '\0');
    free(text);

    /* an empty cloud is a valid file */
    assert_int_equal(io_write_ply(path, NULL, 0, IO_PLY_ASCII, err, sizeof err), HT_OK);
    text = (char *)read_all(path, &len);
    assert_string_equal(text, ply_header("ascii", 0, want, sizeof want));
    free(text);
}

static void test_ply_binary_is_little_endian_float32(void **state)
{
    fixture *f = *state;
    char err[256], want[512];
    enum { N = 1500 }; /* more than one write block */
    float *xyz = malloc(sizeof *xyz * 3 * N);
    assert_non_null(xyz);
    for (int i = 0; i < 3 * N; i++)
        xyz[i] = (float)i * 0.37f - 500.0f;
    const char *path = in_dir(f, "c.ply");
    assert_int_equal(io_write_ply(path, xyz, N, IO_PLY_BINARY_LE, err, sizeof err), HT_OK);
    size_t len;
    unsigned char *bytes = read_all(path, &len);
    ply_header("binary_little_endian", N, want, sizeof want);
    size_t hl = strlen(want);
    assert_int_equal(len, hl + 12 * (size_t)N);
    assert_memory_equal(bytes, want, hl);
    for (int i = 0; i < 3 * N; i++) {
        float v = get_f32_le(bytes + hl + 4 * (size_t)i);
        assert_memory_equal(&v, &xyz[i], sizeof v);
    }
    free(bytes);
    free(xyz);
}

static void test_ply_misuse(void **state)
{
    fixture *f = *state;
    char err[256];
    float xyz[6] = {1, 2, 3, 4, NAN, 6};
    const char *path = in_dir(f, "c.ply");
    assert_int_equal(io_write_ply(NULL, xyz, 1, IO_PLY_ASCII, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(io_write_ply(path, NULL, 1, IO_PLY_ASCII, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(io_write_ply(path, xyz, 2, IO_PLY_ASCII, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_non_null(strstr(err, "point 1"));
    assert_int_equal(io_write_ply(path, xyz, 1, (io_ply_format)7, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(count_entries(f->dir), 0);
}

/* ------------------------------------------------------------------------ */
/* .npy                                                                     */
/* ------------------------------------------------------------------------ */

/* Checks the .npy preamble per the NumPy format spec (version 1.0) and
 * returns the offset of the data. */
static size_t check_npy_header(const unsigned char *b, size_t len, const char *dict)
{
    static const unsigned char magic[8] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
    assert_true(len >= 10);
    assert_memory_equal(b, magic, 8);
    size_t hl = (size_t)b[8] | (size_t)b[9] << 8;
    assert_true(10 + hl <= len);
    assert_int_equal((10 + hl) % 64, 0);
    assert_int_equal(b[10 + hl - 1], '\n');
    size_t dl = strlen(dict);
    assert_true(dl < hl);
    assert_memory_equal(b + 10, dict, dl);
    for (size_t i = 10 + dl; i < 10 + hl - 1; i++)
        assert_int_equal(b[i], ' ');
    return 10 + hl;
}

static void test_npy_header_and_data_follow_the_spec(void **state)
{
    fixture *f = *state;
    char err[256];
    const char *path = in_dir(f, "a.npy");
    float data[2 * 3 * 4];
    for (int i = 0; i < 24; i++)
        data[i] = (float)i * 0.5f - 3.0f;
    const size_t shape3[3] = {2, 3, 4};
    assert_int_equal(io_write_npy_f32(path, data, 3, shape3, err, sizeof err), HT_OK);
    size_t len;
    unsigned char *b = read_all(path, &len);
    size_t off = check_npy_header(
        b, len, "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4), }");
    assert_int_equal(off, 128); /* 10 + 62 + '\n' does not fit in 64 */
    assert_int_equal(len, off + sizeof data);
    for (int i = 0; i < 24; i++) {
        float v = get_f32_le(b + off + 4 * (size_t)i);
        assert_memory_equal(&v, &data[i], sizeof v);
    }
    free(b);

    /* 1-d keeps the tuple comma; 0-d is one value; an empty array is fine */
    const size_t shape1[1] = {5};
    assert_int_equal(io_write_npy_f32(path, data, 1, shape1, err, sizeof err), HT_OK);
    b = read_all(path, &len);
    off = check_npy_header(b, len, "{'descr': '<f4', 'fortran_order': False, 'shape': (5,), }");
    assert_int_equal(len, off + 20);
    free(b);
    assert_int_equal(io_write_npy_f32(path, data, 0, NULL, err, sizeof err), HT_OK);
    b = read_all(path, &len);
    off = check_npy_header(b, len, "{'descr': '<f4', 'fortran_order': False, 'shape': (), }");
    assert_int_equal(len, off + 4);
    free(b);
    const size_t shape0[2] = {0, 3};
    assert_int_equal(io_write_npy_f32(path, NULL, 2, shape0, err, sizeof err), HT_OK);
    b = read_all(path, &len);
    off = check_npy_header(b, len, "{'descr': '<f4', 'fortran_order': False, 'shape': (0, 3), }");
    assert_int_equal(len, off);
    free(b);

    /* a long header still pads to a multiple of 64 */
    size_t many[IO_NPY_MAX_DIMS];
    for (int i = 0; i < IO_NPY_MAX_DIMS; i++)
        many[i] = 1;
    many[0] = 0; /* no element, so no data */
    assert_int_equal(io_write_npy_f32(path, NULL, IO_NPY_MAX_DIMS, many, err, sizeof err),
                     HT_OK);
    b = read_all(path, &len);
    assert_int_equal(len % 64, 0);
    free(b);
    assert_int_equal(count_entries(f->dir), 1);
}

static void test_npy_misuse(void **state)
{
    fixture *f = *state;
    char err[256];
    const char *path = in_dir(f, "a.npy");
    float data[4] = {0};
    const size_t shape[2] = {2, 2};
    assert_int_equal(io_write_npy_f32(NULL, data, 2, shape, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(io_write_npy_f32(path, data, -1, shape, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(io_write_npy_f32(path, data, IO_NPY_MAX_DIMS + 1, shape, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(io_write_npy_f32(path, data, 2, NULL, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(io_write_npy_f32(path, NULL, 2, shape, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    const size_t huge[3] = {SIZE_MAX / 2, 4, 4};
    assert_int_equal(io_write_npy_f32(path, data, 3, huge, err, sizeof err), HT_ERR_SIZE);
    assert_int_equal(count_entries(f->dir), 0);
}

#define T(fn) cmocka_unit_test_setup_teardown(fn, setup, teardown)

int main(void)
{
    const struct CMUnitTest tests[] = {
        T(test_fronto_parallel_plane_back_projects_exactly),
        T(test_tilted_plane_points_reproject_to_their_pixels),
        T(test_depth_range_keeps_only_pixels_inside_in_row_major_order),
        T(test_capacity_zero_counts_and_small_capacity_truncates),
        T(test_depth_to_points_misuse_gets_invalid_arg),
        T(test_ply_ascii_has_the_header_and_exact_values),
        T(test_ply_binary_is_little_endian_float32),
        T(test_ply_misuse),
        T(test_npy_header_and_data_follow_the_spec),
        T(test_npy_misuse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
