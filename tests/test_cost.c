/* Tests of the cost stage: F by volume lookups (C and the batched OpenCL
 * kernel), the exact baselines d1 and d2, the silhouette cost, and misuse.
 *
 * Every input is built here: observed and model depth images are ray-cast
 * spheres, and the distance volume is computed by brute force over the
 * feature voxels, in vol_grid's padded layout, so nothing depends on the
 * volume or renderer modules. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "cost.h"
#include "util.h"

#define VOXEL_MM 4.0
#define MARGIN_MM 30.0
#define SQRT3 1.7320508075688772

/* ---- inputs ------------------------------------------------------------- */

static ht_camera cam_default(void)
{
    ht_camera c;
    ht_camera_default(&c);
    return c;
}

/* Ray-casts a sphere (centre c, radius r, camera mm) into a w x h ROI at
 * (u0, v0) of an image with `pitch` floats a row: camera z of the first hit
 * through pixel (u, v), ray ((u - cx) / fx, (v - cy) / fy, 1). Pixels the
 * sphere misses are left as they are. */
static void draw_sphere(float *img, int pitch, const ht_camera *cam, rd_roi roi,
                        const double c[3], double r)
{
    for (int y = 0; y < roi.h; y++)
        for (int x = 0; x < roi.w; x++) {
            double d[3] = {(roi.u0 + x - cam->cx) / cam->fx, (roi.v0 + y - cam->cy) / cam->fy,
                           1};
            double dd = d[0] * d[0] + d[1] * d[1] + 1, dc = d[0] * c[0] + d[1] * c[1] + c[2];
            double cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
            double disc = dc * dc - dd * (cc - r * r);
            if (disc < 0)
                continue;
            double t = (dc - sqrt(disc)) / dd;
            float *px = &img[(size_t)y * (size_t)pitch + (size_t)x];
            if (*px == 0 || t < *px)
                *px = (float)t;
        }
}

/* A distance volume computed by brute force, as volume.h defines it: the
 * box of vol_build (origin = min - margin, n = floor((max - min + 2 margin)
 * / voxel) + 1), feature voxels floor((p - origin) / voxel), and each voxel
 * the distance from its centre to the nearest feature voxel's centre. Rows
 * padded to `pitch` = nx + 3 voxels holding NaN, which must never be read. */
typedef struct bf_volume {
    cost_volume v;
    float *data;
} bf_volume;

static void bf_volume_build(const float *a, size_t na, double voxel, double margin,
                            bf_volume *out)
{
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < na; i++)
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], a[3 * i + k]);
            hi[k] = fmax(hi[k], a[3 * i + k]);
        }
    vol_grid *g = &out->v.grid;
    int n[3];
    for (int k = 0; k < 3; k++) {
        g->origin_mm[k] = lo[k] - margin;
        n[k] = (int)floor((hi[k] - lo[k] + 2 * margin) / voxel) + 1;
    }
    g->nx = n[0];
    g->ny = n[1];
    g->nz = n[2];
    g->pitch = n[0] + 3;
    g->voxel_mm = voxel;
    size_t cells = (size_t)n[0] * n[1] * n[2];
    uint8_t *occ = calloc(cells, 1);
    int *feat = malloc(3 * na * sizeof *feat);
    assert_non_null(occ);
    assert_non_null(feat);
    size_t nf = 0;
    for (size_t i = 0; i < na; i++) {
        int f[3];
        for (int k = 0; k < 3; k++)
            f[k] = (int)floor((a[3 * i + k] - g->origin_mm[k]) / voxel);
        size_t id = ((size_t)f[2] * n[1] + f[1]) * n[0] + f[0];
        if (!occ[id]) {
            occ[id] = 1;
            memcpy(feat + 3 * nf++, f, sizeof f);
        }
    }
    out->data = malloc((size_t)g->pitch * n[1] * n[2] * sizeof(float));
    assert_non_null(out->data);
    for (int z = 0; z < n[2]; z++)
        for (int y = 0; y < n[1]; y++) {
            float *row = out->data + ((size_t)z * n[1] + y) * g->pitch;
            for (int x = 0; x < g->pitch; x++) {
                if (x >= n[0]) {
                    row[x] = NAN;
                    continue;
                }
                long best = -1;
                for (size_t j = 0; j < nf; j++) {
                    long dx = x - feat[3 * j], dy = y - feat[3 * j + 1], dz = z - feat[3 * j + 2];
                    long d = dx * dx + dy * dy + dz * dz;
                    if (best < 0 || d < best)
                        best = d;
                }
                row[x] = (float)(sqrt((double)best) * voxel);
            }
        }
    out->v.host = out->data;
    out->v.device = NULL;
    free(occ);
    free(feat);
}

/* Exact distance from x to the nearest point of A, brute force. */
static double bf_nearest_sq(const float *a, size_t na, const float x[3])
{
    double best = INFINITY;
    for (size_t j = 0; j < na; j++) {
        double dx = (double)a[3 * j] - (double)x[0];
        double dy = (double)a[3 * j + 1] - (double)x[1];
        double dz = (double)a[3 * j + 2] - (double)x[2];
        double d = dx * dx + dy * dy + dz * dz;
        if (d < best)
            best = d;
    }
    return best;
}

static double bf_d1(const float *a, size_t na, const float *b, size_t nb)
{
    double s = 0;
    for (size_t i = 0; i < nb; i++)
        s += sqrt(bf_nearest_sq(a, na, b + 3 * i));
    return s / (double)nb;
}

static double bf_d2(const float *a, size_t na, const float *b, size_t nb)
{
    double m = 0;
    for (size_t i = 0; i < nb; i++) {
        double d = bf_nearest_sq(a, na, b + 3 * i);
        if (d > m)
            m = d;
    }
    return sqrt(m);
}

/* A one-tile batch over a w x h ROI image (layout 1 x 1). */
static cost_batch one_tile(const ht_camera *cam, rd_roi roi, const float *img)
{
    cost_batch b;
    memset(&b, 0, sizeof b);
    b.cam = cam;
    b.roi = roi;
    b.layout.cols = 1;
    b.layout.rows = 1;
    b.layout.pitch = roi.w;
    b.layout.floats = (size_t)roi.w * roi.h;
    b.tiles = img;
    b.n = 1;
    return b;
}

/* The observed frame of the tests: a sphere of radius 35 mm at 350 mm,
 * seen in the whole 320 x 240 image (about 2700 points, as many as the
 * paper's clouds). */
typedef struct frame {
    ht_camera cam;
    rd_roi roi;
    float *depth; /* the whole image, floats */
    float *a;     /* observed cloud */
    size_t na;
} frame;

static const double OBS_C[3] = {10, -5, 350};
static const double OBS_R = 35;

static void frame_make(frame *f)
{
    f->cam = cam_default();
    f->roi = (rd_roi){0, 0, f->cam.width, f->cam.height};
    size_t px = (size_t)f->cam.width * f->cam.height;
    f->depth = calloc(px, sizeof(float));
    f->a = malloc(3 * px * sizeof(float));
    assert_non_null(f->depth);
    assert_non_null(f->a);
    draw_sphere(f->depth, f->cam.width, &f->cam, f->roi, OBS_C, OBS_R);
    cost_batch b = one_tile(&f->cam, f->roi, f->depth);
    f->na = cost_tile_points(&b, 0, f->a);
    assert_true(f->na > 2000);
}

static void frame_free(frame *f)
{
    free(f->depth);
    free(f->a);
}

/* ---- back-projection ---------------------------------------------------- */

static void test_tile_points_back_project_with_the_intrinsics(void **state)
{
    (void)state;
    ht_camera cam = {320, 240, 300.0, 280.0, 161.5, 118.25};
    rd_roi roi = {40, 30, 8, 5};
    float img[40] = {0};
    img[0] = 500.0f;         /* (u, v) = (40, 30) */
    img[3 * 8 + 7] = 812.5f; /* (47, 33) */
    cost_batch b = one_tile(&cam, roi, img);
    float xyz[3 * 40];
    assert_int_equal(2, cost_tile_points(&b, 0, xyz));
    const double want[2][3] = {{(40 - 161.5) * 500 / 300.0, (30 - 118.25) * 500 / 280.0, 500},
                               {(47 - 161.5) * 812.5 / 300.0, (33 - 118.25) * 812.5 / 280.0,
                                812.5}};
    for (int i = 0; i < 2; i++)
        for (int k = 0; k < 3; k++)
            assert_true(fabs(xyz[3 * i + k] - want[i][k]) < 1e-4 * fabs(want[i][k]) + 1e-4);
}

/* ---- F against the exact distance --------------------------------------- */

/* Each lookup inside the box is within one voxel diagonal of the exact
 * distance to A, and so F is within it of the exact mean distance d1. */
