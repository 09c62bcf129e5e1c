/* Distance volume: the Meijster EDT (OpenCL kernels and the C reference)
 * against brute force, voxelization geometry, OpenCL against C on a
 * hand-sized cloud, bad input and misuse.
 *
 * The OpenCL tests run on the device that clx_create(NULL) picks; where no
 * OpenCL platform exists they are skipped (the C backend is still tested). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clctx.h"
#include "hand_model.h"
#include "render.h"
#include "util.h"
#include "volume.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
/* |a - b| <= eps, in double (cmocka 1.1 compares floats only) */
#define assert_near(a, b, eps) assert_true(fabs((double)(a) - (double)(b)) <= (eps))

/* ------------------------------------------------------------------------ */
/* Fixtures                                                                 */
/* ------------------------------------------------------------------------ */

typedef struct fixture {
    clx_ctx *cl;
    vol_ctx *vcl; /* OpenCL backend, NULL when there is no device */
    vol_ctx *vc;  /* C backend */
} fixture;

static int setup(void **state)
{
    char err[4096] = "";
    fixture *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    /* the state is set first: cmocka runs the group's teardown after a
     * failed setup too, which then frees what was made */
    *state = f;
    if (clx_create(NULL, &f->cl, err, sizeof err) == HT_OK) {
        if (vol_create(f->cl, &f->vcl, err, sizeof err) != HT_OK) {
            fprintf(stderr, "vol_create(OpenCL): %s\n", err);
            return -1;
        }
    } else {
        fprintf(stderr, "note: no OpenCL device, OpenCL tests skipped: %s\n", err);
    }
    if (vol_create(NULL, &f->vc, err, sizeof err) != HT_OK) {
        fprintf(stderr, "vol_create(C): %s\n", err);
        return -1;
    }
    return 0;
}

static int teardown(void **state)
{
    fixture *f = *state;
    if (!f) /* the group's setup failed before it set the state */
        return 0;
    vol_destroy(f->vcl);
    vol_destroy(f->vc);
    clx_destroy(f->cl);
    free(f);
    return 0;
}

/* Deterministic generator (xorshift64*), so failures reproduce. */
static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static uint32_t rnd(void)
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (uint32_t)((rng_state * 0x2545f4914f6cdd1dull) >> 32);
}
static int rnd_below(int n)
{
    return (int)(rnd() % (uint32_t)n);
}

/* ------------------------------------------------------------------------ */
/* Brute force oracle                                                       */
/* ------------------------------------------------------------------------ */

static void brute_force(const uint8_t *occ, int nx, int ny, int nz, int32_t *d2)
{
    const size_t count = (size_t)nx * ny * nz;
    size_t nf = 0;
    int *fx = malloc(count * 3 * sizeof *fx);
    assert_non_null(fx);
    for (int z = 0; z < nz; z++)
        for (int y = 0; y < ny; y++)
            for (int x = 0; x < nx; x++)
                if (occ[((size_t)z * ny + y) * nx + x]) {
                    fx[3 * nf] = x;
                    fx[3 * nf + 1] = y;
                    fx[3 * nf + 2] = z;
                    nf++;
                }
    for (int z = 0; z < nz; z++)
        for (int y = 0; y < ny; y++)
            for (int x = 0; x < nx; x++) {
                int64_t best = INT32_MAX;
                for (size_t i = 0; i < nf; i++) {
                    const int64_t dx = x - fx[3 * i], dy = y - fx[3 * i + 1],
                                  dz = z - fx[3 * i + 2];
                    const int64_t d = dx * dx + dy * dy + dz * dz;
                    if (d < best)
                        best = d;
                }
                d2[((size_t)z * ny + y) * nx + x] = (int32_t)best;
            }
    free(fx);
}

/* Runs the EDT of occ on v and compares it with brute force, voxel by
 * voxel, exactly. */
static void check_edt(vol_ctx *v, const uint8_t *occ, int nx, int ny, int nz,
                      const char *what)
{
    char err[4096] = "";
    const size_t count = (size_t)nx * ny * nz;
    int32_t *got = malloc(count * sizeof *got), *want = malloc(count * sizeof *want);
    assert_non_null(got);
    assert_non_null(want);
    brute_force(occ, nx, ny, nz, want);
    ht_status s = vol_edt_squared(v, occ, nx, ny, nz, got, err, sizeof err);
    if (s != HT_OK)
        fail_msg("%s (%s, %dx%dx%d): %s", what, vol_backend_name(v), nx, ny, nz, err);
    for (size_t i = 0; i < count; i++)
        if (got[i] != want[i]) {
            const int x = (int)(i % (size_t)nx), y = (int)(i / (size_t)nx % (size_t)ny),
                      z = (int)(i / ((size_t)nx * ny));
            fail_msg("%s (%s, %dx%dx%d): voxel (%d,%d,%d) has %d, brute force says %d",
                     what, vol_backend_name(v), nx, ny, nz, x, y, z, (int)got[i],
                     (int)want[i]);
        }
    free(got);
    free(want);
}

/* Every backend configuration under test: C, and OpenCL with each of the
 * four line kernels (local tile, private stacks, global scratch, every
 * site of 16 lines at once). */
