/* Renderer tests: depth and silhouettes against ray intersections computed
 * here in double precision (an independent oracle), batches against single
 * renders, and misuse. */
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#ifdef HT_HAVE_EGL
#include <EGL/egl.h>
#endif

#include "hand_model.h"
#include "raycast_oracle.h"
#include "render.h"
#include "util.h"

/* Depth tolerance, relative to camera z: float ray casting is far better. */
#define DEPTH_REL_TOL 1e-5

#define FB_W 1024
#define FB_H 1024

/* ---------------------------------------------------------------------- */
/* Fixtures and helpers                                                   */
/* ---------------------------------------------------------------------- */

/* The backend the group's tests run on (main() runs them on each that is
 * built); the GL backends that this build has, the default one first. */
static const char *g_backend = "osmesa";
static const char *g_gl[2];
static int g_n_gl;

static int setup(void **state)
{
    rd_renderer *r = NULL;
    char err[512] = "";
    ht_status s = rd_create(g_backend, FB_W, FB_H, &r, err, sizeof err);
    if (s != HT_OK) {
        print_error("rd_create: %s\n", err);
        return -1;
    }
    *state = r;
    return 0;
}

static int teardown(void **state)
{
    rd_destroy(*state);
    return 0;
}

static ht_camera off_centre_camera(void)
{
    ht_camera cam = {320, 240, 301.5, 296.25, 171.3, 109.8};
    return cam;
}

static ht_camera default_camera(void)
{
    ht_camera cam;
    ht_camera_default(&cam);
    return cam;
}

/* Renders n geometries; returns the 128-byte aligned output. */
static float *render(rd_renderer *r, const ht_camera *cam, const rd_roi *roi,
                     const hm_geometry *g, size_t n, rd_layout *layout)
{
    char err[1024] = "";
    assert_int_equal(HT_OK, rd_layout_for(r, roi, n, layout, err, sizeof err));
    float *out = ht_aligned_alloc(128, layout->floats * sizeof(float));
    assert_non_null(out);
    /* garbage, so that anything not written shows */
    for (size_t i = 0; i < layout->floats; i++)
        out[i] = -12345.0f;
    ht_status s = rd_render(r, cam, roi, g, n, out, err, sizeof err);
    if (s != HT_OK)
        print_error("rd_render: %s\n", err);
    assert_int_equal(HT_OK, s);
    return out;
}

static float tile_px(const float *out, const rd_layout *l, const rd_roi *roi, size_t k,
                     int x, int y)
{
    size_t col = k % (size_t)l->cols, row = k / (size_t)l->cols;
    return out[(row * (size_t)roi->h + (size_t)y) * (size_t)l->pitch +
               col * (size_t)roi->w + (size_t)x];
}

typedef struct cmp_stats {
    int covered, ambiguous, coverage_mismatch;
    double max_rel_err;
} cmp_stats;

/* Compares tile k against the oracle over the ROI. */
static cmp_stats compare_tile(const float *out, const rd_layout *l, const ht_camera *cam,
                              const rd_roi *roi, size_t k, const hm_geometry *g)
{
    cmp_stats st = {0, 0, 0, 0};
    for (int y = 0; y < roi->h; y++)
        for (int x = 0; x < roi->w; x++) {
            double u = roi->u0 + x, v = roi->v0 + y;
            double d[3] = {(u - cam->cx) / cam->fx, (v - cam->cy) / cam->fy, 1.0};
            double z;
            int amb;
            int hit = geometry_ray(g, d, &z, &amb);
            float got = tile_px(out, l, roi, k, x, y);
            st.covered += hit;
            if (amb) {
                st.ambiguous++;
                continue;
            }
            if (hit != (got != 0.0f)) {
                if (st.coverage_mismatch < 5)
                    print_message("pixel (%g, %g): oracle %s z=%g, rendered %g\n", u, v,
                                  hit ? "hit" : "miss", z, (double)got);
                st.coverage_mismatch++;
                continue;
            }
            if (hit) {
                double rel = fabs((double)got - z) / z;
                if (rel > st.max_rel_err)
                    st.max_rel_err = rel;
            }
        }
    return st;
}

static void expect_exact(rd_renderer *r, const ht_camera *cam, const rd_roi *roi,
                         const hm_geometry *g, int min_covered)
{
    rd_layout l;
    float *out = render(r, cam, roi, g, 1, &l);
    cmp_stats st = compare_tile(out, &l, cam, roi, 0, g);
    print_message("covered %d, ambiguous %d, mismatches %d, max rel depth err %.3g\n",
                  st.covered, st.ambiguous, st.coverage_mismatch, st.max_rel_err);
    assert_true(st.covered >= min_covered);
    /* ambiguity is a thin band along the outline, never the bulk */
    assert_true(st.ambiguous * 20 < st.covered);
    assert_int_equal(0, st.coverage_mismatch);
    assert_true(st.max_rel_err <= DEPTH_REL_TOL);
    ht_aligned_free(out);
}

static void add_sphere(hm_geometry *g, double x, double y, double z, double r)
{
    hm_sphere *s = &g->spheres[g->n_spheres++];
    s->c[0] = x;
    s->c[1] = y;
    s->c[2] = z;
    s->r = r;
}

static void add_cone(hm_geometry *g, const double a[3], double ra, const double b[3],
                     double rb)
{
    hm_cone *c = &g->cones[g->n_cones++];
    memcpy(c->a, a, sizeof c->a);
    memcpy(c->b, b, sizeof c->b);
    c->ra = ra;
    c->rb = rb;
}

/* A palm after the hand model's description: a truncated ellipsoid with
 * semi-axes (ax, ay, az), |s_y| <= tcut, closed by two half-ellipsoid caps
 * of height cap_h, all rotated by rot about the centre. */
static void add_palm(hm_geometry *g, const double centre[3], double rot[3][3],
                     double ax, double ay, double az, double tcut, double cap_h)
{
    double ring = sqrt(1 - tcut * tcut);
    double semi[3][3] = {{ax, ay, az}, {ax * ring, cap_h, az * ring},
                         {ax * ring, cap_h, az * ring}};
    double off[3] = {0, ay * tcut, -ay * tcut};
    double ylo[3] = {-tcut, 0, -1}, yhi[3] = {tcut, 1, 0};
    for (int p = 0; p < 3; p++) {
        hm_patch *pt = &g->patches[g->n_patches++];
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++)
                pt->m[i][j] = rot[i][j] * semi[p][j];
            pt->m[i][3] = centre[i] + rot[i][1] * off[p];
        }
        pt->ylo = ylo[p];
        pt->yhi = yhi[p];
    }
}

static void rotation(double ax, double ay, double az, double r[3][3])
{
    double cx = cos(ax), sx = sin(ax), cy = cos(ay), sy = sin(ay), cz = cos(az),
           sz = sin(az);
    /* Rz * Ry * Rx */
    double m[3][3] = {{cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx},
                      {sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx},
                      {-sy, cy * sx, cy * cx}};
    memcpy(r, m, sizeof m);
}