static void test_f_trilinear_within_a_voxel_diagonal_of_exact_d1(void **state)
{
    (void)state;
    frame f;
    frame_make(&f);
    bf_volume bv;
    bf_volume_build(f.a, f.na, VOXEL_MM, MARGIN_MM, &bv);
    cost_ctx *ctx = NULL;
    assert_int_equal(HT_OK, cost_create(NULL, 4, 320 * 240, &ctx, NULL, 0));
    const double bound = SQRT3 * VOXEL_MM;
    /* model spheres: moved and resized, all inside the box */
    const double moves[6][4] = {{0, 0, 0, 35},  {3, 1, -2, 35}, {8, -5, 4, 33},
                                {-6, 9, 12, 30}, {1, 2, 3, 38}, {15, -12, -8, 25}};
    float *img = malloc(320 * 240 * sizeof(float));
    float *b = malloc(3 * 320 * 240 * sizeof(float));
    double worst_mean[2] = {0, 0};
    for (int m = 0; m < 6; m++) {
        memset(img, 0, 320 * 240 * sizeof(float));
        const double c[3] = {OBS_C[0] + moves[m][0], OBS_C[1] + moves[m][1],
                             OBS_C[2] + moves[m][2]};
        draw_sphere(img, 320, &f.cam, f.roi, c, moves[m][3]);
        cost_batch batch = one_tile(&f.cam, f.roi, img);
        size_t nb = cost_tile_points(&batch, 0, b);
        assert_true(nb > 1000);
        const double d1 = bf_d1(f.a, f.na, b, nb);
        for (int lk = 0; lk < 2; lk++) {
            /* per point */
            for (size_t i = 0; i < nb; i++) {
                double exact = sqrt(bf_nearest_sq(f.a, f.na, b + 3 * i));
                double got = cost_lookup_ref(&bv.v.grid, bv.data, (cost_lookup)lk, b + 3 * i);
                assert_true(fabs(got - exact) <= bound);
            }
            /* the batch interface */
            cost_observation obs = {&bv.v, NULL, NULL, NULL};
            double F;
            ht_cost kind = lk == COST_LOOKUP_NEAREST ? HT_COST_F_NEAREST : HT_COST_F_TRILINEAR;
            assert_int_equal(HT_OK, cost_eval(ctx, kind, &obs, &batch, &F, NULL, 0));
            assert_true(fabs(F - d1) <= bound);
            if (fabs(F - d1) > worst_mean[lk])
                worst_mean[lk] = fabs(F - d1);
        }
    }
    print_message("      |F - d1| at most %.3f mm (nearest), %.3f mm (trilinear); "
                  "bound %.3f mm, voxel %.1f mm\n",
                  worst_mean[0], worst_mean[1], bound, VOXEL_MM);
    free(img);
    free(b);
    free(bv.data);
    cost_destroy(ctx);
    frame_free(&f);
}

/* The lookups against an independent oracle: a volume of random values (not
 * a distance field, whose smoothness hides a wrong weight: a swapped x
 * weight moved F by only 0.004-0.026 mm on a hand), looked up at points
 * inside, within one voxel of each of the six faces, in the half-voxel
 * border outside the lattice of voxel centres, and outside the box. The
 * oracle is the textbook form, written here from cost.h's definition and
 * not from cost_ref.c: the point q clamped into the box [origin, origin +
 * n voxel]; its lattice coordinate c = (q - origin) / voxel - 1/2 clamped
 * to [0, n - 1] (constant beyond the outermost centres, as scipy's
 * map_coordinates with mode="nearest"); the sum over the 8 corners of the
 * product weights (1 - t or t per axis) times the corner values, in
 * double; plus |x - q|. The nearest lookup reads the voxel that holds q. */
static double oracle_lookup(const vol_grid *g, const float *v, int trilinear, const float x[3])
{
    const int n[3] = {g->nx, g->ny, g->nz};
    double q[3], out = 0, c[3];
    for (int k = 0; k < 3; k++) {
        const double lo = g->origin_mm[k], hi = lo + g->voxel_mm * n[k];
        q[k] = x[k] < lo ? lo : x[k] > hi ? hi : x[k];
        out += (x[k] - q[k]) * (x[k] - q[k]);
        c[k] = (q[k] - lo) / g->voxel_mm;
    }
    out = sqrt(out);
    if (!trilinear) {
        int i[3];
        for (int k = 0; k < 3; k++) {
            i[k] = (int)floor(c[k]);
            i[k] = i[k] < 0 ? 0 : i[k] > n[k] - 1 ? n[k] - 1 : i[k];
        }
        return out + v[((size_t)i[2] * n[1] + i[1]) * g->pitch + i[0]];
    }
    int i0[3];
    double t[3];
    for (int k = 0; k < 3; k++) {
        double ck = c[k] - 0.5;
        ck = ck < 0 ? 0 : ck > n[k] - 1 ? n[k] - 1 : ck;
        i0[k] = (int)floor(ck);
        if (i0[k] > n[k] - 2)
            i0[k] = n[k] > 1 ? n[k] - 2 : 0;
        t[k] = n[k] > 1 ? ck - i0[k] : 0;
    }
    double sum = 0;
    for (int corner = 0; corner < 8; corner++) {
        double w = 1;
        int idx[3];
        for (int k = 0; k < 3; k++) {
            const int up = (corner >> k) & 1;
            w *= up ? t[k] : 1 - t[k];
            idx[k] = i0[k] + (up && n[k] > 1);
        }
        sum += w * v[((size_t)idx[2] * n[1] + idx[1]) * g->pitch + idx[0]];
    }
    return out + sum;
}

static void test_lookups_against_an_independent_trilinear_oracle(void **state)
{
    (void)state;
    vol_grid g = {7, 5, 6, 9, {-20.0, 13.0, 400.0}, 2.5}; /* pitch 9 > nx: padding */
    const size_t nv = (size_t)g.pitch * g.ny * g.nz;
    float *v = malloc(nv * sizeof *v);
    assert_non_null(v);
    unsigned rng = 12345u;
    for (size_t i = 0; i < nv; i++) {
        rng = rng * 1103515245u + 12345u;
        v[i] = (float)((rng >> 8) % 10000) * 0.01f; /* 0 .. 100 */
    }
    const int n[3] = {g.nx, g.ny, g.nz};
    double lo[3], hi[3];
    for (int k = 0; k < 3; k++) {
        lo[k] = g.origin_mm[k];
        hi[k] = lo[k] + g.voxel_mm * n[k];
    }
    /* points: a grid of fractions of each axis, from 0.3 voxel outside the
     * low face to 0.3 voxel outside the high one, so that every face, every
     * half-voxel border and the interior are crossed on every axis */
    static const double frac[] = {-0.12, 0.0, 0.05, 0.19, 0.2, 0.37, 0.5, 0.61, 0.8, 0.95,
                                  1.0, 1.12};
    const size_t nf = sizeof frac / sizeof frac[0];
    double worst[2] = {0, 0};
    size_t count = 0, border = 0;
    for (size_t a = 0; a < nf; a++)
        for (size_t b = 0; b < nf; b++)
            for (size_t c = 0; c < nf; c++) {
                const size_t f3[3] = {a, b, c};
                float x[3];
                int in_border = 0;
                for (int k = 0; k < 3; k++) {
                    /* fractions of the box, plus a per-point offset so
                     * the points do not sit on voxel boundaries */
                    const double d = frac[f3[k]] * (hi[k] - lo[k]) + 0.173 * (double)(k + 1);
                    x[k] = (float)(lo[k] + d);
                    const double gk = (x[k] - lo[k]) / g.voxel_mm;
                    in_border |= gk < 0.5 || gk > n[k] - 0.5;
                }
                for (int lk = 0; lk < 2; lk++) {
                    const double want = oracle_lookup(&g, v, lk, x);
                    const double got = cost_lookup_ref(
                        &g, v, lk ? COST_LOOKUP_TRILINEAR : COST_LOOKUP_NEAREST, x);
                    const double err = fabs(got - want);
                    if (err > worst[lk])
                        worst[lk] = err;
                    /* float against double: a few ulps of 100 mm */
                    if (err > 1e-4 * (1 + fabs(want)))
                        fail_msg("%s lookup at (%.3f, %.3f, %.3f): %.6f, oracle %.6f",
                                 lk ? "trilinear" : "nearest", (double)x[0], (double)x[1],
                                 (double)x[2], got, want);
                }
                count++;
                border += (size_t)in_border;
            }
    print_message("      %zu points (%zu in the half-voxel border or outside the box): "
                  "largest difference from the oracle %.2g (nearest), %.2g (trilinear)\n",
                  count, border, worst[0], worst[1]);
    assert_true(border > count / 4);
    free(v);
}

/* B = A: nearest lookups read feature voxels (0); trilinear ones read at
 * most sqrt(3/2) voxel sides. */