static void check_all(fixture *f, const uint8_t *occ, int nx, int ny, int nz,
                      const char *what)
{
    check_edt(f->vc, occ, nx, ny, nz, what);
    if (!f->vcl)
        return;
    const vol_line_kernel ks[] = {VOL_LINES_AUTO, VOL_LINES_TILE, VOL_LINES_PRIVATE,
                                  VOL_LINES_SCRATCH, VOL_LINES_SITES};
    for (size_t i = 0; i < sizeof ks / sizeof ks[0]; i++) {
        vol_set_line_kernel(f->vcl, ks[i]);
        check_edt(f->vcl, occ, nx, ny, nz, what);
    }
    vol_set_line_kernel(f->vcl, VOL_LINES_AUTO);
}

static uint8_t *new_occ(int nx, int ny, int nz)
{
    uint8_t *o = calloc((size_t)nx * ny * nz, 1);
    assert_non_null(o);
    return o;
}

#define OCC(o, x, y, z) (o)[((size_t)(z) * ny + (y)) * nx + (x)]

/* ------------------------------------------------------------------------ */
/* EDT against brute force                                                  */
/* ------------------------------------------------------------------------ */

static void test_edt_single_points_match_brute_force(void **state)
{
    fixture *f = *state;
    for (int k = 0; k < 12; k++) {
        const int nx = 1 + rnd_below(19), ny = 1 + rnd_below(19), nz = 1 + rnd_below(19);
        uint8_t *o = new_occ(nx, ny, nz);
        OCC(o, rnd_below(nx), rnd_below(ny), rnd_below(nz)) = 1;
        check_all(f, o, nx, ny, nz, "single point");
        free(o);
    }
}

static void test_edt_corner_and_border_points_match_brute_force(void **state)
{
    fixture *f = *state;
    const int nx = 13, ny = 9, nz = 7;
    for (int c = 0; c < 8; c++) {
        uint8_t *o = new_occ(nx, ny, nz);
        OCC(o, (c & 1) ? nx - 1 : 0, (c & 2) ? ny - 1 : 0, (c & 4) ? nz - 1 : 0) = 1;
        check_all(f, o, nx, ny, nz, "corner point");
        free(o);
    }
    uint8_t *o = new_occ(nx, ny, nz);
    OCC(o, 0, 4, 3) = 1;
    OCC(o, nx - 1, 2, 5) = 1;
    OCC(o, 6, 0, 1) = 1;
    OCC(o, 3, ny - 1, 6) = 1;
    OCC(o, 10, 5, 0) = 1;
    OCC(o, 8, 7, nz - 1) = 1;
    check_all(f, o, nx, ny, nz, "points on every face");
    free(o);
}

static void test_edt_full_lines_match_brute_force(void **state)
{
    fixture *f = *state;
    const int nx = 11, ny = 14, nz = 6;
    for (int axis = 0; axis < 3; axis++) {
        uint8_t *o = new_occ(nx, ny, nz);
        for (int i = 0; i < (axis == 0 ? nx : axis == 1 ? ny : nz); i++) {
            if (axis == 0)
                OCC(o, i, 5, 2) = 1;
            else if (axis == 1)
                OCC(o, 3, i, 4) = 1;
            else
                OCC(o, 9, 12, i) = 1;
        }
        check_all(f, o, nx, ny, nz, axis == 0 ? "line along x" : axis == 1 ? "line along y"
                                                                           : "line along z");
        free(o);
    }
}

static void test_edt_full_planes_match_brute_force(void **state)
{
    fixture *f = *state;
    const int nx = 10, ny = 8, nz = 12;
    for (int axis = 0; axis < 3; axis++) {
        uint8_t *o = new_occ(nx, ny, nz);
        for (int z = 0; z < nz; z++)
            for (int y = 0; y < ny; y++)
                for (int x = 0; x < nx; x++)
                    if ((axis == 0 && x == 7) || (axis == 1 && y == 0) ||
                        (axis == 2 && z == 5))
                        OCC(o, x, y, z) = 1;
        check_all(f, o, nx, ny, nz, "full plane");
        free(o);
    }
}

static void test_edt_sizes_one_and_two_match_brute_force(void **state)
{
    fixture *f = *state;
    const int sizes[] = {1, 2, 5};
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++)
            for (int c = 0; c < 3; c++) {
                const int nx = sizes[a], ny = sizes[b], nz = sizes[c];
                for (int trial = 0; trial < 3; trial++) {
                    uint8_t *o = new_occ(nx, ny, nz);
                    const int count = 1 + rnd_below(2);
                    for (int k = 0; k < count; k++)
                        OCC(o, rnd_below(nx), rnd_below(ny), rnd_below(nz)) = 1;
                    check_all(f, o, nx, ny, nz, "small sizes");
                    free(o);
                }
            }
}

static void test_edt_anisotropic_boxes_match_brute_force(void **state)
{
    fixture *f = *state;
    const int boxes[][3] = {{1, 7, 31}, {33, 3, 2}, {2, 40, 9}, {64, 1, 5},
                            {128, 3, 2}, {17, 17, 1}, {5, 1, 70}};
    for (size_t b = 0; b < sizeof boxes / sizeof boxes[0]; b++) {
        const int nx = boxes[b][0], ny = boxes[b][1], nz = boxes[b][2];
        uint8_t *o = new_occ(nx, ny, nz);
        const int count = 1 + rnd_below(4);
        for (int k = 0; k < count; k++)
            OCC(o, rnd_below(nx), rnd_below(ny), rnd_below(nz)) = 1;
        check_all(f, o, nx, ny, nz, "anisotropic box");
        free(o);
    }
}