static const rd_roi full_roi = {0, 0, 320, 240};

/* ---------------------------------------------------------------------- */
/* Exact depth and silhouettes                                            */
/* ---------------------------------------------------------------------- */

static void test_sphere_depth_is_exact_ray_intersection(void **state)
{
    hm_geometry g = {0};
    add_sphere(&g, 12.5, -8.25, 450, 35);
    ht_camera cam = default_camera();
    expect_exact(*state, &cam, &full_roi, &g, 1400);
}

static void test_sphere_silhouette_lands_where_pinhole_says_with_offset_roi(void **state)
{
    hm_geometry g = {0};
    /* near the ROI's corner, partly cut by it */
    add_sphere(&g, -90, -64, 380, 22);
    ht_camera cam = off_centre_camera();
    rd_roi roi = {97, 41, 130, 110};
    expect_exact(*state, &cam, &roi, &g, 500);
    /* the covered box must be where the projection puts it: the centre's
     * column +- the projected radius, by direct pixel search */
    rd_layout l;
    float *out = render(*state, &cam, &roi, &g, 1, &l);
    int umin = 1 << 30, umax = -1, vmin = 1 << 30, vmax = -1;
    for (int y = 0; y < roi.h; y++)
        for (int x = 0; x < roi.w; x++)
            if (tile_px(out, &l, &roi, 0, x, y) != 0.0f) {
                int u = roi.u0 + x, v = roi.v0 + y;
                umin = u < umin ? u : umin;
                umax = u > umax ? u : umax;
                vmin = v < vmin ? v : vmin;
                vmax = v > vmax ? v : vmax;
            }
    /* The leftmost and topmost outline tangents of a sphere seen by a
     * pinhole: u = cx + fx * tan(atan2(X, Z) -/+ asin(r / sqrt(X^2 + Z^2))). */
    const hm_sphere *s = &g.spheres[0];
    double hx = sqrt(s->c[0] * s->c[0] + s->c[2] * s->c[2]);
    double hy = sqrt(s->c[1] * s->c[1] + s->c[2] * s->c[2]);
    double ul = cam.cx + cam.fx * tan(atan2(s->c[0], s->c[2]) - asin(s->r / hx));
    double ur = cam.cx + cam.fx * tan(atan2(s->c[0], s->c[2]) + asin(s->r / hx));
    double vt = cam.cy + cam.fy * tan(atan2(s->c[1], s->c[2]) - asin(s->r / hy));
    double vb = cam.cy + cam.fy * tan(atan2(s->c[1], s->c[2]) + asin(s->r / hy));
    print_message("u %d..%d (pinhole %.3f..%.3f), v %d..%d (pinhole %.3f..%.3f)\n", umin,
                  umax, ul, ur, vmin, vmax, vt, vb);
    int eu = (int)ceil(ul), eu2 = (int)floor(ur), ev = (int)ceil(vt), ev2 = (int)floor(vb);
    assert_int_equal(eu < roi.u0 ? roi.u0 : eu, umin);
    assert_int_equal(eu2, umax);
    assert_int_equal(ev < roi.v0 ? roi.v0 : ev, vmin);
    assert_int_equal(ev2, vmax);
    ht_aligned_free(out);
}

static void test_cone_depth_is_exact_ray_intersection(void **state)
{
    hm_geometry g = {0};
    const double a[3] = {-30, 20, 480}, b[3] = {25, -15, 520};
    add_cone(&g, a, 12, b, 7);
    ht_camera cam = off_centre_camera();
    expect_exact(*state, &cam, &full_roi, &g, 450);
}

static void test_cone_seen_along_its_axis_shows_its_inside(void **state)
{
    /* open at both ends: through the wide end the ray sees the inner side */
    hm_geometry g = {0};
    const double a[3] = {5, 3, 400}, b[3] = {12, 8, 470};
    add_cone(&g, a, 18, b, 6);
    ht_camera cam = default_camera();
    expect_exact(*state, &cam, &full_roi, &g, 420);
}

static void test_cone_reaching_behind_the_camera_renders_its_visible_part(void **state)
{
    /* part of the cone is behind the image plane (z < 0): its outline cannot
     * be projected, so the renderer falls back to the whole tile */
    hm_geometry g = {0};
    const double a[3] = {-40, 30, -60}, b[3] = {30, 30, 150};
    add_cone(&g, a, 8, b, 10);
    add_sphere(&g, 30, 30, 150, 10);
    ht_camera cam = default_camera();
    expect_exact(*state, &cam, &full_roi, &g, 2000);
}

static void test_palm_patches_depth_is_exact_ray_intersection(void **state)
{
    hm_geometry g = {0};
    double rot[3][3], centre[3] = {-10, 15, 430};
    rotation(0.5, -0.3, 0.4, rot);
    add_palm(&g, centre, rot, 42, 48, 14, 0.55, 22);
    ht_camera cam = off_centre_camera();
    expect_exact(*state, &cam, &full_roi, &g, 2400);
}

static void test_truncated_ellipsoid_alone_is_exact(void **state)
{
    /* only the middle patch: the cut ends are open */
    hm_geometry g = {0};
    double rot[3][3], centre[3] = {20, -5, 400};
    rotation(1.1, 0.2, -0.6, rot);
    add_palm(&g, centre, rot, 40, 50, 15, 0.6, 20);
    g.n_patches = 1;
    ht_camera cam = default_camera();
    expect_exact(*state, &cam, &full_roi, &g, 1400);
}

static void test_nearest_surface_wins_where_primitives_overlap(void **state)
{
    hm_geometry g = {0};
    add_sphere(&g, 0, 0, 500, 40);
    add_sphere(&g, 20, 10, 460, 25);  /* in front of the first */
    add_sphere(&g, -30, -10, 560, 30); /* behind, partly */
    const double a[3] = {-60, 30, 470}, b[3] = {60, 20, 520};
    add_cone(&g, a, 10, b, 14);        /* through the spheres */
    double rot[3][3], centre[3] = {10, -35, 490};
    rotation(0.2, 0.1, 0.0, rot);
    add_palm(&g, centre, rot, 30, 25, 12, 0.5, 12);
    ht_camera cam = default_camera();
    expect_exact(*state, &cam, &full_roi, &g, 2600);
}

/* ---------------------------------------------------------------------- */
/* Batches and crops                                                      */
/* ---------------------------------------------------------------------- */