static void test_f_is_zero_when_the_model_cloud_is_the_observed_cloud(void **state)
{
    (void)state;
    frame f;
    frame_make(&f);
    bf_volume bv;
    bf_volume_build(f.a, f.na, VOXEL_MM, MARGIN_MM, &bv);
    cost_ctx *ctx = NULL;
    assert_int_equal(HT_OK, cost_create(NULL, 1, 320 * 240, &ctx, NULL, 0));
    cost_batch batch = one_tile(&f.cam, f.roi, f.depth);
    cost_observation obs = {&bv.v, NULL, NULL, NULL};
    double fn = -1, ft = -1;
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &batch, &fn, NULL, 0));
    assert_true(fn == 0.0);
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_F_TRILINEAR, &obs, &batch, &ft, NULL, 0));
    assert_true(ft >= 0.0);
    assert_true(ft <= sqrt(1.5) * VOXEL_MM);
    /* and each trilinear lookup of a point of A obeys the same bound */
    for (size_t i = 0; i < f.na; i++)
        assert_true(cost_lookup_ref(&bv.v.grid, bv.data, COST_LOOKUP_TRILINEAR, f.a + 3 * i) <=
                    (float)(sqrt(1.5) * VOXEL_MM));
    print_message("      F_trilinear(A, A) = %.3f mm (bound %.3f)\n", ft, sqrt(1.5) * VOXEL_MM);
    free(bv.data);
    cost_destroy(ctx);
    frame_free(&f);
}

/* Outside the box: cost = |x - q| + lookup(q). It is at least the distance
 * to the box (a lower bound of the true distance), at least the true
 * distance less the lookup error, and at most the true distance plus twice
 * the distance to the box plus the lookup error. It is not a lower bound of
 * the true distance: a point off the diagonal of a small cloud costs more. */
static void test_outside_the_box_cost_bounds(void **state)
{
    (void)state;
    /* A: a small cloud around the origin (a 3 x 3 x 3 block, 1 mm apart) */
    float a[27 * 3];
    size_t na = 0;
    for (int z = -1; z <= 1; z++)
        for (int y = -1; y <= 1; y++)
            for (int x = -1; x <= 1; x++) {
                a[3 * na] = (float)x;
                a[3 * na + 1] = (float)y;
                a[3 * na + 2] = (float)z;
                na++;
            }
    const double s = 2.0;
    bf_volume bv;
    bf_volume_build(a, na, s, MARGIN_MM, &bv);
    const vol_grid *g = &bv.v.grid;
    double lo[3], hi[3];
    for (int k = 0; k < 3; k++) {
        lo[k] = g->origin_mm[k];
        hi[k] = g->origin_mm[k] + s * (k == 0 ? g->nx : k == 1 ? g->ny : g->nz);
    }
    const double err = SQRT3 * s;
    uint64_t rng = 12345;
    int checked = 0;
    for (int lk = 0; lk < 2; lk++)
        for (int i = 0; i < 2000; i++) {
            float x[3];
            double dbox2 = 0;
            for (int k = 0; k < 3; k++) {
                rng = rng * 6364136223846793005ull + 1442695040888963407ull;
                double u = (double)(rng >> 11) / 9007199254740992.0;
                x[k] = (float)(-250 + 500 * u);
                double q = fmin(fmax(x[k], lo[k]), hi[k]);
                dbox2 += (x[k] - q) * (x[k] - q);
            }
            double dbox = sqrt(dbox2);
            if (dbox == 0)
                continue;
            double exact = sqrt(bf_nearest_sq(a, na, x));
            double c = cost_lookup_ref(g, bv.data, (cost_lookup)lk, x);
            assert_true(c >= dbox - 1e-3);
            assert_true(c >= exact - err - 1e-3);
            assert_true(c <= exact + 2 * dbox + err + 1e-3);
            checked++;
        }
    assert_true(checked > 3000);
    /* off the diagonal: q = (hi_x, hi_y, 0) nearly, and the path through q is
     * longer than the straight one by more than the lookup error */
    const float x[3] = {(float)hi[0] + 10, 200, 0};
    double exact = sqrt(bf_nearest_sq(a, na, x));
    for (int lk = 0; lk < 2; lk++) {
        double c = cost_lookup_ref(g, bv.data, (cost_lookup)lk, x);
        assert_true(c > exact + err);
    }
    /* continuity across the surface: just inside and just outside */
    const float in[3] = {(float)hi[0] - 1e-3f, 0, 0}, out[3] = {(float)hi[0] + 1e-3f, 0, 0};
    for (int lk = 0; lk < 2; lk++)
        assert_true(fabs(cost_lookup_ref(g, bv.data, (cost_lookup)lk, in) -
                         cost_lookup_ref(g, bv.data, (cost_lookup)lk, out)) < 0.01);
    free(bv.data);
}

/* ---- exact baselines ------------------------------------------------------ */

static void random_cloud(float *p, size_t n, uint64_t *rng, double scale, double off)
{
    for (size_t i = 0; i < 3 * n; i++) {
        *rng = *rng * 6364136223846793005ull + 1442695040888963407ull;
        p[i] = (float)(off + scale * ((double)(*rng >> 11) / 9007199254740992.0 - 0.5));
    }
}

static void test_d1_and_d2_equal_brute_force_exactly(void **state)
{
    (void)state;
    uint64_t rng = 7;
    frame f;
    frame_make(&f);
    /* clouds: the sphere frame; random blobs; a flat sheet; one point;
     * B partly far outside A's box; B with repeated points */
    enum { NB = 700 };
    float *b = malloc(3 * NB * sizeof(float));
    float *a2 = malloc(3 * 900 * sizeof(float));
    for (int trial = 0; trial < 6; trial++) {
        const float *a = f.a;
        size_t na = f.na;
        if (trial == 1 || trial == 2) {
            random_cloud(a2, 900, &rng, 100, 300);
            a = a2;
            na = 900;
        } else if (trial == 3) {
            random_cloud(a2, 400, &rng, 80, 0);
            for (size_t i = 0; i < 400; i++)
                a2[3 * i + 2] = 400.0f; /* a plane z = 400 */
            a = a2;
            na = 400;
        } else if (trial == 4) {
            a2[0] = 1;
            a2[1] = 2;
            a2[2] = 3;
            a = a2;
            na = 1;
        }
        random_cloud(b, NB, &rng, trial == 2 ? 1000 : 120, trial == 0 ? 340 : 300);
        if (trial == 5)
            for (size_t i = 1; i < NB; i += 2)
                memcpy(b + 3 * i, b + 3 * (i - 1), 3 * sizeof(float));
        cost_cloud *cc = NULL;
        assert_int_equal(HT_OK, cost_cloud_create(a, na, &cc, NULL, 0));
        assert_int_equal(na, cost_cloud_size(cc));
        for (size_t i = 0; i < NB; i++)
            assert_true(cost_cloud_nearest_sq(cc, b + 3 * i) == bf_nearest_sq(a, na, b + 3 * i));
        assert_true(cost_d1_ref(cc, b, NB) == bf_d1(a, na, b, NB));
        assert_true(cost_d2_ref(cc, b, NB) == bf_d2(a, na, b, NB));
        cost_cloud_destroy(cc);
    }
    free(a2);
    free(b);
    frame_free(&f);
}

static void test_cloud_skips_non_finite_points(void **state)
{
    (void)state;
    float a[12] = {0, 0, 0, NAN, 1, 1, 5, INFINITY, 5, 3, 4, 0};
    cost_cloud *cc = NULL;
    char err[200] = "";
    assert_int_equal(HT_OK, cost_cloud_create(a, 4, &cc, err, sizeof err));
    assert_int_equal(2, cost_cloud_size(cc));
    const float x[3] = {3, 4, 1};
    assert_true(cost_cloud_nearest_sq(cc, x) == 1.0);
    cost_cloud_destroy(cc);
    float bad[6] = {NAN, 0, 0, 0, INFINITY, 0};
    assert_int_equal(HT_ERR_EMPTY, cost_cloud_create(bad, 2, &cc, err, sizeof err));
    assert_null(cc);
    assert_int_equal(HT_ERR_EMPTY, cost_cloud_create(bad, 0, &cc, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, cost_cloud_create(NULL, 3, &cc, err, sizeof err));
}

/* ---- silhouette ----------------------------------------------------------- */

static void test_silhouette_is_disagreement_over_union(void **state)
{
    (void)state;
    ht_camera cam = cam_default();
    uint16_t *mask = calloc((size_t)cam.width * cam.height, sizeof *mask);
    assert_non_null(mask);
    /* observed: a 20 x 10 rectangle at (100..119, 50..59), plus 7 pixels at
     * (300..306, 200) outside the ROI */
    for (int v = 50; v < 60; v++)
        for (int u = 100; u < 120; u++)
            mask[v * cam.width + u] = 400;
    for (int u = 300; u < 307; u++)
        mask[200 * cam.width + u] = 500;
    /* ROI (90..139, 40..79); model: a 15 x 10 rectangle at (110..124, 52..61) */
    rd_roi roi = {90, 40, 50, 40};
    float *img = calloc(50 * 40, sizeof(float));
    for (int v = 52; v < 62; v++)
        for (int u = 110; u < 125; u++)
            img[(v - 40) * 50 + (u - 90)] = 420.0f;
    /* |O| = 207, |M| = 150, |M and O| = 10 x 8 = 80 (u 110..119, v 52..59) */
    const double want = (207.0 + 150 - 2 * 80) / (207.0 + 150 - 80);
    cost_ctx *ctx = NULL;
    assert_int_equal(HT_OK, cost_create(NULL, 1, 50 * 40, &ctx, NULL, 0));
    cost_batch b = one_tile(&cam, roi, img);
    cost_observation obs = {NULL, NULL, mask, NULL};
    double got = -1;
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_SILHOUETTE, &obs, &b, &got, NULL, 0));
    assert_true(fabs(got - want) < 1e-12);
    /* the model equal to the observation inside the ROI: only the 7 outside
     * pixels disagree */
    memset(img, 0, 50 * 40 * sizeof(float));
    for (int v = 50; v < 60; v++)
        for (int u = 100; u < 120; u++)
            img[(v - 40) * 50 + (u - 90)] = 400.0f;
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_SILHOUETTE, &obs, &b, &got, NULL, 0));
    assert_true(fabs(got - 7.0 / 207.0) < 1e-12);
    free(img);
    free(mask);
    cost_destroy(ctx);
}