static void test_edt_random_sparse_and_dense_sets_match_brute_force(void **state)
{
    fixture *f = *state;
    const double density[] = {0.002, 0.02, 0.2, 0.7};
    for (size_t d = 0; d < sizeof density / sizeof density[0]; d++)
        for (int trial = 0; trial < 3; trial++) {
            const int nx = 3 + rnd_below(30), ny = 3 + rnd_below(30), nz = 3 + rnd_below(20);
            uint8_t *o = new_occ(nx, ny, nz);
            const size_t count = (size_t)nx * ny * nz;
            size_t marked = 0;
            for (size_t i = 0; i < count; i++)
                if (rnd() < density[d] * 4294967296.0) {
                    o[i] = 1;
                    marked++;
                }
            if (!marked)
                o[rnd_below((int)count)] = 1;
            check_all(f, o, nx, ny, nz, "random set");
            free(o);
        }
}

static void test_edt_lines_longer_than_private_stack_match_brute_force(void **state)
{
    fixture *f = *state;
    /* y and z lines over VOL_LINE_MAX take the global-scratch kernel even
     * in AUTO mode. */
    const int dims[][3] = {{3, VOL_LINE_MAX + 77, 2}, {2, 3, VOL_LINE_MAX + 5}};
    for (size_t b = 0; b < 2; b++) {
        const int nx = dims[b][0], ny = dims[b][1], nz = dims[b][2];
        uint8_t *o = new_occ(nx, ny, nz);
        for (int k = 0; k < 6; k++)
            OCC(o, rnd_below(nx), rnd_below(ny), rnd_below(nz)) = 1;
        check_all(f, o, nx, ny, nz, "long lines");
        free(o);
    }
}

/* The sites kernel takes a pass whose feature range spans at most
 * VOL_SITES_MAX voxels; the ranges here span VOL_SITES_MAX - 1,
 * VOL_SITES_MAX and VOL_SITES_MAX + 1 (the last goes to the envelope),
 * along y (the row pass) and along z (the depth pass), with empty rows
 * and slices between the range's ends and a side that is no multiple of
 * 16 (the lanes past it read the rows' padding). */
static void test_edt_site_ranges_at_the_sites_kernels_limit_match_brute_force(void **state)
{
    fixture *f = *state;
    for (int axis = 1; axis <= 2; axis++)
        for (int span = VOL_SITES_MAX - 1; span <= VOL_SITES_MAX + 1; span++) {
            const int len = span + 9, nx = 19;
            const int ny = axis == 1 ? len : 3, nz = axis == 2 ? len : 2;
            uint8_t *o = new_occ(nx, ny, nz);
            const int a = 4, b = 4 + span - 1; /* the range's ends */
            if (axis == 1) {
                OCC(o, 2, a, 1) = 1;
                OCC(o, 17, b, 0) = 1;
                OCC(o, 9, a + span / 2, 1) = 1;
            } else {
                OCC(o, 2, 1, a) = 1;
                OCC(o, 17, 0, b) = 1;
                OCC(o, 9, 2, a + span / 3) = 1;
            }
            check_all(f, o, nx, ny, nz, axis == 1 ? "site range along y" : "site range along z");
            free(o);
        }
}

static void test_edt_empty_grid_is_infinite_and_full_grid_is_zero(void **state)
{
    fixture *f = *state;
    char err[512];
    const int nx = 6, ny = 5, nz = 4;
    const size_t count = (size_t)nx * ny * nz;
    uint8_t *o = new_occ(nx, ny, nz);
    int32_t *d = malloc(count * sizeof *d);
    assert_non_null(d);
    vol_ctx *vs[2] = {f->vc, f->vcl};
    for (int b = 0; b < 2; b++) {
        if (!vs[b])
            continue;
        memset(o, 0, count);
        assert_int_equal(HT_OK, vol_edt_squared(vs[b], o, nx, ny, nz, d, err, sizeof err));
        for (size_t i = 0; i < count; i++)
            assert_int_equal(VOL_EDT_INF, d[i]);
        memset(o, 1, count);
        assert_int_equal(HT_OK, vol_edt_squared(vs[b], o, nx, ny, nz, d, err, sizeof err));
        for (size_t i = 0; i < count; i++)
            assert_int_equal(0, d[i]);
    }
    free(d);
    free(o);
}

static void test_pitch_pads_rows_away_from_powers_of_two(void **state)
{
    (void)state;
    assert_int_equal(16, vol_pitch_for(1));
    assert_int_equal(16, vol_pitch_for(16));
    assert_int_equal(32, vol_pitch_for(17));
    assert_int_equal(96, vol_pitch_for(92));
    assert_int_equal(144, vol_pitch_for(128));
    assert_int_equal(272, vol_pitch_for(256));
    for (int nx = 1; nx < 3000; nx++) {
        const int p = vol_pitch_for(nx);
        assert_true(p >= nx && p % 16 == 0 && p % 128 != 0 && p - nx < 32);
    }
}

/* ------------------------------------------------------------------------ */
/* Voxelization and vol_build                                               */
/* ------------------------------------------------------------------------ */