static void make_batch(hm_geometry *g, size_t n)
{
    memset(g, 0, n * sizeof *g);
    for (size_t i = 0; i < n; i++) {
        double f = (double)i;
        /* wander over and across the ROI's edges, so tiles must cut */
        add_sphere(&g[i], -40 + 13 * f, -30 + 7 * f, 420 + 9 * f, 18 + f);
        const double a[3] = {-50 + 4 * f, 10 - 3 * f, 450}, b[3] = {30, -20 + 5 * f, 480};
        add_cone(&g[i], a, 9, b, 6 + 0.5 * f);
        if (i % 2 == 0) {
            double rot[3][3], centre[3] = {10 - 6 * f, 20, 440 + 4 * f};
            rotation(0.3 * f, 0.2, -0.1 * f, rot);
            add_palm(&g[i], centre, rot, 35, 40, 12, 0.5, 15);
        }
    }
}

/* Fails unless every tile k of `batch` (n tiles, layout lb) equals g[k]
 * rendered alone, bit for bit; returns the covered pixels. */
static size_t tiles_equal_single_renders(rd_renderer *r, const ht_camera *cam,
                                         const rd_roi *roi, const hm_geometry *g, size_t n,
                                         const float *batch, const rd_layout *lb)
{
    size_t covered = 0;
    for (size_t k = 0; k < n; k++) {
        rd_layout l1;
        float *one = render(r, cam, roi, &g[k], 1, &l1);
        for (int y = 0; y < roi->h; y++)
            for (int x = 0; x < roi->w; x++) {
                float a = tile_px(batch, lb, roi, k, x, y);
                float b = tile_px(one, &l1, roi, 0, x, y);
                if (memcmp(&a, &b, sizeof a) != 0)
                    fail_msg("%zu poses, tile %zu pixel (%d, %d): batch %.9g, alone %.9g", n,
                             k, x, y, (double)a, (double)b);
                covered += b != 0.0f;
            }
        ht_aligned_free(one);
    }
    return covered;
}

static void test_batch_tiles_equal_single_renders_bit_for_bit(void **state)
{
    enum { N = 11 };
    hm_geometry g[N];
    make_batch(g, N);
    ht_camera cam = off_centre_camera();
    rd_roi roi = {70, 35, 150, 130};
    rd_layout lb;
    float *batch = render(*state, &cam, &roi, g, N, &lb);
    assert_true(lb.rows > 1); /* the grid wraps: rows and columns both tested */
    assert_true(tiles_equal_single_renders(*state, &cam, &roi, g, N, batch, &lb) > N * 500);
    /* tiles past n in the last row are cleared */
    for (size_t k = N; k < (size_t)(lb.cols * lb.rows); k++)
        for (int y = 0; y < roi.h; y++)
            for (int x = 0; x < roi.w; x++)
                assert_true(tile_px(batch, &lb, &roi, k, x, y) == 0.0f);
    ht_aligned_free(batch);
}

/* A batch like the initialisation's finger sweep: one pose with its index
 * finger's angles changed tile by tile, so that the palm and the other
 * fingers are the same in every tile (the OpenCL backend draws what every
 * pose shares once, into a base tile the others start from), one tile
 * with its little finger bent too; then with one more tile whose palm
 * moved by 0.5 mm, so that no primitive is shared. Every tile equals the
 * pose rendered alone, bit for bit, on every backend. */
static void test_batch_sharing_primitives_equals_single_renders_bit_for_bit(void **state)
{
    enum { N = 13 };
    ht_hand_shape shape;
    ht_hand_shape_default(&shape);
    hm_geometry g[N];
    for (size_t k = 0; k < N; k++) {
        ht_pose p;
        ht_pose_default(&p);
        p.p[HT_PALM_RX] = 0.3;
        const int q = HT_FINGER_PARAM(HT_INDEX);
        p.p[q + 0] = 0.1 * (double)k;
        p.p[q + 1] = 0.02 * (double)(k % 3) - 0.02;
        p.p[q + 2] = 0.12 * (double)k;
        if (k == 7)
            p.p[HT_FINGER_PARAM(HT_LITTLE) + 2] = 0.9;
        if (k == 11)
            p.p[HT_PALM_TX] += 0.5;
        assert_int_equal(HT_OK, hm_geometry_of(&shape, &p, &g[k]));
    }
    for (int pass = 0; pass < 2; pass++) { /* the first nine, then all thirteen */
        const size_t n = pass ? N : 9;
        ht_camera cam = default_camera();
        rd_roi roi;
        rd_roi_covering(&cam, g, n, &roi);
        rd_layout lb;
        float *batch = render(*state, &cam, &roi, g, n, &lb);
        assert_true(tiles_equal_single_renders(*state, &cam, &roi, g, n, batch, &lb) >
                    (size_t)n * 2000);
        ht_aligned_free(batch);
    }
}

static void test_roi_crop_of_full_frame_equals_cropped_render(void **state)
{
    enum { N = 3 };
    hm_geometry g[N];
    make_batch(g, N);
    ht_camera cam = off_centre_camera();
    for (size_t k = 0; k < N; k++) {
        /* a fixed crop, and the pose's covering region cut to half its
         * width and height, so that its right and bottom edges cross the
         * hand (primitives clamped to the crop's last column and row) */
        rd_roi rois[2] = {{101, 57, 121, 139}, {0, 0, 0, 0}};
        rd_roi_covering(&cam, &g[k], 1, &rois[1]);
        rois[1].w /= 2;
        rois[1].h /= 2;
        rd_layout lf;
        float *full = render(*state, &cam, &full_roi, &g[k], 1, &lf);
        int hand_at_edge = 0;
        for (int ri = 0; ri < 2; ri++) {
            const rd_roi roi = rois[ri];
            rd_layout lc;
            float *crop = render(*state, &cam, &roi, &g[k], 1, &lc);
            for (int y = 0; y < roi.h; y++)
                for (int x = 0; x < roi.w; x++) {
                    float a = tile_px(full, &lf, &full_roi, 0, roi.u0 + x, roi.v0 + y);
                    float b = tile_px(crop, &lc, &roi, 0, x, y);
                    if (memcmp(&a, &b, sizeof a) != 0)
                        fail_msg("pose %zu, crop %d, pixel (%d, %d): full frame %.9g, "
                                 "crop %.9g", k, ri, roi.u0 + x, roi.v0 + y, (double)a,
                                 (double)b);
                    hand_at_edge += ri == 1 && x == roi.w - 1 && b > 0;
                }
            ht_aligned_free(crop);
        }
        assert_true(hand_at_edge > 0); /* the cut crop's last column shows the hand */
        ht_aligned_free(full);
    }
}

static void test_every_tile_of_a_batch_matches_the_oracle(void **state)
{
    enum { N = 6 };
    hm_geometry g[N];
    make_batch(g, N);
    ht_camera cam = default_camera();
    rd_roi roi = {60, 30, 170, 150};
    rd_layout l;
    float *out = render(*state, &cam, &roi, g, N, &l);
    for (size_t k = 0; k < N; k++) {
        cmp_stats st = compare_tile(out, &l, &cam, &roi, k, &g[k]);
        assert_true(st.covered > 500);
        assert_int_equal(0, st.coverage_mismatch);
        assert_true(st.max_rel_err <= DEPTH_REL_TOL);
    }
    ht_aligned_free(out);
}