/* ---- empty renders and misuse --------------------------------------------- */

/* The frame's observed depth as the tracker keeps it: whole mm, 0 = none. */
static uint16_t *mask_of(const frame *f)
{
    const size_t px = (size_t)f->cam.width * f->cam.height;
    uint16_t *m = calloc(px, sizeof *m);
    assert_non_null(m);
    for (size_t i = 0; i < px; i++)
        m[i] = f->depth[i] > 0 ? (uint16_t)lrintf(f->depth[i]) : 0;
    return m;
}

/* The test frame with everything a cost reads: its brute-force volume and
 * its observed depth. */
typedef struct obs_frame {
    frame f;
    bf_volume bv;
    uint16_t *mask;
} obs_frame;

static void obs_frame_make(obs_frame *o)
{
    frame_make(&o->f);
    bf_volume_build(o->f.a, o->f.na, VOXEL_MM, MARGIN_MM, &o->bv);
    o->mask = mask_of(&o->f);
}

static void obs_frame_free(obs_frame *o)
{
    free(o->mask);
    free(o->bv.data);
    frame_free(&o->f);
}

static void test_empty_render_costs_infinity_under_every_kind(void **state)
{
    (void)state;
    obs_frame o;
    obs_frame_make(&o);
    const frame f = o.f;
    cost_cloud *cc = NULL;
    assert_int_equal(HT_OK, cost_cloud_create(f.a, f.na, &cc, NULL, 0));
    cost_ctx *ctx = NULL;
    assert_int_equal(HT_OK, cost_create(NULL, 2, 2 * 320 * 240, &ctx, NULL, 0));
    /* two tiles side by side: tile 0 empty, tile 1 the observation */
    float *tiles = calloc(2 * 320 * 240, sizeof(float));
    for (int y = 0; y < 240; y++)
        memcpy(tiles + (size_t)y * 640 + 320, f.depth + (size_t)y * 320, 320 * sizeof(float));
    cost_batch b = {&f.cam, f.roi, {2, 1, 640, 2 * 320 * 240}, tiles, 2};
    cost_depth dep;
    assert_int_equal(HT_OK, cost_depth_make(ctx, &f.cam, o.mask, &dep, NULL, 0));
    cost_observation obs = {&o.bv.v, cc, o.mask, &dep};
    for (int kind = HT_COST_F_TRILINEAR; kind <= HT_COST_LAST; kind++) {
        double c[2] = {0, 0};
        assert_int_equal(HT_OK, cost_eval(ctx, (ht_cost)kind, &obs, &b, c, NULL, 0));
        assert_true(isinf(c[0]) && c[0] > 0);
        assert_true(isfinite(c[1]));
        assert_true(c[1] < c[0]);
    }
    free(tiles);
    cost_cloud_destroy(cc);
    cost_destroy(ctx);
    obs_frame_free(&o);
}

/* ---- the paper's direction: observation to model --------------------------- */

/* d1 and d2 of eq. 1 and 2: every observed point's exact distance to the
 * model cloud, through a grid over B, equal a brute-force loop over B to the
 * last bit (the same double operations, A in the order the cloud keeps it). */
static void test_d1_and_d2_data_to_model_equal_brute_force_exactly(void **state)
{
    (void)state;
    uint64_t rng = 11;
    enum { NA = 600, NB = 900 };
    float *a = malloc(3 * NA * sizeof(float)), *b = malloc(3 * NB * sizeof(float));
    for (int trial = 0; trial < 4; trial++) {
        random_cloud(a, NA, &rng, trial == 1 ? 1000 : 120, 300);
        random_cloud(b, NB, &rng, 100, trial == 2 ? 350 : 300);
        if (trial == 3)
            for (size_t i = 0; i < NB; i++)
                b[3 * i + 2] = 410.0f; /* the model a plane */
        cost_cloud *ca = NULL, *cb = NULL;
        assert_int_equal(HT_OK, cost_cloud_create(a, NA, &ca, NULL, 0));
        assert_int_equal(HT_OK, cost_cloud_create(b, NB, &cb, NULL, 0));
        const float *ord = cost_cloud_points(ca);
        double s = 0, m = 0;
        for (size_t i = 0; i < NA; i++) {
            const double d = bf_nearest_sq(b, NB, ord + 3 * i);
            s += sqrt(d);
            m = fmax(m, d);
        }
        assert_true(cost_d1_ref(cb, ord, NA) == s / NA); /* d1 with B's grid */
        assert_true(cost_d2_data_ref(cb, ord, NA) == sqrt(m));
        /* the direction matters: model to data is another number */
        assert_true(fabs(cost_d1_ref(ca, b, NB) - s / NA) > 1e-3);
        cost_cloud_destroy(ca);
        cost_cloud_destroy(cb);
    }
    assert_true(isinf(cost_d2_data_ref(NULL, a, NA)));
    free(a);
    free(b);
}

/* The same through cost_eval() on rendered tiles: D1_DATA and D2_DATA of a
 * batch equal the brute-force loop over each tile's back-projected model
 * points, and a model that covers only part of the observation pays for the
 * part it leaves bare (where the model-to-data d1 does not). */
static void test_data_to_model_costs_of_a_batch(void **state)
{
    (void)state;
    frame f;
    frame_make(&f);
    cost_cloud *cc = NULL;
    assert_int_equal(HT_OK, cost_cloud_create(f.a, f.na, &cc, NULL, 0));
    enum { TW = 160, TH = 120 };
    const rd_roi roi = {80, 60, TW, TH};
    float *tiles = calloc((size_t)2 * TW * TH, sizeof(float));
    const rd_layout lay = {2, 1, 2 * TW, (size_t)2 * TW * TH};
    /* tile 0: the observation itself; tile 1: a sphere of half its radius */
    draw_sphere(tiles, lay.pitch, &f.cam, roi, OBS_C, OBS_R);
    draw_sphere(tiles + TW, lay.pitch, &f.cam, roi, OBS_C, OBS_R / 2);
    cost_batch b = {&f.cam, roi, lay, tiles, 2};
    cost_ctx *ctx = NULL;
    assert_int_equal(HT_OK, cost_create(NULL, 2, lay.floats, &ctx, NULL, 0));
    cost_observation obs = {NULL, cc, NULL, NULL};
    double d1[2], d2[2], d1m[2];
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_D1_DATA, &obs, &b, d1, NULL, 0));
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_D2_DATA, &obs, &b, d2, NULL, 0));
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_D1_MODEL, &obs, &b, d1m, NULL, 0));
    float *pts = malloc(3 * (size_t)TW * TH * sizeof(float));
    const float *ord = cost_cloud_points(cc);
    for (size_t k = 0; k < 2; k++) {
        const size_t nb = cost_tile_points(&b, k, pts);
        double s = 0, m = 0;
        for (size_t i = 0; i < f.na; i++) {
            const double d = bf_nearest_sq(pts, nb, ord + 3 * i);
            s += sqrt(d);
            m = fmax(m, d);
        }
        assert_true(d1[k] == s / (double)f.na);
        assert_true(d2[k] == sqrt(m));
    }
    assert_true(d1[0] < 1e-3 && d2[0] < 1e-3);
    /* the half-size sphere lies inside the observed one's outline, in front
     * of it: model to data it is off by at most its own offset, data to
     * model the observed rim is 17 mm and more from it */
    assert_true(d2[1] > 15.0 && d1[1] > d1m[1]);
    free(pts);
    free(tiles);
    cost_destroy(ctx);
    cost_cloud_destroy(cc);
    frame_free(&f);
}

/* ---- the two-sided cost ---------------------------------------------------- */

/* FD by its definition, in double, from the tile and the observed image:
 * F (given) + w (1/|O|) sum over the observed pixels of min(|z_O - z_B|,
 * tau), tau where no model pixel is. */