/* A hand-sized cloud at about 450 mm: points on the front of a palm
 * ellipsoid and five finger cylinders, about 3000 points. */
static float *hand_cloud(size_t *n)
{
    const size_t cap = 4000;
    float *p = malloc(cap * 3 * sizeof *p);
    assert_non_null(p);
    size_t m = 0;
    for (int i = 0; i < 30 && m < cap; i++)
        for (int j = 0; j < 40 && m < cap; j++) {
            const double a = M_PI * (i + 0.5) / 30 - M_PI / 2, b = M_PI * (j + 0.5) / 40;
            p[3 * m] = (float)(45 * sin(a));
            p[3 * m + 1] = (float)(50 * cos(b));
            p[3 * m + 2] = (float)(450 - 15 * cos(a) * sin(b));
            m++;
        }
    const double base_x[5] = {55, 30, 8, -14, -34}, len[5] = {55, 75, 85, 78, 62};
    for (int fgr = 0; fgr < 5; fgr++)
        for (int i = 0; i < 60 && m < cap; i++)
            for (int j = 0; j < 6 && m < cap; j++) {
                const double t = len[fgr] * i / 59.0, ang = M_PI * (j + 0.5) / 6;
                const double r = 9 - 2.0 * i / 59.0;
                p[3 * m] = (float)(base_x[fgr] + r * cos(ang));
                p[3 * m + 1] = (float)(-50 - t);
                p[3 * m + 2] = (float)(445 - r * sin(ang));
                m++;
            }
    *n = m;
    return p;
}

static void test_build_box_holds_cloud_with_margin(void **state)
{
    fixture *f = *state;
    char err[512];
    size_t n;
    float *pts = hand_cloud(&n);
    vol_params p;
    vol_params_default(&p);
    vol_grid g;
    assert_int_equal(HT_OK, vol_build(f->vc, pts, n, &p, &g, err, sizeof err));
    double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], pts[3 * i + k]);
            hi[k] = fmax(hi[k], pts[3 * i + k]);
        }
    const int side[3] = {g.nx, g.ny, g.nz};
    for (int k = 0; k < 3; k++) {
        assert_near(lo[k] - 30.0, g.origin_mm[k], 1e-9);
        /* the far face lies at least one margin beyond the cloud */
        assert_true(g.origin_mm[k] + side[k] * 2.0 >= hi[k] + 30.0);
        assert_true(g.origin_mm[k] + (side[k] - 1) * 2.0 <= hi[k] + 30.0);
    }
    assert_near(2.0, g.voxel_mm, 0);
    assert_int_equal(vol_pitch_for(g.nx), g.pitch);
    const vol_grid *last = vol_last_grid(f->vc);
    assert_non_null(last);
    assert_memory_equal(&g, last, sizeof g);
    /* every point's voxel is a feature voxel: distance 0 */
    const float *d = vol_host_data(f->vc);
    assert_non_null(d);
    assert_null(vol_device_buffer(f->vc));
    for (size_t i = 0; i < n; i++) {
        int c[3];
        for (int k = 0; k < 3; k++)
            c[k] = (int)floor((pts[3 * i + k] - g.origin_mm[k]) / g.voxel_mm);
        assert_true(d[((size_t)c[2] * g.ny + c[1]) * g.pitch + c[0]] == 0.0f);
    }
    /* the padding holds +infinity */
    for (int y = 0; y < g.ny; y++)
        for (int x = g.nx; x < g.pitch; x++)
            assert_true(isinf(d[(size_t)y * g.pitch + x]));
    free(pts);
}

/* The mm volume is sqrt(brute force squared voxel distance) * voxel_mm. */
static void test_build_distances_are_brute_force_in_mm(void **state)
{
    fixture *f = *state;
    char err[512];
    const float pts[] = {10, 20, 30, 13.5f, 21, 30, 10, 26.2f, 35.9f, 11, 20, 34};
    vol_params p = {1.5, 6.0, 1 << 20};
    vol_grid g;
    vol_ctx *vs[2] = {f->vc, f->vcl};
    for (int b = 0; b < 2; b++) {
        if (!vs[b])
            continue;
        assert_int_equal(HT_OK, vol_build(vs[b], pts, 4, &p, &g, err, sizeof err));
        const size_t count = (size_t)g.nx * g.ny * g.nz;
        uint8_t *occ = calloc(count, 1);
        int32_t *d2 = malloc(count * sizeof *d2);
        float *mm = malloc(count * sizeof *mm);
        assert_true(occ && d2 && mm);
        vol_occupancy(pts, 4, &g, occ);
        brute_force(occ, g.nx, g.ny, g.nz, d2);
        assert_int_equal(HT_OK, vol_read(vs[b], mm, err, sizeof err));
        for (size_t i = 0; i < count; i++)
            assert_near(sqrt((double)d2[i]) * 1.5, mm[i], 1e-4);
        free(occ);
        free(d2);
        free(mm);
    }
}

static void test_build_skips_non_finite_points(void **state)
{
    fixture *f = *state;
    char err[512];
    const float pts[] = {NAN, 0, 0, 0, 0, 0, 4, INFINITY, 2, 4, 4, 4, 1e30f, NAN, 3};
    vol_grid g;
    vol_params p = {1.0, 2.0, 1 << 20};
    assert_int_equal(HT_OK, vol_build(f->vc, pts, 5, &p, &g, err, sizeof err));
    assert_int_equal(9, g.nx); /* box of the finite points (0,0,0), (4,4,4) */
    assert_int_equal(9, g.ny);
    assert_int_equal(9, g.nz);
    assert_near(-2.0, g.origin_mm[0], 0);
}