/* ---------------------------------------------------------------------- */
/* Real hand geometry                                                     */
/* ---------------------------------------------------------------------- */

static void check_hand(rd_renderer *r, const ht_pose *pose)
{
    ht_hand_shape shape;
    hm_geometry g;
    ht_hand_shape_default(&shape);
    assert_int_equal(HT_OK, hm_geometry_of(&shape, pose, &g));
    ht_camera cam = default_camera();
    rd_layout l;
    float *out = render(r, &cam, &full_roi, &g, 1, &l);

    /* every pixel against the oracle: the silhouette is the pinhole's */
    cmp_stats st = compare_tile(out, &l, &cam, &full_roi, 0, &g);
    print_message("hand: covered %d, ambiguous %d, mismatches %d, max rel err %.3g\n",
                  st.covered, st.ambiguous, st.coverage_mismatch, st.max_rel_err);
    assert_true(st.covered > 2000);
    assert_int_equal(0, st.coverage_mismatch);
    assert_true(st.max_rel_err <= DEPTH_REL_TOL);

    /* the covered pixels and depths lie inside the projection of the
     * geometry's bounding box */
    double lo[3], hi[3];
    hm_geometry_bounds(&g, lo, hi);
    assert_true(lo[2] > 0);
    double ulo = INFINITY, uhi = -INFINITY, vlo = INFINITY, vhi = -INFINITY;
    for (int c = 0; c < 8; c++) {
        double X = (c & 1) ? hi[0] : lo[0], Y = (c & 2) ? hi[1] : lo[1],
               Z = (c & 4) ? hi[2] : lo[2];
        double u = cam.cx + cam.fx * X / Z, v = cam.cy + cam.fy * Y / Z;
        ulo = fmin(ulo, u);
        uhi = fmax(uhi, u);
        vlo = fmin(vlo, v);
        vhi = fmax(vhi, v);
    }
    for (int v = 0; v < cam.height; v++)
        for (int u = 0; u < cam.width; u++) {
            float z = tile_px(out, &l, &full_roi, 0, u, v);
            if (z == 0.0f)
                continue;
            assert_true(u >= ulo && u <= uhi && v >= vlo && v <= vhi);
            assert_true(z >= lo[2] && z <= hi[2]);
        }
    ht_aligned_free(out);
}

/* rd_roi_covering(): every covered pixel of each pose lies in the region,
 * and rendering the batch over it gives the full frame's pixels bit for
 * bit; the region is not the whole image. */
static void test_covering_roi_holds_every_covered_pixel(void **state)
{
    enum { N = 5 };
    ht_hand_shape shape;
    ht_hand_shape_default(&shape);
    hm_geometry g[N];
    for (int k = 0; k < N; k++) {
        ht_pose pose;
        ht_pose_default(&pose);
        pose.p[HT_PALM_TX] = -40 + 20 * k;
        pose.p[HT_PALM_TY] = 15 - 7 * k;
        pose.p[HT_PALM_TZ] = 450 + 30 * k;
        pose.p[HT_PALM_RX] = 0.3 - 0.15 * k;
        pose.p[HT_PALM_RY] = 0.5 * (k - 2);
        pose.p[HT_INDEX_PIP_FLEX] = 0.3 * k;
        assert_int_equal(HT_OK, hm_geometry_of(&shape, &pose, &g[k]));
    }
    ht_camera cam = off_centre_camera();
    rd_roi cover;
    rd_roi_covering(&cam, g, N, &cover);
    assert_true(cover.u0 >= 0 && cover.v0 >= 0 && cover.w > 0 && cover.h > 0);
    assert_true(cover.u0 + cover.w <= cam.width && cover.v0 + cover.h <= cam.height);
    assert_true((long)cover.w * cover.h < (long)cam.width * cam.height);
    rd_layout lc;
    float *batch = render(*state, &cam, &cover, g, N, &lc);
    long covered = 0;
    for (size_t k = 0; k < N; k++) {
        rd_roi own;
        rd_roi_covering(&cam, &g[k], 1, &own);
        rd_layout lf;
        float *full = render(*state, &cam, &full_roi, &g[k], 1, &lf);
        for (int v = 0; v < cam.height; v++)
            for (int u = 0; u < cam.width; u++) {
                const float a = tile_px(full, &lf, &full_roi, 0, u, v);
                const int in_cover = u >= cover.u0 && u < cover.u0 + cover.w &&
                                     v >= cover.v0 && v < cover.v0 + cover.h;
                const int in_own = u >= own.u0 && u < own.u0 + own.w && v >= own.v0 &&
                                   v < own.v0 + own.h;
                if (a != 0.0f && (!in_cover || !in_own))
                    fail_msg("pose %zu covers pixel (%d, %d) outside its region", k, u, v);
                covered += a != 0.0f;
                if (!in_cover)
                    continue;
                const float b = tile_px(batch, &lc, &cover, k, u - cover.u0, v - cover.v0);
                if (memcmp(&a, &b, sizeof a) != 0)
                    fail_msg("pose %zu pixel (%d, %d): full frame %.9g, region %.9g", k, u, v,
                             (double)a, (double)b);
            }
        ht_aligned_free(full);
    }
    assert_true(covered > N * 2000);
    ht_aligned_free(batch);
}

/* The edge cases: geometry behind the camera or beside the image gets a
 * 1x1 region where nothing renders; geometry reaching the camera plane gets
 * the whole image. */
static void test_covering_roi_edge_cases(void **state)
{
    ht_hand_shape shape;
    ht_hand_shape_default(&shape);
    ht_camera cam = default_camera();
    ht_pose pose;
    ht_pose_default(&pose);
    hm_geometry g;
    rd_roi r;

    pose.p[HT_PALM_TZ] = -600; /* behind */
    assert_int_equal(HT_OK, hm_geometry_of(&shape, &pose, &g));
    rd_roi_covering(&cam, &g, 1, &r);
    assert_true(r.w == 1 && r.h == 1);

    pose.p[HT_PALM_TZ] = 500;
    pose.p[HT_PALM_TX] = 2000; /* far right of the image */
    assert_int_equal(HT_OK, hm_geometry_of(&shape, &pose, &g));
    rd_roi_covering(&cam, &g, 1, &r);
    assert_true(r.w == 1 && r.h == 1 && r.u0 == cam.width - 1);
    rd_layout l;
    float *out = render(*state, &cam, &r, &g, 1, &l);
    assert_true(out[0] == 0.0f);
    ht_aligned_free(out);

    pose.p[HT_PALM_TX] = 0;
    pose.p[HT_PALM_TZ] = 20; /* reaches through the camera plane */
    assert_int_equal(HT_OK, hm_geometry_of(&shape, &pose, &g));
    rd_roi_covering(&cam, &g, 1, &r);
    assert_true(r.u0 == 0 && r.v0 == 0 && r.w == cam.width && r.h == cam.height);
}