static double bf_fd(double f, const cost_batch *b, size_t k, const uint16_t *obs, double w,
                    double tau)
{
    const int W = b->cam->width, H = b->cam->height;
    const size_t col = k % (size_t)b->layout.cols, row = k / (size_t)b->layout.cols;
    const float *t = b->tiles + row * (size_t)b->roi.h * b->layout.pitch + col * (size_t)b->roi.w;
    double dsum = 0;
    long no = 0, nm = 0;
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++) {
            const int x = u - b->roi.u0, y = v - b->roi.v0;
            const int in = x >= 0 && x < b->roi.w && y >= 0 && y < b->roi.h;
            const double zb = in ? t[(size_t)y * b->layout.pitch + (size_t)x] : 0.0;
            const int model = zb > 0 && isfinite(zb);
            const double zo = obs[(size_t)v * W + u];
            nm += model;
            if (zo > 0) {
                no++;
                dsum += model ? fmin(fabs(zo - zb), tau) : tau;
            }
        }
    if (nm == 0)
        return INFINITY;
    return f + w * dsum / (double)no;
}

/* FD on the C backend equals its definition computed by brute force, for
 * several weights and truncations; with w = 0 it is F to the last bit. */
static void test_fd_is_f_plus_the_data_term_by_brute_force(void **state)
{
    (void)state;
    obs_frame o;
    obs_frame_make(&o);
    const frame f = o.f;
    const uint16_t *mask = o.mask;
    enum { N = 5, TW = 120, TH = 100 };
    const rd_roi roi = {100, 70, TW, TH};
    const rd_layout lay = {N, 1, N * TW, (size_t)N * TW * TH};
    float *tiles = calloc(lay.floats, sizeof(float));
    /* the observation, moved sideways, towards the camera, shrunk, grown,
     * and one sphere partly outside the ROI (cut: the ROI is what counts) */
    const double mv[N][4] = {{0, 0, 0, 35}, {6, 0, 0, 35}, {0, 0, -12, 35}, {0, 0, 0, 25},
                             {0, 0, 0, 45}};
    for (int k = 0; k < N; k++) {
        const double c[3] = {OBS_C[0] + mv[k][0], OBS_C[1] + mv[k][1], OBS_C[2] + mv[k][2]};
        draw_sphere(tiles + (size_t)k * TW, lay.pitch, &f.cam, roi, c, mv[k][3]);
    }
    cost_batch b = {&f.cam, roi, lay, tiles, N};
    cost_ctx *ctx = NULL;
    assert_int_equal(HT_OK, cost_create(NULL, N, lay.floats, &ctx, NULL, 0));
    cost_depth dep;
    assert_int_equal(HT_OK, cost_depth_make(ctx, &f.cam, mask, &dep, NULL, 0));
    assert_int_equal(cost_mask_count(&f.cam, mask), dep.count);
    assert_null(dep.device);
    cost_observation obs = {&o.bv.v, NULL, mask, &dep};
    double fc[N], fd[N];
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_F_TRILINEAR, &obs, &b, fc, NULL, 0));
    const double ws[3] = {1.0, 0.3, 2.0}, taus[3] = {25.0, 10.0, 40.0};
    for (int i = 0; i < 3; i++) {
        assert_int_equal(HT_OK, cost_set_data_term(ctx, ws[i], taus[i]));
        assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_FD, &obs, &b, fd, NULL, 0));
        for (int k = 0; k < N; k++) {
            const double want = bf_fd(fc[k], &b, k, mask, ws[i], taus[i]);
            /* per-pixel terms in float: 1e-6 relative of a few thousand */
            assert_true(fabs(fd[k] - want) <= 1e-5 * want);
        }
        /* the true pose scores best, and by the data term more clearly */
        for (int k = 1; k < N; k++)
            assert_true(fd[0] < fd[k]);
    }
    assert_int_equal(HT_OK, cost_set_data_term(ctx, 0.0, 25.0));
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_FD, &obs, &b, fd, NULL, 0));
    assert_memory_equal(fd, fc, sizeof fd);
    /* the shrunk sphere, tucked inside the data, leaves the observed rim
     * bare: the data term sees it */
    assert_int_equal(HT_OK, cost_set_data_term(ctx, 1.0, 25.0));
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_FD, &obs, &b, fd, NULL, 0));
    assert_true(fd[3] - fc[3] > fd[0] - fc[0] + 2.0);
    free(tiles);
    cost_destroy(ctx);
    obs_frame_free(&o);
}

/* A model that renders almost nothing cannot win under FD: one model pixel
 * on the observation scores better than the true pose under F (its one
 * lookup is near 0), but under FD it leaves every other observed pixel
 * unexplained and costs at least tau (|O| - 1) / |O|. */
static void test_fd_a_pose_that_renders_almost_nothing_cannot_win(void **state)
{
    (void)state;
    obs_frame o;
    obs_frame_make(&o);
    const frame f = o.f;
    const size_t px = (size_t)f.cam.width * f.cam.height;
    float *tiles = calloc(2 * px, sizeof(float));
    for (int y = 0; y < f.cam.height; y++)
        memcpy(tiles + (size_t)y * 2 * f.cam.width, f.depth + (size_t)y * f.cam.width,
               (size_t)f.cam.width * sizeof(float));
    /* tile 1: the observation's centre pixel only, at the observed depth */
    const int uc = (int)lrint(f.cam.cx + f.cam.fx * OBS_C[0] / (OBS_C[2] - OBS_R));
    const int vc = (int)lrint(f.cam.cy + f.cam.fy * OBS_C[1] / (OBS_C[2] - OBS_R));
    tiles[(size_t)vc * 2 * f.cam.width + f.cam.width + uc] = f.depth[(size_t)vc * f.cam.width + uc];
    cost_batch b = {&f.cam, f.roi, {2, 1, 2 * f.cam.width, 2 * px}, tiles, 2};
    cost_ctx *ctx = NULL;
    assert_int_equal(HT_OK, cost_create(NULL, 2, 2 * px, &ctx, NULL, 0));
    cost_depth dep;
    assert_int_equal(HT_OK, cost_depth_make(ctx, &f.cam, o.mask, &dep, NULL, 0));
    cost_observation obs = {&o.bv.v, NULL, o.mask, &dep};
    double fc[2], fd[2];
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &b, fc, NULL, 0));
    assert_true(fc[1] <= fc[0]); /* F cannot tell them apart */
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_FD, &obs, &b, fd, NULL, 0));
    assert_true(fd[1] > fd[0]);
    assert_true(fd[1] >= 25.0 * (double)(dep.count - 1) / (double)dep.count);
    free(tiles);
    cost_destroy(ctx);
    obs_frame_free(&o);
}