static void test_opencl_equals_c_on_hand_cloud(void **state)
{
    fixture *f = *state;
    char err[4096];
    if (!f->vcl)
        skip();
    size_t n;
    float *pts = hand_cloud(&n);
    const double voxels[] = {2.0, 1.0};
    for (int vi = 0; vi < 2; vi++)
        for (int dv = 0; dv < 2; dv++) {
            vol_params p;
            vol_params_default(&p);
            p.voxel_mm = voxels[vi];
            vol_grid gc, gcl;
            vol_set_device_voxelize(f->vcl, dv);
            assert_int_equal(HT_OK, vol_build(f->vc, pts, n, &p, &gc, err, sizeof err));
            if (vol_build(f->vcl, pts, n, &p, &gcl, err, sizeof err) != HT_OK)
                fail_msg("vol_build(OpenCL): %s", err);
            assert_memory_equal(&gc, &gcl, sizeof gc);
            assert_non_null(vol_device_buffer(f->vcl));
            assert_null(vol_host_data(f->vcl));
            const size_t count = (size_t)gc.nx * gc.ny * gc.nz;
            float *a = malloc(count * sizeof *a), *b = malloc(count * sizeof *b);
            assert_true(a && b);
            assert_int_equal(HT_OK, vol_read(f->vc, a, err, sizeof err));
            if (vol_read(f->vcl, b, err, sizeof err) != HT_OK)
                fail_msg("vol_read(OpenCL): %s", err);
            for (size_t i = 0; i < count; i++)
                if (fabsf(a[i] - b[i]) > 1e-6f * a[i])
                    fail_msg("voxel %zu: C %.9g, OpenCL %.9g", i, a[i], b[i]);
            /* The device buffer in place: same values, padding +infinity. */
            const size_t words = (size_t)gcl.pitch * gcl.ny * gcl.nz;
            float *raw = malloc(words * sizeof *raw);
            assert_non_null(raw);
            assert_int_equal(CL_SUCCESS,
                             clEnqueueReadBuffer(f->cl->queue, vol_device_buffer(f->vcl),
                                                 CL_TRUE, 0, words * 4, raw, 0, NULL, NULL));
            for (size_t r = 0; r < (size_t)gcl.ny * gcl.nz; r++) {
                for (int x = 0; x < gcl.nx; x++)
                    assert_true(raw[r * gcl.pitch + x] == b[r * gcl.nx + x]);
                for (int x = gcl.nx; x < gcl.pitch; x++)
                    assert_true(isinf(raw[r * gcl.pitch + x]));
            }
            free(raw);
            free(a);
            free(b);
        }
    vol_set_device_voxelize(f->vcl, 1);
    free(pts);
}

/* A real synthetic hand frame: the default pose rendered with the default
 * camera, rounded to whole mm like ht_render_depth(), back-projected with
 * ht_depth_to_points(). */
static float *rendered_hand_frame(size_t *n)
{
    char err[1024];
    ht_camera cam;
    ht_hand_shape shape;
    ht_pose pose;
    hm_geometry geom;
    rd_renderer *r = NULL;
    rd_layout lay;
    ht_camera_default(&cam);
    ht_hand_shape_default(&shape);
    ht_pose_default(&pose);
    const rd_roi roi = {0, 0, cam.width, cam.height};
    assert_int_equal(HT_OK, hm_geometry_of(&shape, &pose, &geom));
    if (rd_create(NULL, cam.width, cam.height, &r, err, sizeof err) != HT_OK)
        fail_msg("rd_create: %s", err);
    assert_int_equal(HT_OK, rd_layout_for(r, &roi, 1, &lay, err, sizeof err));
    float *z = ht_aligned_alloc(128, lay.floats * sizeof *z);
    assert_non_null(z);
    if (rd_render(r, &cam, &roi, &geom, 1, z, err, sizeof err) != HT_OK)
        fail_msg("rd_render: %s", err);
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *depth = malloc(npix * sizeof *depth);
    float *pts = malloc(npix * 3 * sizeof *pts);
    assert_true(depth && pts);
    for (size_t i = 0; i < npix; i++)
        depth[i] = z[i] > 0 ? (uint16_t)lrintf(z[i]) : 0;
    assert_int_equal(HT_OK, ht_depth_to_points(&cam, depth, 100, 2000, pts, npix, n));
    assert_true(*n > 1000); /* the hand covers a good part of the image */
    ht_aligned_free(z);
    free(depth);
    rd_destroy(r);
    return pts;
}

/* OpenCL (both voxelizations, every line kernel) equals the C reference
 * exactly on the squared distances of a rendered hand frame, and to float
 * rounding in mm, at 2 mm and at 1 mm. */