static void test_hand_pose_renders_pinhole_silhouette_inside_bounds(void **state)
{
    ht_pose pose;
    ht_pose_default(&pose);
    check_hand(*state, &pose);
    /* turned and curled: fingers in front of the palm, nearest must win */
    pose.p[HT_PALM_TX] = -25;
    pose.p[HT_PALM_TY] = 10;
    pose.p[HT_PALM_TZ] = 520;
    pose.p[HT_PALM_RX] = 0.4;
    pose.p[HT_PALM_RY] = -0.6;
    pose.p[HT_PALM_RZ] = 0.3;
    for (int f = 1; f < HT_NUM_FINGERS; f++) {
        pose.p[HT_INDEX_MCP_FLEX + 4 * (f - 1)] = 0.3 * f;
        pose.p[HT_INDEX_PIP_FLEX + 4 * (f - 1)] = 0.9;
        pose.p[HT_INDEX_DIP_FLEX + 4 * (f - 1)] = 0.5;
    }
    pose.p[HT_THUMB_MCP_FLEX] = 0.4;
    check_hand(*state, &pose);
}

/* ---------------------------------------------------------------------- */
/* Threads                                                                */
/* ---------------------------------------------------------------------- */

typedef struct thread_job {
    rd_renderer *r;
    const hm_geometry *g;
    size_t n;
    const float *expect;
    size_t floats;
    int failures;
} thread_job;

static void *thread_main(void *arg)
{
    thread_job *job = arg;
    ht_camera cam = default_camera();
    rd_roi roi = {80, 40, 140, 150};
    float *out = ht_aligned_alloc(128, job->floats * sizeof(float));
    if (!out) {
        job->failures = -1;
        return NULL;
    }
    for (int it = 0; it < 20; it++) {
        if (rd_render(job->r, &cam, &roi, job->g, job->n, out, NULL, 0) != HT_OK ||
            memcmp(out, job->expect, job->floats * sizeof(float)) != 0)
            job->failures++;
    }
    ht_aligned_free(out);
    return NULL;
}

static void test_two_renderers_render_in_parallel_threads(void **state)
{
    (void)state;
    enum { N = 8 };
    hm_geometry g[2][N];
    make_batch(g[0], N);
    make_batch(g[1], N);
    for (size_t i = 0; i < N; i++)
        g[1][i].n_patches = 0; /* a different batch */
    ht_camera cam = default_camera();
    rd_roi roi = {80, 40, 140, 150};
    thread_job job[2];
    float *expect[2];
    rd_renderer *r[2];
    pthread_t th[2];
    for (int t = 0; t < 2; t++) {
        rd_layout l;
        assert_int_equal(HT_OK, rd_create(g_backend, 1200, 600, &r[t], NULL, 0));
        expect[t] = render(r[t], &cam, &roi, g[t], N, &l);
        job[t] = (thread_job){r[t], g[t], N, expect[t], l.floats, 0};
    }
    for (int t = 0; t < 2; t++)
        assert_int_equal(0, pthread_create(&th[t], NULL, thread_main, &job[t]));
    for (int t = 0; t < 2; t++) {
        pthread_join(th[t], NULL);
        assert_int_equal(0, job[t].failures);
        rd_destroy(r[t]);
        ht_aligned_free(expect[t]);
    }
}

/* ---------------------------------------------------------------------- */
/* Layout and misuse                                                      */
/* ---------------------------------------------------------------------- */

static void test_layout_uses_fewest_rows_and_fits_the_framebuffer(void **state)
{
    rd_layout l;
    rd_roi roi = {0, 0, 120, 140};
    char err[256] = "";
    /* FB 1024x1024: at most 8 columns and 7 rows of 120x140 */
    assert_int_equal(HT_OK, rd_layout_for(*state, &roi, 56, &l, err, sizeof err));
    assert_int_equal(8, l.cols);
    assert_int_equal(7, l.rows);
    assert_int_equal(960, l.pitch);
    assert_int_equal((size_t)960 * 7 * 140, l.floats);
    assert_int_equal(HT_OK, rd_layout_for(*state, &roi, 10, &l, err, sizeof err));
    assert_int_equal(5, l.cols); /* 2 rows of 5, not 8 + 2 */
    assert_int_equal(2, l.rows);
    assert_int_equal(HT_OK, rd_layout_for(*state, &roi, 1, &l, err, sizeof err));
    assert_int_equal(1, l.cols);
    assert_int_equal(1, l.rows);
    assert_int_equal((size_t)120 * 140, l.floats);
    assert_int_equal(HT_ERR_SIZE, rd_layout_for(*state, &roi, 57, &l, err, sizeof err));
    assert_non_null(strstr(err, "57 tiles of 120x140 do not fit the 1024x1024"));
    assert_int_equal(56, rd_max_tiles(*state, &roi)); /* the most rd_layout_for takes */
    rd_roi wide = {0, 0, 1025, 10};
    assert_int_equal(HT_ERR_SIZE, rd_layout_for(*state, &wide, 1, &l, err, sizeof err));
    assert_int_equal(0, rd_max_tiles(*state, &wide));
    rd_roi empty = {0, 0, 0, 10};
    assert_int_equal(0, rd_max_tiles(*state, &empty));
    assert_int_equal(HT_ERR_INVALID_ARG,
                     rd_layout_for(*state, &empty, 1, &l, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_layout_for(*state, &roi, 0, &l, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_layout_for(NULL, &roi, 1, &l, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_layout_for(*state, NULL, 1, &l, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG,
                     rd_layout_for(*state, &roi, 1, NULL, err, sizeof err));
    assert_non_null(strstr(err, "layout is NULL"));
}

static void test_render_rejects_misuse_with_exact_statuses(void **state)
{
    rd_renderer *r = *state;
    hm_geometry g[2] = {{0}};
    add_sphere(&g[0], 0, 0, 400, 20);
    g[1] = g[0];
    ht_camera cam = default_camera();
    rd_roi roi = {10, 20, 100, 100};
    float *out = ht_aligned_alloc(128, (size_t)FB_W * FB_H * sizeof(float));
    char err[256] = "";
    assert_non_null(out);

    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(NULL, &cam, &roi, g, 1, out, err, sizeof err));
    assert_non_null(strstr(err, "renderer is NULL"));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, NULL, &roi, g, 1, out, err, sizeof err));
    assert_non_null(strstr(err, "camera is NULL"));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &cam, NULL, g, 1, out, err, sizeof err));
    assert_non_null(strstr(err, "roi is NULL"));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &cam, &roi, NULL, 1, out, err, sizeof err));
    assert_non_null(strstr(err, "geometry is NULL"));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &cam, &roi, g, 1, NULL, err, sizeof err));
    assert_non_null(strstr(err, "output is NULL"));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &cam, &roi, g, 0, out, err, sizeof err));
    assert_non_null(strstr(err, "batch of 0 poses"));
    /* works without an error buffer too */
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &cam, &roi, g, 0, out, NULL, 0));

    ht_camera bad = cam;
    bad.fx = NAN;
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &bad, &roi, g, 1, out, err, sizeof err));
    assert_non_null(strstr(err, "focal"));

    const rd_roi outside[] = {{-1, 0, 10, 10}, {0, -1, 10, 10}, {311, 0, 10, 10},
                              {0, 231, 10, 10}, {0, 0, 321, 10}, {0, 0, 10, 0}};
    for (size_t i = 0; i < sizeof outside / sizeof outside[0]; i++) {
        assert_int_equal(HT_ERR_INVALID_ARG,
                         rd_render(r, &cam, &outside[i], g, 1, out, err, sizeof err));
        assert_non_null(strstr(err, "is not inside the 320x240 camera image"));
    }
    rd_roi edge = {310, 230, 10, 10}; /* touching the far corner is fine */
    assert_int_equal(HT_OK, rd_render(r, &cam, &edge, g, 1, out, err, sizeof err));

    /* 11 x 11 tiles of 100x100 do not fit 1024x1024 (10 x 10 do) */
    hm_geometry *many = calloc(101, sizeof *many);
    assert_non_null(many);
    assert_int_equal(HT_OK, rd_render(r, &cam, &roi, many, 100, out, err, sizeof err));
    assert_int_equal(HT_ERR_SIZE, rd_render(r, &cam, &roi, many, 101, out, err, sizeof err));
    assert_non_null(strstr(err, "do not fit"));
    free(many);

    g[1].n_spheres = HM_MAX_SPHERES + 1;
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &cam, &roi, g, 2, out, err, sizeof err));
    assert_non_null(strstr(err, "geometry 1 has 25 spheres"));
    g[1] = g[0];
    g[1].n_cones = -1;
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &cam, &roi, g, 2, out, err, sizeof err));
    g[1] = g[0];
    g[1].n_patches = HM_MAX_PATCHES + 1;
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &cam, &roi, g, 2, out, err, sizeof err));
    g[1] = g[0];
    g[1].spheres[0].r = INFINITY;
    assert_int_equal(HT_ERR_INVALID_ARG, rd_render(r, &cam, &roi, g, 2, out, err, sizeof err));
    assert_non_null(strstr(err, "geometry 1 sphere 0"));
    ht_aligned_free(out);
}

