/* Tracking frames that no renderer of the library drew: every frame here is
 * ray-cast pixel by pixel in double precision by tests/raycast_oracle.h,
 * through the public camera convention (pixel (u, v) back-projects to
 * ((u - cx) Z / fx, (v - cy) Z / fy, Z), depth is camera Z rounded to whole
 * mm), from the pose's quadrics (hm_geometry_of). The tracker's renderers
 * (the OpenCL ray caster, OSMesa's shaders) and its cost then fit their own
 * model to these frames, so that a pixel-centre, axis or unit convention
 * that the renderers and the cost share, and that would cancel out on
 * frames the library drew itself, shows as an offset of the fitted hand. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "handtrack.h"
#include "hand_model.h"
#include "raycast_oracle.h"
#include "track_seq.h"

enum { POSES = 3, STILL_FRAMES = 2 };

/* Three hands: open and facing the camera; turned and tilted, the index
 * and middle fingers bent; nearer and rolled, the ring and little fingers
 * curled and the thumb across. */
static void truth_of(int k, ht_pose *p)
{
    ht_pose_default(p);
    switch (k) {
    case 0:
        p->p[HT_PALM_TX] = -12.0;
        p->p[HT_PALM_TY] = 8.0;
        p->p[HT_PALM_TZ] = 480.0;
        p->p[HT_PALM_RX] = 0.10;
        break;
    case 1:
        p->p[HT_PALM_TX] = 15.0;
        p->p[HT_PALM_TZ] = 520.0;
        p->p[HT_PALM_RX] = 0.30;
        p->p[HT_PALM_RY] = -0.35;
        p->p[HT_INDEX_MCP_FLEX] = 0.5;
        p->p[HT_INDEX_PIP_FLEX] = 0.7;
        p->p[HT_MIDDLE_MCP_FLEX] = 0.3;
        p->p[HT_MIDDLE_PIP_FLEX] = 0.5;
        break;
    default:
        p->p[HT_PALM_TY] = -10.0;
        p->p[HT_PALM_TZ] = 430.0;
        p->p[HT_PALM_RZ] = 0.35;
        p->p[HT_RING_MCP_FLEX] = 0.6;
        p->p[HT_RING_PIP_FLEX] = 0.9;
        p->p[HT_LITTLE_MCP_FLEX] = 0.7;
        p->p[HT_LITTLE_PIP_FLEX] = 1.0;
        p->p[HT_THUMB_MCP_FLEX] = 0.4;
        break;
    }
}

/* The frame of pose p, ray-cast at every pixel centre: camera Z in whole
 * mm, 0 where the ray meets nothing. Returns the number of pixels hit. */
static size_t oracle_frame(const ht_camera *cam, const ht_pose *p, uint16_t *depth)
{
    hm_geometry g;
    ht_hand_shape shape;
    ht_hand_shape_default(&shape);
    assert_int_equal(hm_geometry_of(&shape, p, &g), HT_OK);
    size_t hit = 0;
    for (int v = 0; v < cam->height; v++)
        for (int u = 0; u < cam->width; u++) {
            const double d[3] = {(u - cam->cx) / cam->fx, (v - cam->cy) / cam->fy, 1.0};
            double z;
            int ambiguous;
            uint16_t out = 0;
            if (geometry_ray(&g, d, &z, &ambiguous)) {
                out = (uint16_t)lrint(z);
                hit++;
            }
            depth[(size_t)v * cam->width + u] = out;
        }
    return hit;
}

typedef struct fixture {
    ht_camera cam;
    ht_pose truth[POSES];
    uint16_t *depth; /* POSES frames */
} fixture;

static int setup(void **state)
{
    fixture *fx = calloc(1, sizeof *fx);
    if (!fx)
        return -1;
    ht_camera_default(&fx->cam);
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    fx->depth = malloc(POSES * npix * sizeof *fx->depth);
    if (!fx->depth) {
        free(fx);
        return -1;
    }
    for (int k = 0; k < POSES; k++) {
        truth_of(k, &fx->truth[k]);
        if (oracle_frame(&fx->cam, &fx->truth[k], fx->depth + k * npix) < 2000) {
            free(fx->depth);
            free(fx);
            return -1;
        }
    }
    *state = fx;
    return 0;
}

static int teardown(void **state)
{
    fixture *fx = *state;
    if (!fx) /* the group's setup failed before it set the state */
        return 0;
    free(fx->depth);
    free(fx);
    return 0;
}

static ht_status make_tracker(const fixture *fx, ht_renderer renderer, ht_cost cost,
                              ht_tracker **t)
{
    ht_options o;
    ht_options_default(&o);
    o.renderer = renderer;
    o.cost = cost;
    return ht_tracker_create(&fx->cam, NULL, &o, t);
}

/* ht_render_depth() of each renderer against the oracle's frames, pixel by
 * pixel. Measured (PoCL 3.1, Mesa 22.3 llvmpipe): on all three poses both
 * renderers draw the same pixels as the oracle and the same whole-mm
 * depth. The bounds leave room for rays that graze an outline (12 pixels a
 * frame) and a float z next to a half mm (1 mm). Broken on purpose, OSMesa's
 * pixel centres moved by half a pixel changed 265 pixels of pose 0 and its
 * depth by up to 19 mm. */