static void test_opencl_equals_c_on_rendered_hand_frame(void **state)
{
    fixture *f = *state;
    char err[4096];
    if (!f->vcl)
        skip();
    size_t n;
    float *pts = rendered_hand_frame(&n);
    const double voxels[] = {2.0, 1.0};
    for (int vi = 0; vi < 2; vi++) {
        vol_params p;
        vol_params_default(&p);
        p.voxel_mm = voxels[vi];
        vol_grid g;
        assert_int_equal(HT_OK, vol_build(f->vc, pts, n, &p, &g, err, sizeof err));
        const size_t count = (size_t)g.nx * g.ny * g.nz;
        float *a = malloc(count * sizeof *a), *b = malloc(count * sizeof *b);
        uint8_t *occ = calloc(count, 1);
        int32_t *d2c = malloc(count * sizeof *d2c), *d2cl = malloc(count * sizeof *d2cl);
        assert_true(a && b && occ && d2c && d2cl);
        assert_int_equal(HT_OK, vol_read(f->vc, a, err, sizeof err));
        for (int dv = 0; dv < 2; dv++) {
            vol_grid gcl;
            vol_set_device_voxelize(f->vcl, dv);
            if (vol_build(f->vcl, pts, n, &p, &gcl, err, sizeof err) != HT_OK)
                fail_msg("vol_build(OpenCL): %s", err);
            assert_memory_equal(&g, &gcl, sizeof g);
            assert_int_equal(HT_OK, vol_read(f->vcl, b, err, sizeof err));
            for (size_t i = 0; i < count; i++)
                if (fabsf(a[i] - b[i]) > 1e-6f * a[i])
                    fail_msg("%g mm, voxel %zu: C %.9g, OpenCL %.9g", p.voxel_mm, i, a[i],
                             b[i]);
        }
        vol_set_device_voxelize(f->vcl, 1);
        vol_occupancy(pts, n, &g, occ);
        assert_int_equal(HT_OK, vol_edt_squared(f->vc, occ, g.nx, g.ny, g.nz, d2c, err,
                                                sizeof err));
        const vol_line_kernel ks[] = {VOL_LINES_TILE, VOL_LINES_PRIVATE, VOL_LINES_SCRATCH,
                                      VOL_LINES_SITES};
        for (size_t k = 0; k < 4; k++) {
            vol_set_line_kernel(f->vcl, ks[k]);
            assert_int_equal(HT_OK, vol_edt_squared(f->vcl, occ, g.nx, g.ny, g.nz, d2cl, err,
                                                    sizeof err));
            assert_memory_equal(d2c, d2cl, count * sizeof *d2c);
        }
        vol_set_line_kernel(f->vcl, VOL_LINES_AUTO);
        /* and the C volume is the square root of its own squared distances */
        for (size_t i = 0; i < count; i++)
            assert_true(a[i] == sqrtf((float)d2c[i]) * (float)p.voxel_mm);
        free(a);
        free(b);
        free(occ);
        free(d2c);
        free(d2cl);
    }
    free(pts);
}

/* mm: an nx x 7 x 7 volume of 1 mm voxels whose features are voxels
 * (3, 3, 3) and (x2, 3, 3), the two points of the rebuild tests. */
static void assert_two_features(const float *mm, int nx, int x2)
{
    for (int z = 0; z < 7; z++)
        for (int y = 0; y < 7; y++)
            for (int x = 0; x < nx; x++) {
                const double d1 = hypot(hypot(x - 3, y - 3), z - 3);
                const double d2 = hypot(hypot(x - x2, y - 3), z - 3);
                assert_near(fmin(d1, d2), mm[(z * 7 + y) * nx + x], 1e-5);
            }
}

/* A second, smaller build after a larger one reuses the buffers and is
 * still right (no stale data from the larger grid). */
static void test_rebuild_smaller_volume_is_correct(void **state)
{
    fixture *f = *state;
    char err[1024];
    size_t n;
    float *pts = hand_cloud(&n);
    vol_ctx *vs[2] = {f->vc, f->vcl};
    const float two[] = {0, 0, 0, 5, 0, 0};
    for (int b = 0; b < 2; b++) {
        if (!vs[b])
            continue;
        vol_grid g;
        vol_params p = {1.0, 3.0, 1 << 26};
        assert_int_equal(HT_OK, vol_build(vs[b], pts, n, &p, &g, err, sizeof err));
        assert_int_equal(HT_OK, vol_build(vs[b], two, 2, &p, &g, err, sizeof err));
        assert_int_equal(12, g.nx);
        assert_int_equal(7, g.ny);
        assert_int_equal(7, g.nz);
        float mm[12 * 7 * 7];
        assert_int_equal(HT_OK, vol_read(vs[b], mm, err, sizeof err));
        assert_two_features(mm, 12, 8); /* voxels (3,3,3) and (8,3,3) */
    }
    free(pts);
}

/* A build after one whose every voxel was a feature (distance 0 in every
 * word it wrote) fills every word it reads again: a row of 16 voxels is
 * its whole pitch, so the fill's last int4 holds voxels, and one word left
 * at 0 would be a feature there. The OpenCL fill runs with the CPU
 * device's runs, a GPU's (one int4 a work-item, groups of 64) and runs of
 * 3 int4 (a last run cut short). */