static void test_bad_sizes_and_arguments_get_exact_status(void **state)
{
    (void)state;
    ht_camera cam = cam_default();
    cost_ctx *ctx = NULL;
    char err[256] = "";
    assert_int_equal(HT_ERR_INVALID_ARG, cost_create(NULL, 0, 100, &ctx, err, sizeof err));
    assert_null(ctx);
    assert_int_equal(HT_ERR_INVALID_ARG, cost_create(NULL, 4, 0, &ctx, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, cost_create(NULL, 4, 100, NULL, err, sizeof err));
    assert_int_equal(HT_OK, cost_create(NULL, 4, 4 * 100, &ctx, err, sizeof err));
    assert_int_equal(4, cost_max_batch(ctx));
    assert_int_equal(400, cost_tiles_capacity(ctx));
    float *tiles = NULL;
    assert_int_equal(HT_OK, cost_tiles_acquire(ctx, &tiles, err, sizeof err));
    assert_non_null(tiles);
    assert_int_equal(0, (uintptr_t)tiles % COST_TILE_ALIGN);
    memset(tiles, 0, 400 * sizeof(float));
    tiles[5] = 300.0f;
    float vol[8] = {1, 1, 1, 1, 1, 1, 1, 1};
    cost_volume cv = {{2, 2, 2, 2, {-500, -500, 0}, 500}, NULL, vol};
    cost_observation obs = {&cv, NULL, NULL, NULL};
    double c[5];
    /* a 10 x 10 ROI, a 2 x 2 grid of tiles */
    cost_batch ok = {&cam, {0, 0, 10, 10}, {2, 2, 20, 400}, tiles, 4};
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &ok, c, err, sizeof err));
    assert_true(c[0] == 1.0);
    cost_batch b = ok;
    b.n = 0;
    assert_int_equal(HT_ERR_INVALID_ARG, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &b, c, err,
                                                   sizeof err));
    b.n = 5; /* over max_batch */
    assert_int_equal(HT_ERR_SIZE, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &b, c, err, sizeof err));
    assert_non_null(strstr(err, "at most 4"));
    b = ok;
    b.layout = (rd_layout){1, 3, 10, 300};
    b.n = 4; /* the grid holds 3 */
    assert_int_equal(HT_ERR_SIZE, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &b, c, err, sizeof err));
    b = ok;
    b.layout.pitch = 21;
    assert_int_equal(HT_ERR_SIZE, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &b, c, err, sizeof err));
    b = ok;
    b.layout.floats = 399;
    assert_int_equal(HT_ERR_SIZE, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &b, c, err, sizeof err));
    b = ok; /* 3 x 2 tiles of 10 x 10 = 600 floats, over the buffer's 400 */
    b.layout = (rd_layout){3, 2, 30, 600};
    assert_int_equal(HT_ERR_SIZE, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &b, c, err, sizeof err));
    assert_non_null(strstr(err, "holds 400"));
    b = ok;
    b.roi.w = 0;
    assert_int_equal(HT_ERR_INVALID_ARG,
                     cost_eval(ctx, HT_COST_F_NEAREST, &obs, &b, c, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG,
                     cost_eval(ctx, (ht_cost)(HT_COST_LAST + 1), &obs, &ok, c, err, sizeof err));
    assert_non_null(strstr(err, "unknown cost kind"));
    cost_observation none = {NULL, NULL, NULL, NULL};
    for (int kind = HT_COST_F_TRILINEAR; kind <= HT_COST_LAST; kind++)
        assert_int_equal(HT_ERR_INVALID_ARG,
                         cost_eval(ctx, (ht_cost)kind, &none, &ok, c, err, sizeof err));
    cost_volume dev_only = cv;
    dev_only.host = NULL;
    dev_only.device = (cl_mem)&dev_only; /* never dereferenced: no OpenCL here */
    cost_observation dev_obs = {&dev_only, NULL, NULL, NULL};
    assert_int_equal(HT_ERR_INVALID_ARG,
                     cost_eval(ctx, HT_COST_F_TRILINEAR, &dev_obs, &ok, c, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, cost_eval(ctx, HT_COST_F_NEAREST, &obs, &ok, NULL, err,
                                                   sizeof err));
    assert_null(cost_last_sums(NULL));
    assert_null(cost_last_data_sums(ctx)); /* no FD evaluation yet */
    /* FD: no observed depth; an ROI reaching outside the image; bad terms */
    assert_int_equal(HT_ERR_INVALID_ARG,
                     cost_eval(ctx, HT_COST_FD, &obs, &ok, c, err, sizeof err));
    assert_non_null(strstr(err, "observed depth"));
    uint16_t *zero = calloc((size_t)cam.width * cam.height, sizeof *zero);
    cost_depth dep;
    assert_int_equal(HT_ERR_INVALID_ARG, cost_depth_make(ctx, &cam, NULL, &dep, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, cost_depth_make(NULL, &cam, zero, &dep, err, sizeof err));
    assert_int_equal(HT_OK, cost_depth_make(ctx, &cam, zero, &dep, err, sizeof err));
    assert_int_equal(0, dep.count);
    cost_observation fobs = obs;
    fobs.depth = &dep;
    cost_batch out = ok;
    out.roi.u0 = -1;
    assert_int_equal(HT_ERR_INVALID_ARG,
                     cost_eval(ctx, HT_COST_FD, &fobs, &out, c, err, sizeof err));
    assert_non_null(strstr(err, "inside"));
    out.roi.u0 = cam.width - out.roi.w + 1;
    assert_int_equal(HT_ERR_INVALID_ARG,
                     cost_eval(ctx, HT_COST_FD, &fobs, &out, c, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, cost_set_data_term(ctx, -1.0, 25.0));
    assert_int_equal(HT_ERR_INVALID_ARG, cost_set_data_term(ctx, NAN, 25.0));
    assert_int_equal(HT_ERR_INVALID_ARG, cost_set_data_term(ctx, 1.0, 0.0));
    assert_int_equal(HT_ERR_INVALID_ARG, cost_set_data_term(ctx, 1.0, INFINITY));
    assert_int_equal(HT_ERR_INVALID_ARG, cost_set_data_term(NULL, 1.0, 25.0));
    /* an observation with no hand pixel: D has nothing to average, FD = F */
    double cf[4], cfd[4];
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_F_TRILINEAR, &fobs, &ok, cf, err, sizeof err));
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_FD, &fobs, &ok, cfd, err, sizeof err));
    assert_memory_equal(cf, cfd, sizeof cf);
    cost_depth_release(&dep);
    cost_depth_release(NULL);
    free(zero);
    cost_destroy(ctx);
    cost_destroy(NULL);
}

/* ---- the OpenCL kernel against the C loop ---------------------------------- */

typedef struct cl_fixture {
    clx_ctx *cl;
} cl_fixture;

static int cl_setup(void **state)
{
    static cl_fixture fx;
    char err[512] = "";
    fx.cl = NULL;
    ht_status s = clx_create(NULL, &fx.cl, err, sizeof err);
    if (s != HT_OK)
        print_message("      no OpenCL device (%s): %s\n", ht_status_name(s), err);
    *state = &fx;
    return 0;
}

static int cl_teardown(void **state)
{
    cl_fixture *fx = *state;
    clx_destroy(fx->cl);
    return 0;
}

/* The test frame, its brute-force volume and that volume on the device. */
typedef struct dev_frame {
    frame f;
    bf_volume bv;
    cost_volume cv; /* cv.device: bv's data, copied */
} dev_frame;

static void dev_frame_make(cl_fixture *fx, dev_frame *d)
{
    frame_make(&d->f);
    bf_volume_build(d->f.a, d->f.na, VOXEL_MM, MARGIN_MM, &d->bv);
    const vol_grid *g = &d->bv.v.grid;
    cl_int rc;
    size_t vbytes = (size_t)g->pitch * g->ny * g->nz * sizeof(float);
    cl_mem dev = clCreateBuffer(fx->cl->context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, vbytes,
                                d->bv.data, &rc);
    assert_int_equal(CL_SUCCESS, rc);
    d->cv = (cost_volume){*g, dev, NULL};
}

static void dev_frame_free(dev_frame *d)
{
    clReleaseMemObject(d->cv.device);
    free(d->bv.data);
    frame_free(&d->f);
}

/* A batch of 11 poses in a 4 x 3 grid of 93 x 80 tiles: spheres moved around
 * the observation, some partly or wholly outside the volume's box, one
 * empty, and one tile with NaN and infinite pixels (not model points). Each
 * pose is compared with the C loop over a single-tile copy of its tile:
 * counts exactly, sums to 2e-6 relative (float accumulation over at most a
 * few thousand terms in the kernel, double in C; the per-point values are
 * the same float operations). */