static void check_render(const fixture *fx, ht_renderer renderer)
{
    ht_tracker *t = NULL;
    assert_int_equal(make_tracker(fx, renderer, HT_COST_FD, &t), HT_OK);
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    uint16_t *mine = malloc(POSES * npix * sizeof *mine);
    assert_non_null(mine);
    assert_int_equal(ht_render_depth(t, fx->truth, POSES, mine), HT_OK);
    for (int k = 0; k < POSES; k++) {
        size_t only_one = 0, both = 0, worst = 0;
        for (size_t i = 0; i < npix; i++) {
            const uint16_t a = fx->depth[k * npix + i], b = mine[k * npix + i];
            if ((a == 0) != (b == 0)) {
                only_one++;
            } else if (a) {
                both++;
                const size_t d = a > b ? a - b : b - a;
                worst = d > worst ? d : worst;
            }
        }
        print_message("renderer %s, pose %d: %zu pixels both, %zu one only, depth within "
                      "%zu mm\n", ht_tracker_renderer(t), k, both, only_one, worst);
        assert_true(both > 2000);
        assert_true(only_one <= 12);
        assert_true(worst <= 1);
    }
    free(mine);
    ht_tracker_destroy(t);
}

static void test_renderers_draw_what_the_oracle_draws(void **state)
{
    check_render(*state, HT_RENDERER_OPENCL);
    check_render(*state, HT_RENDERER_OSMESA);
}

/* The mean signed keypoint offset (mm, camera axes) and the largest
 * keypoint distance of pose a from the truth b. */
static void keypoint_offset(const ht_pose *a, const ht_pose *b, double mean[3], double *worst)
{
    double ka[HT_NUM_KEYPOINTS * 3], kb[HT_NUM_KEYPOINTS * 3];
    ht_pose_keypoints(NULL, a, ka);
    ht_pose_keypoints(NULL, b, kb);
    mean[0] = mean[1] = mean[2] = 0;
    for (int k = 0; k < HT_NUM_KEYPOINTS; k++)
        for (int c = 0; c < 3; c++)
            mean[c] += (ka[3 * k + c] - kb[3 * k + c]) / HT_NUM_KEYPOINTS;
    *worst = ts_max_keypoint_error_mm(a, b);
}

/* Each oracle frame tracked as a hand held still for STILL_FRAMES frames,
 * from its true pose: where the renderer and the cost follow the oracle's
 * conventions the true pose is the cost's minimum and the search stays
 * there; a convention of their own (a pixel centre, an axis, a unit) moves
 * the minimum, and the search goes to it. Measured with both renderers:
 * - FD: the mean keypoint offset at most 0.006 mm in x and y and 0.131 mm
 *   in z (depth is rounded to whole mm), the largest keypoint error 0.24 mm;
 * - F: at most 0.037 mm in x and y and 0.50 mm in z (F lets the model sit
 *   half a mm inside the data), 0.64 mm largest.
 * Broken on purpose (half a pixel is 0.8 mm at these distances):
 * - OSMesa's pixel centres moved by half a pixel: 0.68-0.90 mm in x and y
 *   with FD;
 * - the tracker's back-projection of the observed cloud moved by half a
 *   pixel: 0.45-1.10 mm in x with F (FD, which compares depths pixel by
 *   pixel, does not see it: 0.006 mm).
 * Bounds: 0.10 mm in x and y for both; in z 0.40 mm (FD) and 0.70 mm (F);
 * largest 0.60 mm (FD) and 0.90 mm (F). */
static void check_tracking(const fixture *fx, ht_renderer renderer, ht_cost cost, double xy_mm,
                           double z_mm, double largest_mm)
{
    ht_tracker *t = NULL;
    assert_int_equal(make_tracker(fx, renderer, cost, &t), HT_OK);
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    double off_xy = 0, off_z = 0, largest = 0;
    for (int k = 0; k < POSES; k++) {
        ht_pose pose = fx->truth[k];
        for (int i = 0; i < STILL_FRAMES; i++)
            assert_int_equal(ht_track_frame(t, fx->depth + k * npix, &pose, NULL), HT_OK);
        double mean[3], worst;
        keypoint_offset(&pose, &fx->truth[k], mean, &worst);
        print_message("%s, renderer %s, pose %d: mean keypoint offset (%.3f, %.3f, %.3f) mm, "
                      "largest keypoint error %.2f mm\n", cost == HT_COST_FD ? "FD" : "F",
                      ht_tracker_renderer(t), k, mean[0],
                      mean[1], mean[2], worst);
        off_xy = fmax(off_xy, fmax(fabs(mean[0]), fabs(mean[1])));
        off_z = fmax(off_z, fabs(mean[2]));
        largest = fmax(largest, worst);
    }
    assert_true(off_xy < xy_mm);
    assert_true(off_z < z_mm);
    assert_true(largest < largest_mm);
    ht_tracker_destroy(t);
}

static void test_tracking_oracle_frames_opencl_ray_caster(void **state)
{
    check_tracking(*state, HT_RENDERER_OPENCL, HT_COST_FD, 0.10, 0.40, 0.60);
    check_tracking(*state, HT_RENDERER_OPENCL, HT_COST_F_TRILINEAR, 0.10, 0.70, 0.90);
}

static void test_tracking_oracle_frames_osmesa(void **state)
{
    check_tracking(*state, HT_RENDERER_OSMESA, HT_COST_FD, 0.10, 0.40, 0.60);
    check_tracking(*state, HT_RENDERER_OSMESA, HT_COST_F_TRILINEAR, 0.10, 0.70, 0.90);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_renderers_draw_what_the_oracle_draws),
        cmocka_unit_test(test_tracking_oracle_frames_opencl_ray_caster),
        cmocka_unit_test(test_tracking_oracle_frames_osmesa),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