static void test_rebuild_after_all_features_fills_every_word(void **state)
{
    fixture *f = *state;
    char err[1024];
    enum { S = 20 };
    float *full = malloc((size_t)S * S * S * 3 * sizeof *full);
    assert_non_null(full);
    size_t n = 0;
    for (int z = 0; z < S; z++)
        for (int y = 0; y < S; y++)
            for (int x = 0; x < S; x++) {
                full[3 * n] = (float)x;
                full[3 * n + 1] = (float)y;
                full[3 * n + 2] = (float)z;
                n++;
            }
    vol_ctx *vs[4] = {f->vc, f->vcl, f->vcl, f->vcl};
    const unsigned runs[4] = {0, 0, 1, 3};
    const float two[] = {0, 0, 0, 9, 0, 0};
    for (int b = 0; b < 4; b++) {
        if (!vs[b])
            continue;
        vol_set_fill_run(vs[b], runs[b]);
        vol_grid g;
        const vol_params all = {1.0, 0.0, 1 << 26}, p = {1.0, 3.0, 1 << 26};
        assert_int_equal(HT_OK, vol_build(vs[b], full, n, &all, &g, err, sizeof err));
        assert_int_equal(S, g.nx);
        float *mm = malloc((size_t)S * S * S * sizeof *mm);
        assert_non_null(mm);
        assert_int_equal(HT_OK, vol_read(vs[b], mm, err, sizeof err));
        for (int i = 0; i < S * S * S; i++)
            assert_true(mm[i] == 0.0f);
        assert_int_equal(HT_OK, vol_build(vs[b], two, 2, &p, &g, err, sizeof err));
        assert_int_equal(16, g.nx);
        assert_int_equal(16, g.pitch);
        assert_int_equal(7, g.ny);
        assert_int_equal(7, g.nz);
        assert_int_equal(HT_OK, vol_read(vs[b], mm, err, sizeof err));
        assert_two_features(mm, 16, 12); /* voxels (3,3,3) and (12,3,3) */
        free(mm);
        vol_set_fill_run(vs[b], 0);
    }
    free(full);
}

/* A device buffer is made a quarter larger than asked, within the
 * device's largest allocation, and never smaller than asked. */
static void test_buffers_grow_a_quarter_within_the_device_limit(void **state)
{
    (void)state;
    assert_int_equal(125, vol_buffer_bytes(100, 0));
    assert_int_equal(125, vol_buffer_bytes(100, 1000));
    assert_int_equal(125, vol_buffer_bytes(100, 125));
    assert_int_equal(110, vol_buffer_bytes(100, 110));
    assert_int_equal(100, vol_buffer_bytes(100, 100));
    assert_int_equal(200, vol_buffer_bytes(200, 110)); /* the allocation says no */
    assert_int_equal(0, vol_buffer_bytes(0, 0));
}

/* ------------------------------------------------------------------------ */
/* Bad input and misuse                                                     */
/* ------------------------------------------------------------------------ */

static void test_build_rejects_empty_and_nan_clouds(void **state)
{
    fixture *f = *state;
    char err[512];
    vol_grid g;
    const float nans[] = {NAN, NAN, NAN, NAN, 1, 2};
    vol_ctx *vs[2] = {f->vc, f->vcl};
    for (int b = 0; b < 2; b++) {
        if (!vs[b])
            continue;
        err[0] = '\0';
        assert_int_equal(HT_ERR_EMPTY, vol_build(vs[b], nans, 0, NULL, &g, err, sizeof err));
        assert_non_null(strstr(err, "empty"));
        assert_int_equal(HT_ERR_EMPTY, vol_build(vs[b], NULL, 0, NULL, &g, err, sizeof err));
        err[0] = '\0';
        assert_int_equal(HT_ERR_EMPTY, vol_build(vs[b], nans, 2, NULL, &g, err, sizeof err));
        assert_non_null(strstr(err, "finite"));
        assert_null(vol_last_grid(vs[b]));
    }
}