static void test_kernel_batch_equals_one_pose_at_a_time_c_loop(void **state)
{
    cl_fixture *fx = *state;
    if (!fx->cl)
        skip();
    dev_frame d;
    dev_frame_make(fx, &d);
    const frame *f = &d.f;
    const bf_volume *bv = &d.bv;
    const vol_grid *g = &bv->v.grid;
    cost_observation obs = {&d.cv, NULL, NULL, NULL};

    /* TW % 8 != 0: the kernel's 8-pixel groups and its one-by-one row ends */
    enum { N = 11, COLS = 4, ROWS = 3, TW = 93, TH = 80 };
    const rd_roi roi = {112, 72, TW, TH};
    const rd_layout lay = {COLS, ROWS, COLS * TW, (size_t)COLS * TW * ROWS * TH};
    char err[2048] = "";
    cost_ctx *ctx = NULL, *cref = NULL;
    assert_int_equal(HT_OK, cost_create(fx->cl, N, lay.floats + 17, &ctx, err, sizeof err));
    assert_int_equal(HT_OK, cost_create(NULL, 1, (size_t)TW * TH, &cref, err, sizeof err));
    float *tiles = NULL;
    assert_int_equal(HT_OK, cost_tiles_acquire(ctx, &tiles, err, sizeof err));
    memset(tiles, 0, lay.floats * sizeof(float));
    float *one = malloc((size_t)TW * TH * sizeof(float));
    const double moves[N][4] = {{0, 0, 0, 35},    {4, -3, 2, 34},  {-10, 6, -5, 30},
                                {0, 0, 0, 0},     {20, 15, 40, 35}, {0, 0, 90, 20},
                                {-30, 0, -60, 18}, {7, 7, 7, 28},  {0, -25, 0, 35},
                                {2, 1, -1, 36},   {0, 0, 0, 35}};
    for (int k = 0; k < N; k++) {
        if (moves[k][3] == 0)
            continue; /* empty */
        const double c[3] = {OBS_C[0] + moves[k][0], OBS_C[1] + moves[k][1],
                             OBS_C[2] + moves[k][2]};
        float *t = tiles + (size_t)(k / COLS) * TH * lay.pitch + (size_t)(k % COLS) * TW;
        draw_sphere(t, lay.pitch, &f->cam, roi, c, moves[k][3]);
    }
    { /* pose 10: the observation with bad pixels */
        float *t = tiles + (size_t)(10 / COLS) * TH * lay.pitch + (size_t)(10 % COLS) * TW;
        t[40 * lay.pitch + 40] = NAN;
        t[41 * lay.pitch + 40] = INFINITY;
        t[42 * lay.pitch + 40] = -5.0f;
        t[43 * lay.pitch + TW - 2] = NAN; /* in the row's last TW % 8 */
        t[44 * lay.pitch + TW - 1] = INFINITY;
    }
    /* the oracle: the C loop over the same buffer */
    double want[2][N];
    long want_n[N];
    for (int lk = 0; lk < 2; lk++)
        for (int k = 0; k < N; k++) {
            const float *t = tiles + (size_t)(k / COLS) * TH * lay.pitch + (size_t)(k % COLS) * TW;
            for (int y = 0; y < TH; y++)
                memcpy(one + (size_t)y * TW, t + (size_t)y * lay.pitch, TW * sizeof(float));
            cost_batch b1 = one_tile(&f->cam, roi, one);
            double s;
            long n;
            cost_f_tile_ref(&b1, 0, g, bv->data, (cost_lookup)lk, &s, &n);
            want[lk][k] = n ? s / (double)n : INFINITY;
            want_n[k] = n;
        }
    assert_true(want_n[3] == 0);
    for (int k = 0; k < N; k++)
        if (k != 3)
            assert_true(want_n[k] > 100);

    /* three ways in: the context's own buffer (zero-copy), the caller's
     * aligned array (zero-copy), the caller's unaligned array (one copy) */
    float *aligned = ht_aligned_alloc(COST_TILE_ALIGN, lay.floats * sizeof(float) + 64);
    memcpy(aligned, tiles, lay.floats * sizeof(float));
    float *shifted = malloc(lay.floats * sizeof(float) + 64);
    float *unaligned = (float *)((char *)shifted + 4); /* never 128-aligned */
    memmove(unaligned, tiles, lay.floats * sizeof(float));
    const float *inputs[3] = {tiles, aligned, unaligned};
    for (int way = 0; way < 3; way++)
        for (int lk = 0; lk < 2; lk++) {
            if (way == 0) {
                float *again = NULL;
                assert_int_equal(HT_OK, cost_tiles_acquire(ctx, &again, err, sizeof err));
                assert_ptr_equal(tiles, again);
            }
            cost_batch b = {&f->cam, roi, lay, inputs[way], N};
            double got[N];
            ht_cost kind = lk == COST_LOOKUP_NEAREST ? HT_COST_F_NEAREST : HT_COST_F_TRILINEAR;
            ht_status s = cost_eval(ctx, kind, &obs, &b, got, err, sizeof err);
            if (s != HT_OK)
                print_message("%s\n", err);
            assert_int_equal(HT_OK, s);
            const long *cnt = cost_last_counts(ctx);
            for (int k = 0; k < N; k++) {
                assert_int_equal(want_n[k], cnt[k]);
                if (want_n[k] == 0) {
                    assert_true(isinf(got[k]) && got[k] > 0);
                    continue;
                }
                assert_true(fabs(got[k] - want[lk][k]) <= 2e-6 * want[lk][k] + 1e-9);
            }
        }
    /* the same batch on the C backend gives the oracle to the last bit */
    cost_volume hv = {*g, NULL, bv->data};
    cost_observation hobs = {&hv, NULL, NULL, NULL};
    cost_ctx *cc = NULL;
    assert_int_equal(HT_OK, cost_create(NULL, N, lay.floats, &cc, err, sizeof err));
    cost_batch b = {&f->cam, roi, lay, aligned, N};
    double got[N];
    assert_int_equal(HT_OK, cost_eval(cc, HT_COST_F_TRILINEAR, &hobs, &b, got, err, sizeof err));
    for (int k = 0; k < N; k++)
        assert_true(got[k] == want[1][k]);
    cost_destroy(cc);
    ht_aligned_free(aligned);
    free(shifted);
    free(one);
    cost_destroy(cref);
    cost_destroy(ctx);
    dev_frame_free(&d);
}

/* One model pixel per tile, anywhere in the image and at depths in front
 * of, inside and behind the volume: with one point a pose, the kernel's
 * sum is that point's value, so F equals the C lookup of the same float
 * point bit for bit. Points inside the box by half a voxel take the
 * kernel's fast path, the others its general path; both must give the C
 * lookup's bits, under both lookups. */
static void test_kernel_point_values_equal_the_c_lookup_bit_for_bit(void **state)
{
    cl_fixture *fx = *state;
    if (!fx->cl)
        skip();
    dev_frame d;
    dev_frame_make(fx, &d);
    const frame *f = &d.f;
    const bf_volume *bv = &d.bv;
    const vol_grid *g = &bv->v.grid;
    cost_observation obs = {&d.cv, NULL, NULL, NULL};

    enum { N = 48, TW = 320, TH = 240 };
    const rd_roi roi = {0, 0, TW, TH};
    const rd_layout lay = {1, N, TW, (size_t)TW * TH * N};
    char err[2048] = "";
    cost_ctx *ctx = NULL;
    assert_int_equal(HT_OK, cost_create(fx->cl, N, lay.floats, &ctx, err, sizeof err));
    float *tiles = NULL;
    assert_int_equal(HT_OK, cost_tiles_acquire(ctx, &tiles, err, sizeof err));
    memset(tiles, 0, lay.floats * sizeof(float));
    float *one = calloc((size_t)TW * TH, sizeof(float));
    int px[N][2];
    float pz[N];
    uint32_t r = 12345;
    int inside = 0, outside = 0;
    for (int k = 0; k < N; k++) {
        /* a fixed LCG: pixels over the whole image, depths 0.6x to 1.4x
         * the observation's */
        r = r * 1664525u + 1013904223u;
        px[k][0] = (int)(r >> 8) % TW;
        r = r * 1664525u + 1013904223u;
        px[k][1] = (int)(r >> 8) % TH;
        r = r * 1664525u + 1013904223u;
        pz[k] = (float)(OBS_C[2] * (0.6 + 0.8 * (double)(r >> 8) / 16777216.0));
        if (k < 8) { /* the observed sphere's centre column: inside */
            px[k][0] = (int)lrint(f->cam.cx + f->cam.fx * OBS_C[0] / OBS_C[2]) + k;
            px[k][1] = (int)lrint(f->cam.cy + f->cam.fy * OBS_C[1] / OBS_C[2]);
            pz[k] = (float)OBS_C[2] + (float)k;
        }
        tiles[(size_t)k * TH * TW + (size_t)px[k][1] * TW + (size_t)px[k][0]] = pz[k];
    }
    cost_batch b = {&f->cam, roi, lay, tiles, N};
    for (int lk = 0; lk < 2; lk++) {
        double got[N];
        ht_cost kind = lk == COST_LOOKUP_NEAREST ? HT_COST_F_NEAREST : HT_COST_F_TRILINEAR;
        ht_status s = cost_eval(ctx, kind, &obs, &b, got, err, sizeof err);
        if (s != HT_OK)
            print_message("%s\n", err);
        assert_int_equal(HT_OK, s);
        for (int k = 0; k < N; k++) {
            one[(size_t)px[k][1] * TW + (size_t)px[k][0]] = pz[k];
            cost_batch b1 = one_tile(&f->cam, roi, one);
            float q[3];
            assert_int_equal(1, cost_tile_points(&b1, 0, q));
            double want;
            long n;
            cost_f_tile_ref(&b1, 0, g, bv->data, (cost_lookup)lk, &want, &n);
            assert_int_equal(1, n);
            one[(size_t)px[k][1] * TW + (size_t)px[k][0]] = 0.0f;
            if (memcmp(&got[k], &want, sizeof want) != 0)
                fail_msg("%s, pixel (%d, %d) at %.3f mm: kernel %.9g, C %.9g",
                         lk ? "trilinear" : "nearest", px[k][0], px[k][1], (double)pz[k],
                         got[k], want);
            if (lk == 0) {
                const double gx = (q[0] - g->origin_mm[0]) / g->voxel_mm;
                const double gy = (q[1] - g->origin_mm[1]) / g->voxel_mm;
                const double gz = (q[2] - g->origin_mm[2]) / g->voxel_mm;
                const int in = gx > 0.5 && gx < g->nx - 0.5 && gy > 0.5 && gy < g->ny - 0.5 &&
                               gz > 0.5 && gz < g->nz - 0.5;
                inside += in;
                outside += !in;
            }
        }
    }
    print_message("%d points inside the box by half a voxel, %d not\n", inside, outside);
    assert_true(inside >= 8 && outside >= 8); /* both paths ran */
    free(one);
    cost_destroy(ctx);
    dev_frame_free(&d);
}

/* The two-sided kernel against the C loop: on the batch of spheres the
 * model-pixel counts are equal, the costs within 2e-6 (float sums in the
 * kernel); with w = 0 the kernel's FD is its F to the last bit; and with one
 * model pixel a pose, anywhere (8-pixel groups and row ends alike), the
 * kernel's FD equals the C backend's bit for bit, so each pixel's data
 * term is the same float operation. */