static void test_degenerate_primitives_draw_nothing(void **state)
{
    hm_geometry g = {0};
    add_sphere(&g, 0, 0, 400, 0);
    const double a[3] = {0, 0, 400};
    add_cone(&g, a, 10, a, 10);  /* zero length */
    const double b[3] = {20, 0, 400};
    add_cone(&g, a, 0, b, 0);    /* zero radii */
    hm_patch *p = &g.patches[g.n_patches++];
    memset(p, 0, sizeof *p);     /* flat map */
    p->m[2][3] = 400;
    p->ylo = -1;
    p->yhi = 1;
    ht_camera cam = default_camera();
    rd_layout l;
    float *out = render(*state, &cam, &full_roi, &g, 1, &l);
    for (size_t i = 0; i < l.floats; i++)
        assert_true(out[i] == 0.0f);
    ht_aligned_free(out);
}

static void test_create_rejects_bad_arguments(void **state)
{
    (void)state;
    rd_renderer *r = (rd_renderer *)&r;
    char err[256] = "";
    assert_int_equal(HT_ERR_INVALID_ARG, rd_create("vulkan", 64, 64, &r, err, sizeof err));
    assert_null(r);
    assert_non_null(strstr(err, "unknown renderer backend 'vulkan'"));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_create(NULL, 0, 64, &r, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_create(NULL, 64, -3, &r, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_create(NULL, 64, 64, NULL, err, sizeof err));
    for (int i = 0; i < g_n_gl; i++) {
        assert_int_equal(HT_ERR_SIZE, rd_create(g_gl[i], 1 << 20, 64, &r, err, sizeof err));
        assert_non_null(strstr(err, "over the OpenGL limits"));
        assert_null(r);
        assert_int_equal(HT_OK, rd_create(g_gl[i], 64, 32, &r, err, sizeof err));
        assert_string_equal(g_gl[i], rd_backend_name(r));
        int w = 0, h = 0;
        rd_framebuffer_size(r, &w, &h);
        assert_int_equal(64, w);
        assert_int_equal(32, h);
        rd_destroy(r);
    }
    /* NULL: OSMesa when built, else EGL */
    assert_int_equal(HT_OK, rd_create(NULL, 64, 32, &r, err, sizeof err));
    assert_string_equal(rd_backend_built("osmesa") ? "osmesa" : "egl", rd_backend_name(r));
    rd_destroy(r);
    rd_destroy(NULL);
    assert_int_equal(1, rd_backend_built("opencl"));
    assert_int_equal(0, rd_backend_built("vulkan"));
    assert_int_equal(0, rd_backend_built(NULL));
}

/* A known backend that this build lacks: HT_ERR_UNSUPPORTED, naming what the
 * build was without; one that is built opens. */
static void test_backend_not_built_is_unsupported(void **state)
{
    (void)state;
    static const struct {
        const char *name, *without;
    } gl[] = {{"osmesa", "built without OSMesa"}, {"egl", "built without EGL"}};
    for (size_t i = 0; i < 2; i++) {
        rd_renderer *r = (rd_renderer *)&r;
        char err[256] = "";
        const ht_status s = rd_create(gl[i].name, 64, 32, &r, err, sizeof err);
        if (rd_backend_built(gl[i].name)) {
            assert_int_equal(HT_OK, s);
            rd_destroy(r);
            continue;
        }
        print_message("this build has no %s renderer: %s\n", gl[i].name, err);
        assert_int_equal(HT_ERR_UNSUPPORTED, s);
        assert_null(r);
        assert_non_null(strstr(err, gl[i].without));
    }
}

/* ---------------------------------------------------------------------- */
/* The two backends agree                                                 */
/* ---------------------------------------------------------------------- */

/* n random hand poses (tz 450..750 mm, +-1 rad, 0..1.6 rad flexion), the
 * same every run. */
static void random_hand_batch(hm_geometry *g, size_t n, uint64_t seed)
{
    ht_hand_shape shape;
    ht_hand_shape_default(&shape);
    for (size_t k = 0; k < n; k++) {
        ht_pose p;
        ht_pose_default(&p);
        for (int i = 0; i < HT_POSE_DOF; i++) {
            seed = seed * 6364136223846793005ull + 1442695040888963407ull;
            const double u = (double)(seed >> 11) / 9007199254740992.0 - 0.5; /* [-.5, .5) */
            if (i < 3)
                p.p[i] += (i == 2 ? 300 : 120) * u;  /* tz 450..750 mm */
            else if (i < 6)
                p.p[i] += 2.0 * u;                   /* +-1 rad */
            else
                p.p[i] = 0.8 + 1.6 * u;              /* 0..1.6 rad flexion */
        }
        assert_int_equal(HT_OK, hm_geometry_of(&shape, &p, &g[k]));
    }
}

/* Random hand poses in a batch, rendered by OSMesa and by the OpenCL ray
 * caster: per pose the silhouette IoU and, on interior pixels (the pixel
 * and its 4 neighbours covered in both), the depth difference. Issue 15's
 * agreement targets were IoU >= 0.99 and 0.5 mm; measured: IoU 1.00000 and
 * at most 0.0002-0.0004 mm (float arithmetic in another order). Bounds:
 * IoU >= 0.999 (a dozen pixels of the 12 hands) and 0.002 mm. */
static void test_opencl_backend_agrees_with_osmesa_on_hand_poses(void **state)
{
    (void)state;
    enum { N = 24 };
    rd_renderer *r[2] = {NULL, NULL};
    char err[512] = "";
    /* the default GL backend: OSMesa when built, else EGL (the same bits,
     * test_egl_depth_is_bit_identical_to_osmesa) */
    assert_int_equal(HT_OK, rd_create(g_gl[0], FB_W, FB_H, &r[0], err, sizeof err));
    ht_status s = rd_create("opencl", FB_W, FB_H, &r[1], err, sizeof err);
    if (s != HT_OK)
        print_error("rd_create(opencl): %s\n", err);
    assert_int_equal(HT_OK, s);
    assert_string_equal("opencl", rd_backend_name(r[1]));
    hm_geometry g[N];
    random_hand_batch(g, N, 12345);
    ht_camera cam = default_camera();
    rd_roi roi;
    rd_roi_covering(&cam, g, N, &roi);
    size_t n = rd_max_tiles(r[0], &roi); /* as many as the framebuffer holds */
    n = n < N ? n : N;
    assert_true(n >= 8);
    rd_layout l[2];
    float *out[2];
    for (int b = 0; b < 2; b++)
        out[b] = render(r[b], &cam, &roi, g, n, &l[b]);
    assert_int_equal(l[0].floats, l[1].floats);
    double worst_iou = 1, worst_dz = 0;
    for (size_t k = 0; k < n; k++) {
        size_t both = 0, either = 0;
        for (int y = 0; y < roi.h; y++)
            for (int x = 0; x < roi.w; x++) {
                const float a = tile_px(out[0], &l[0], &roi, k, x, y);
                const float c = tile_px(out[1], &l[1], &roi, k, x, y);
                both += a > 0 && c > 0;
                either += a > 0 || c > 0;
                if (x == 0 || y == 0 || x == roi.w - 1 || y == roi.h - 1 || !(a > 0 && c > 0))
                    continue;
                int interior = 1;
                const int nb[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
                for (int j = 0; j < 4; j++)
                    for (int bb = 0; bb < 2; bb++)
                        interior &= tile_px(out[bb], &l[bb], &roi, k, x + nb[j][0],
                                            y + nb[j][1]) > 0;
                if (interior)
                    worst_dz = fmax(worst_dz, fabs((double)a - (double)c));
            }
        assert_true(either > 500);
        worst_iou = fmin(worst_iou, (double)both / (double)either);
    }
    print_message("opencl vs osmesa over %zu hand poses (ROI %dx%d): worst silhouette IoU "
                  "%.5f, worst interior depth difference %.3g mm\n", n, roi.w, roi.h, worst_iou,
                  worst_dz);
    assert_true(worst_iou >= 0.999);
    assert_true(worst_dz <= 0.002);
    for (int b = 0; b < 2; b++) {
        ht_aligned_free(out[b]);
        rd_destroy(r[b]);
    }
}

/* ---------------------------------------------------------------------- */
/* EGL and OSMesa: the same shaders on the same Mesa                      */
/* ---------------------------------------------------------------------- */

/* The same batches through OSMesa and EGL give the same float bits (one
 * shared GL half, render_gl.c, on llvmpipe both ways): a random hand batch
 * on the whole image, the primitives' batch of make_batch() in an offset
 * ROI, and a hand in the off-centre camera. Rendered in turn, twice, so
 * that switching between the two contexts on one thread is covered too. */
static void test_egl_depth_is_bit_identical_to_osmesa(void **state)
{
    (void)state;
    if (!rd_backend_built("osmesa") || !rd_backend_built("egl")) {
        print_message("this build lacks %s: nothing to compare EGL with\n",
                      rd_backend_built("egl") ? "OSMesa" : "EGL");
        skip();
    }
    enum { N = 24 };
    rd_renderer *r[2] = {NULL, NULL};
    char err[512] = "";
    assert_int_equal(HT_OK, rd_create("osmesa", FB_W, FB_H, &r[0], err, sizeof err));
    ht_status s = rd_create("egl", FB_W, FB_H, &r[1], err, sizeof err);
    if (s != HT_OK)
        print_error("rd_create(egl): %s\n", err);
    assert_int_equal(HT_OK, s);
    hm_geometry hands[N], prims[N];
    random_hand_batch(hands, N, 12345);
    make_batch(prims, N);
    const ht_camera cams[3] = {default_camera(), default_camera(), off_centre_camera()};
    rd_roi rois[3] = {{0}, {80, 40, 140, 150}, {0}};
    const hm_geometry *batch[3] = {hands, prims, hands + 3};
    size_t n[3] = {N, N, 1};
    rd_roi_covering(&cams[0], hands, N, &rois[0]);
    rd_roi_covering(&cams[2], hands + 3, 1, &rois[2]);
    size_t covered_all = 0;
    for (int c = 0; c < 3; c++) {
        const size_t most = rd_max_tiles(r[0], &rois[c]);
        n[c] = n[c] < most ? n[c] : most;
        float *out[2][2];
        rd_layout l[2][2];
        for (int rep = 0; rep < 2; rep++)
            for (int b = 0; b < 2; b++)
                out[rep][b] = render(r[b], &cams[c], &rois[c], batch[c], n[c], &l[rep][b]);
        size_t covered = 0, differ = 0;
        double worst = 0;
        for (size_t i = 0; i < l[0][0].floats; i++) {
            covered += out[0][0][i] > 0;
            differ += memcmp(&out[0][0][i], &out[0][1][i], sizeof(float)) != 0;
            worst = fmax(worst, fabs((double)out[0][0][i] - out[0][1][i]));
        }
        print_message("case %d: %zu poses, ROI %dx%d, %zu covered pixels, %zu differ "
                      "(worst %.3g mm)\n", c, n[c], rois[c].w, rois[c].h, covered, differ,
                      worst);
        covered_all += covered;
        assert_true(covered > 500);
        for (int rep = 0; rep < 2; rep++)
            for (int b = 0; b < 2; b++) {
                assert_int_equal(l[0][0].floats, l[rep][b].floats);
                assert_memory_equal(out[0][0], out[rep][b], l[0][0].floats * sizeof(float));
            }
        for (int rep = 0; rep < 2; rep++)
            for (int b = 0; b < 2; b++)
                ht_aligned_free(out[rep][b]);
    }
    assert_true(covered_all > 10000);
    for (int b = 0; b < 2; b++)
        rd_destroy(r[b]);
}

#ifdef HT_HAVE_EGL
/* A render leaves the calling thread's EGL API as it found it (EGL's
 * default, OpenGL ES, here) and no context current. */
static void test_egl_render_restores_the_threads_egl_state(void **state)
{
    (void)state;
    rd_renderer *r = NULL;
    char err[512] = "";
    assert_int_equal(HT_OK, rd_create("egl", 256, 256, &r, err, sizeof err));
    assert_int_equal(EGL_TRUE, eglBindAPI(EGL_OPENGL_ES_API));
    hm_geometry g = {0};
    add_sphere(&g, 0, 0, 400, 20);
    ht_camera cam = default_camera();
    const rd_roi roi = {100, 60, 120, 120};
    rd_layout l;
    float *out = render(r, &cam, &roi, &g, 1, &l);
    assert_int_equal(EGL_OPENGL_ES_API, eglQueryAPI());
    assert_true(eglGetCurrentContext() == EGL_NO_CONTEXT);
    assert_int_equal(EGL_TRUE, eglBindAPI(EGL_OPENGL_API));
    assert_true(eglGetCurrentContext() == EGL_NO_CONTEXT);
    assert_float_equal(380.0, out[60 * l.pitch + 60], 1e-3); /* the sphere's nearest point */
    ht_aligned_free(out);
    rd_destroy(r);
    assert_int_equal(EGL_OPENGL_API, eglQueryAPI());
    assert_int_equal(EGL_TRUE, eglBindAPI(EGL_OPENGL_ES_API));
}

/* HT_EGL_PLATFORM other than surfaceless or device: HT_ERR_INVALID_ARG,
 * naming the value. */
static void test_egl_platform_variable_is_checked(void **state)
{
    (void)state;
    const char *was = getenv("HT_EGL_PLATFORM");
    char keep[64] = "";
    if (was)
        snprintf(keep, sizeof keep, "%s", was);
    setenv("HT_EGL_PLATFORM", "x11", 1);
    rd_renderer *r = (rd_renderer *)&r;
    char err[256] = "";
    assert_int_equal(HT_ERR_INVALID_ARG, rd_create("egl", 64, 64, &r, err, sizeof err));
    assert_null(r);
    assert_non_null(strstr(err, "HT_EGL_PLATFORM is 'x11'"));
    if (was)
        setenv("HT_EGL_PLATFORM", keep, 1);
    else
        unsetenv("HT_EGL_PLATFORM");
    assert_int_equal(HT_OK, rd_create("egl", 64, 64, &r, err, sizeof err));
    rd_destroy(r);
}
#endif

/* The group of tests that every built backend of that name runs; a backend
 * that this build lacks is said, not run. */
static int run_group(const char *name, const struct CMUnitTest *tests, size_t n)
{
    if (!rd_backend_built(name)) {
        print_message("[  SKIPPED ] group %s: this libhandtrack was built without it "
                      "(meson -D%s=disabled, or its -dev package missing)\n", name, name);
        return 0;
    }
    g_backend = name;
    return _cmocka_run_group_tests(name, tests, n, setup, teardown);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_depth_is_exact_ray_intersection),
        cmocka_unit_test(test_sphere_silhouette_lands_where_pinhole_says_with_offset_roi),
        cmocka_unit_test(test_cone_depth_is_exact_ray_intersection),
        cmocka_unit_test(test_cone_seen_along_its_axis_shows_its_inside),
        cmocka_unit_test(test_cone_reaching_behind_the_camera_renders_its_visible_part),
        cmocka_unit_test(test_palm_patches_depth_is_exact_ray_intersection),
        cmocka_unit_test(test_truncated_ellipsoid_alone_is_exact),
        cmocka_unit_test(test_nearest_surface_wins_where_primitives_overlap),
        cmocka_unit_test(test_batch_tiles_equal_single_renders_bit_for_bit),
        cmocka_unit_test(test_batch_sharing_primitives_equals_single_renders_bit_for_bit),
        cmocka_unit_test(test_roi_crop_of_full_frame_equals_cropped_render),
        cmocka_unit_test(test_every_tile_of_a_batch_matches_the_oracle),
        cmocka_unit_test(test_hand_pose_renders_pinhole_silhouette_inside_bounds),
        cmocka_unit_test(test_covering_roi_holds_every_covered_pixel),
        cmocka_unit_test(test_covering_roi_edge_cases),
        cmocka_unit_test(test_layout_uses_fewest_rows_and_fits_the_framebuffer),
        cmocka_unit_test(test_render_rejects_misuse_with_exact_statuses),
        cmocka_unit_test(test_degenerate_primitives_draw_nothing),
    };
    /* per GL backend: they make their own renderers of g_backend */
    const struct CMUnitTest per_gl[] = {
        cmocka_unit_test(test_two_renderers_render_in_parallel_threads),
    };
    /* once: they make their own renderers */
    const struct CMUnitTest once[] = {
        cmocka_unit_test(test_create_rejects_bad_arguments),
        cmocka_unit_test(test_backend_not_built_is_unsupported),
        cmocka_unit_test(test_opencl_backend_agrees_with_osmesa_on_hand_poses),
        cmocka_unit_test(test_egl_depth_is_bit_identical_to_osmesa),
#ifdef HT_HAVE_EGL
        cmocka_unit_test(test_egl_render_restores_the_threads_egl_state),
        cmocka_unit_test(test_egl_platform_variable_is_checked),
#endif
    };
    const size_t n_tests = sizeof tests / sizeof tests[0];
    g_n_gl = 0;
    if (rd_backend_built("osmesa"))
        g_gl[g_n_gl++] = "osmesa";
    if (rd_backend_built("egl"))
        g_gl[g_n_gl++] = "egl";
    int rc = 0;
    rc |= run_group("osmesa", tests, n_tests);
    rc |= run_group("egl", tests, n_tests);
    rc |= run_group("opencl", tests, n_tests);
    for (int i = 0; i < g_n_gl; i++) {
        g_backend = g_gl[i];
        rc |= _cmocka_run_group_tests(g_gl[i], per_gl, sizeof per_gl / sizeof per_gl[0],
                                      NULL, NULL);
    }
    g_backend = g_gl[0];
    rc |= cmocka_run_group_tests_name("once", once, NULL, NULL);
    return rc;
}