static void test_build_rejects_bad_parameters(void **state)
{
    fixture *f = *state;
    char err[512];
    vol_grid g;
    const float pts[] = {0, 0, 400, 10, 10, 410};
    const vol_params bad[] = {{0, 30, 1000000},        {-2, 30, 1000000},
                              {NAN, 30, 1000000},      {INFINITY, 30, 1000000},
                              {2, -1, 1000000},        {2, NAN, 1000000},
                              {2, INFINITY, 1000000},  {2, 30, 0}};
    const char *word[] = {"voxel_mm", "voxel_mm", "voxel_mm", "voxel_mm",
                          "margin_mm", "margin_mm", "margin_mm", "max_voxels"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = '\0';
        assert_int_equal(HT_ERR_INVALID_ARG,
                         vol_build(f->vc, pts, 2, &bad[i], &g, err, sizeof err));
        assert_non_null(strstr(err, word[i]));
    }
    assert_int_equal(HT_ERR_INVALID_ARG, vol_build(f->vc, NULL, 2, NULL, &g, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, vol_build(NULL, pts, 2, NULL, &g, err, sizeof err));
    /* grid is optional: vol_last_grid() has it */
    assert_int_equal(HT_OK, vol_build(f->vc, pts, 2, NULL, NULL, err, sizeof err));
    assert_non_null(vol_last_grid(f->vc));
    /* margin 0 is allowed */
    const vol_params zero = {2, 0, 1000000};
    assert_int_equal(HT_OK, vol_build(f->vc, pts, 2, &zero, &g, err, sizeof err));
    assert_int_equal(6, g.nx);
}

static void test_build_rejects_box_over_cap_with_counts(void **state)
{
    fixture *f = *state;
    char err[512];
    vol_grid g;
    const float pts[] = {0, 0, 0, 98, 48, 18}; /* 100 x 50 x 20 voxels of 1 mm */
    vol_params p = {1.0, 0.5, 100000};
    assert_int_equal(HT_OK, vol_build(f->vc, pts, 2, &p, &g, err, sizeof err));
    assert_int_equal(100 * 50 * 20, g.nx * g.ny * g.nz);
    p.max_voxels = 99999;
    vol_ctx *vs[2] = {f->vc, f->vcl};
    for (int b = 0; b < 2; b++) {
        if (!vs[b])
            continue;
        err[0] = '\0';
        assert_int_equal(HT_ERR_SIZE, vol_build(vs[b], pts, 2, &p, &g, err, sizeof err));
        assert_non_null(strstr(err, "100000 voxels"));
        assert_non_null(strstr(err, "99999"));
        assert_null(vol_last_grid(vs[b]));
    }
    /* A box far over any memory is refused before allocating anything: a
     * side over VOL_MAX_SIDE, and a huge cap with a huge box. */
    const float far[] = {0, 0, 0, 1e7f, 1e7f, 1e7f};
    p.max_voxels = SIZE_MAX;
    err[0] = '\0';
    assert_int_equal(HT_ERR_SIZE, vol_build(f->vc, far, 2, &p, &g, err, sizeof err));
    assert_non_null(strstr(err, "16384"));
    const float big[] = {0, 0, 0, 16000, 16000, 16000};
    assert_int_equal(HT_ERR_SIZE, vol_build(f->vc, big, 2, &p, &g, err, sizeof err));
}

static void test_read_and_accessors_before_any_volume(void **state)
{
    (void)state;
    char err[512];
    vol_ctx *v;
    float dst[4];
    assert_int_equal(HT_OK, vol_create(NULL, &v, err, sizeof err));
    assert_int_equal(HT_ERR_STATE, vol_read(v, dst, err, sizeof err));
    assert_null(vol_last_grid(v));
    assert_null(vol_host_data(v));
    assert_null(vol_device_buffer(v));
    assert_string_equal("C", vol_backend_name(v));
    assert_int_equal(HT_ERR_INVALID_ARG, vol_read(v, NULL, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, vol_read(NULL, dst, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, vol_create(NULL, NULL, err, sizeof err));
    vol_destroy(v);
    vol_destroy(NULL);
    assert_null(vol_last_grid(NULL));
    assert_null(vol_host_data(NULL));
    assert_null(vol_device_buffer(NULL));
}

static void test_edt_squared_rejects_bad_sizes(void **state)
{
    fixture *f = *state;
    char err[512];
    uint8_t occ[4] = {1, 0, 0, 0};
    int32_t d[4];
    assert_int_equal(HT_ERR_INVALID_ARG, vol_edt_squared(f->vc, occ, 0, 1, 1, d, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, vol_edt_squared(f->vc, occ, 2, -1, 1, d, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, vol_edt_squared(f->vc, NULL, 2, 2, 1, d, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, vol_edt_squared(f->vc, occ, 2, 2, 1, NULL, err, sizeof err));
    assert_int_equal(HT_ERR_SIZE,
                     vol_edt_squared(f->vc, occ, VOL_MAX_SIDE + 1, 1, 1, d, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, vol_edt_reference(NULL, 1, 1, 1, 16));
    assert_int_equal(HT_ERR_INVALID_ARG, vol_edt_reference(d, 4, 1, 1, 2));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_edt_single_points_match_brute_force),
        cmocka_unit_test(test_edt_corner_and_border_points_match_brute_force),
        cmocka_unit_test(test_edt_full_lines_match_brute_force),
        cmocka_unit_test(test_edt_full_planes_match_brute_force),
        cmocka_unit_test(test_edt_sizes_one_and_two_match_brute_force),
        cmocka_unit_test(test_edt_anisotropic_boxes_match_brute_force),
        cmocka_unit_test(test_edt_random_sparse_and_dense_sets_match_brute_force),
        cmocka_unit_test(test_edt_lines_longer_than_private_stack_match_brute_force),
        cmocka_unit_test(test_edt_site_ranges_at_the_sites_kernels_limit_match_brute_force),
        cmocka_unit_test(test_edt_empty_grid_is_infinite_and_full_grid_is_zero),
        cmocka_unit_test(test_pitch_pads_rows_away_from_powers_of_two),
        cmocka_unit_test(test_build_box_holds_cloud_with_margin),
        cmocka_unit_test(test_build_distances_are_brute_force_in_mm),
        cmocka_unit_test(test_build_skips_non_finite_points),
        cmocka_unit_test(test_opencl_equals_c_on_hand_cloud),
        cmocka_unit_test(test_opencl_equals_c_on_rendered_hand_frame),
        cmocka_unit_test(test_rebuild_smaller_volume_is_correct),
        cmocka_unit_test(test_rebuild_after_all_features_fills_every_word),
        cmocka_unit_test(test_buffers_grow_a_quarter_within_the_device_limit),
        cmocka_unit_test(test_build_rejects_empty_and_nan_clouds),
        cmocka_unit_test(test_build_rejects_bad_parameters),
        cmocka_unit_test(test_build_rejects_box_over_cap_with_counts),
        cmocka_unit_test(test_read_and_accessors_before_any_volume),
        cmocka_unit_test(test_edt_squared_rejects_bad_sizes),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