static void test_kernel_fd_equals_the_c_loop(void **state)
{
    cl_fixture *fx = *state;
    if (!fx->cl)
        skip();
    dev_frame d;
    dev_frame_make(fx, &d);
    const frame *f = &d.f;
    const vol_grid *g = &d.bv.v.grid;
    uint16_t *mask = mask_of(f);
    enum { N = 11, COLS = 4, ROWS = 3, TW = 93, TH = 80 };
    const rd_roi roi = {112, 72, TW, TH};
    const rd_layout lay = {COLS, ROWS, COLS * TW, (size_t)COLS * TW * ROWS * TH};
    char err[2048] = "";
    cost_ctx *ctx = NULL, *cc = NULL;
    assert_int_equal(HT_OK, cost_create(fx->cl, N, lay.floats, &ctx, err, sizeof err));
    assert_int_equal(HT_OK, cost_create(NULL, N, lay.floats, &cc, err, sizeof err));
    cost_depth dk, dc;
    assert_int_equal(HT_OK, cost_depth_make(ctx, &f->cam, mask, &dk, err, sizeof err));
    assert_int_equal(HT_OK, cost_depth_make(cc, &f->cam, mask, &dc, err, sizeof err));
    assert_non_null(dk.device);
    assert_int_equal(dk.count, dc.count);
    cost_volume hv = {*g, NULL, d.bv.data};
    cost_observation ok_obs = {&d.cv, NULL, mask, &dk}, oc_obs = {&hv, NULL, mask, &dc};
    float *tiles = NULL;
    assert_int_equal(HT_OK, cost_tiles_acquire(ctx, &tiles, err, sizeof err));
    memset(tiles, 0, lay.floats * sizeof(float));
    const double moves[N][4] = {{0, 0, 0, 35},     {4, -3, 2, 34},  {-10, 6, -5, 30},
                                {0, 0, 0, 0},      {20, 15, 40, 35}, {0, 0, 90, 20},
                                {-30, 0, -60, 18}, {7, 7, 7, 28},   {0, -25, 0, 35},
                                {2, 1, -1, 36},    {0, 0, -20, 35}};
    for (int k = 0; k < N; k++) {
        if (moves[k][3] == 0)
            continue;
        const double c[3] = {OBS_C[0] + moves[k][0], OBS_C[1] + moves[k][1],
                             OBS_C[2] + moves[k][2]};
        draw_sphere(tiles + (size_t)(k / COLS) * TH * lay.pitch + (size_t)(k % COLS) * TW,
                    lay.pitch, &f->cam, roi, c, moves[k][3]);
    }
    cost_batch b = {&f->cam, roi, lay, tiles, N};
    double fk[N], fdk[N], fdc[N];
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_FD, &ok_obs, &b, fdk, err, sizeof err));
    const long *nk = cost_last_counts(ctx);
    long nk_copy[N];
    memcpy(nk_copy, nk, sizeof nk_copy);
    double sk[N];
    memcpy(sk, cost_last_data_sums(ctx), sizeof sk);
    assert_int_equal(HT_OK, cost_eval(cc, HT_COST_FD, &oc_obs, &b, fdc, err, sizeof err));
    const long *nc = cost_last_counts(cc);
    const double *sc = cost_last_data_sums(cc);
    int with_data = 0;
    for (int k = 0; k < N; k++) {
        assert_int_equal(nk_copy[k], nc[k]);
        assert_true(fabs(sk[k] - sc[k]) <= 2e-6 * sc[k] + 1e-6);
        with_data += sc[k] > 0;
        if (nc[k] == 0) {
            assert_true(isinf(fdk[k]) && isinf(fdc[k]));
            continue;
        }
        assert_true(fabs(fdk[k] - fdc[k]) <= 2e-6 * fdc[k] + 1e-9);
    }
    assert_true(with_data >= 8);
    assert_int_equal(HT_OK, cost_set_data_term(ctx, 0.0, 25.0));
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_FD, &ok_obs, &b, fdk, err, sizeof err));
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_F_TRILINEAR, &ok_obs, &b, fk, err, sizeof err));
    assert_memory_equal(fk, fdk, sizeof fk);
    assert_int_equal(HT_OK, cost_set_data_term(ctx, 1.5, 12.0));
    assert_int_equal(HT_OK, cost_set_data_term(cc, 1.5, 12.0));

    /* one model pixel a pose, full-image tiles: the observation's pixels
     * (some in a group of 8, some in a row's last w % 8, one where the
     * observation has none) */
    enum { M = 24, FW = 317, FH = 240 }; /* 317 % 8 = 5: row ends */
    cost_destroy(ctx);
    cost_destroy(cc);
    const rd_roi full = {0, 0, FW, FH};
    const rd_layout l1 = {1, M, FW, (size_t)FW * FH * M};
    assert_int_equal(HT_OK, cost_create(fx->cl, M, l1.floats, &ctx, err, sizeof err));
    assert_int_equal(HT_OK, cost_create(NULL, M, l1.floats, &cc, err, sizeof err));
    assert_int_equal(HT_OK, cost_set_data_term(ctx, 1.5, 12.0));
    assert_int_equal(HT_OK, cost_set_data_term(cc, 1.5, 12.0));
    assert_int_equal(HT_OK, cost_tiles_acquire(ctx, &tiles, err, sizeof err));
    memset(tiles, 0, l1.floats * sizeof(float));
    const int uc = (int)lrint(f->cam.cx + f->cam.fx * OBS_C[0] / OBS_C[2]);
    const int vc = (int)lrint(f->cam.cy + f->cam.fy * OBS_C[1] / OBS_C[2]);
    for (int k = 0; k < M; k++) {
        const int u = k == M - 1 ? 2 : k % 2 ? FW - 1 - (k % 5) : uc - 8 + k;
        const int v = k == M - 1 ? 3 : vc - 10 + k;
        const float zo = (float)mask[(size_t)v * f->cam.width + u];
        /* in front of, on and behind the observation, some beyond tau */
        const float z = zo > 0 ? zo + (float)(k % 7 - 3) * 4.1f : 420.0f;
        tiles[(size_t)k * FH * FW + (size_t)v * FW + (size_t)u] = z;
    }
    cost_batch b1 = {&f->cam, full, l1, tiles, M};
    double gk[M], gc[M];
    cost_observation ok1 = {&d.cv, NULL, mask, &dk};
    assert_int_equal(HT_OK, cost_eval(ctx, HT_COST_FD, &ok1, &b1, gk, err, sizeof err));
    assert_int_equal(HT_OK, cost_eval(cc, HT_COST_FD, &oc_obs, &b1, gc, err, sizeof err));
    for (int k = 0; k < M; k++)
        if (memcmp(&gk[k], &gc[k], sizeof gk[k]) != 0)
            fail_msg("pose %d: kernel %.17g, C %.17g", k, gk[k], gc[k]);
    cost_depth_release(&dk);
    cost_depth_release(&dc);
    free(mask);
    cost_destroy(ctx);
    cost_destroy(cc);
    dev_frame_free(&d);
}

int main(void)
{
    const struct CMUnitTest c_tests[] = {
        cmocka_unit_test(test_tile_points_back_project_with_the_intrinsics),
        cmocka_unit_test(test_f_trilinear_within_a_voxel_diagonal_of_exact_d1),
        cmocka_unit_test(test_lookups_against_an_independent_trilinear_oracle),
        cmocka_unit_test(test_f_is_zero_when_the_model_cloud_is_the_observed_cloud),
        cmocka_unit_test(test_outside_the_box_cost_bounds),
        cmocka_unit_test(test_d1_and_d2_equal_brute_force_exactly),
        cmocka_unit_test(test_cloud_skips_non_finite_points),
        cmocka_unit_test(test_silhouette_is_disagreement_over_union),
        cmocka_unit_test(test_empty_render_costs_infinity_under_every_kind),
        cmocka_unit_test(test_d1_and_d2_data_to_model_equal_brute_force_exactly),
        cmocka_unit_test(test_data_to_model_costs_of_a_batch),
        cmocka_unit_test(test_fd_is_f_plus_the_data_term_by_brute_force),
        cmocka_unit_test(test_fd_a_pose_that_renders_almost_nothing_cannot_win),
        cmocka_unit_test(test_bad_sizes_and_arguments_get_exact_status),
    };
    const struct CMUnitTest cl_tests[] = {
        cmocka_unit_test(test_kernel_batch_equals_one_pose_at_a_time_c_loop),
        cmocka_unit_test(test_kernel_point_values_equal_the_c_lookup_bit_for_bit),
        cmocka_unit_test(test_kernel_fd_equals_the_c_loop),
    };
    int fails = cmocka_run_group_tests_name("cost (C)", c_tests, NULL, NULL);
    fails += cmocka_run_group_tests_name("cost (OpenCL)", cl_tests, cl_setup, cl_teardown);
    return fails;
}
