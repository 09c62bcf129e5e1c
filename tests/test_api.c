/* Black-box tests of the public API that belongs to no single module: the
 * status table, versions, the camera and options checks, and misuse of the
 * tracker's entry points. Linked against libhandtrack like a user. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "handtrack.h"

static void test_status_table_is_complete(void **state)
{
    (void)state;
#define CHECK_(name, value, text)                                  \
    assert_int_equal(name, value);                                 \
    assert_string_equal(ht_status_name(name), #name);              \
    assert_string_equal(ht_status_string(name), text);
    HT_STATUS_MAP(CHECK_)
#undef CHECK_
    assert_string_equal(ht_status_string((ht_status)-999), "unknown status");
    assert_string_equal(ht_status_name((ht_status)17), "HT_UNKNOWN_STATUS");
}

static void test_version_matches_header(void **state)
{
    (void)state;
    assert_string_equal(ht_version_string(), HT_VERSION_STRING);
    assert_int_equal(ht_version_number(), HT_VERSION_NUMBER);
}

static void test_camera_check_rejects_bad_intrinsics(void **state)
{
    (void)state;
    char err[256];
    ht_camera c;
    ht_camera_default(&c);
    assert_int_equal(ht_camera_check(&c, err, sizeof err), HT_OK);
    assert_int_equal(c.width, 320);
    assert_int_equal(c.height, 240);

    assert_int_equal(ht_camera_check(NULL, err, sizeof err), HT_ERR_INVALID_ARG);
    ht_camera b = c;
    b.width = 0;
    assert_int_equal(ht_camera_check(&b, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(err, "0x240"));
    b = c;
    b.height = HT_MAX_IMAGE_SIDE + 1;
    assert_int_equal(ht_camera_check(&b, err, sizeof err), HT_ERR_INVALID_ARG);
    b = c;
    b.fx = NAN;
    assert_int_equal(ht_camera_check(&b, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(err, "fx"));
    b = c;
    b.fy = -1;
    assert_int_equal(ht_camera_check(&b, err, sizeof err), HT_ERR_INVALID_ARG);
    b = c;
    b.cy = INFINITY;
    assert_int_equal(ht_camera_check(&b, NULL, 0), HT_ERR_INVALID_ARG);
}

static void test_options_check_names_the_field(void **state)
{
    (void)state;
    char err[256];
    ht_options o;
    ht_options_default(&o);
    assert_int_equal(ht_options_check(&o, err, sizeof err), HT_OK);
    assert_true(o.voxel_mm == 2.0 && o.margin_mm == 30.0);
    assert_int_equal(o.cost, HT_COST_FD);
    assert_true(o.fd_weight == 1.0 && o.fd_tau_mm == 25.0);

    ht_options b = o;
    b.voxel_mm = 0;
    assert_int_equal(ht_options_check(&b, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(err, "voxel_mm"));
    b = o;
    b.margin_mm = -1;
    assert_int_equal(ht_options_check(&b, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(err, "margin_mm"));
    b = o;
    b.cost = (ht_cost)99;
    assert_int_equal(ht_options_check(&b, err, sizeof err), HT_ERR_INVALID_ARG);
    b = o;
    b.max_batch = 0;
    assert_int_equal(ht_options_check(&b, err, sizeof err), HT_ERR_INVALID_ARG);
    b = o;
    b.voxel_mm = NAN;
    assert_int_equal(ht_options_check(&b, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_options_check(NULL, err, sizeof err), HT_ERR_INVALID_ARG);
}

static void test_tracker_create_rejects_misuse(void **state)
{
    (void)state;
    ht_camera c;
    ht_tracker *t = (ht_tracker *)&c; /* must be reset to NULL on failure */
    ht_camera_default(&c);
    assert_int_equal(ht_tracker_create(&c, NULL, NULL, NULL), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_tracker_create(NULL, NULL, NULL, &t), HT_ERR_INVALID_ARG);
    assert_null(t);
    c.fx = NAN;
    assert_int_equal(ht_tracker_create(&c, NULL, NULL, &t), HT_ERR_INVALID_ARG);
    assert_null(t);
    ht_camera_default(&c);
    ht_options o;
    ht_options_default(&o);
    o.voxel_mm = -2;
    assert_int_equal(ht_tracker_create(&c, NULL, &o, &t), HT_ERR_INVALID_ARG);
    ht_hand_shape sh;
    ht_hand_shape_default(&sh);
    sh.scale = 0;
    assert_int_equal(ht_tracker_create(&c, &sh, NULL, &t), HT_ERR_INVALID_ARG);
    assert_null(t);
    ht_tracker_destroy(NULL);
    assert_non_null(ht_tracker_last_error(NULL));
}

static void test_render_depth_rejects_misuse(void **state)
{
    (void)state;
    ht_camera c;
    ht_camera_default(&c);
    ht_tracker *t = NULL;
    assert_int_equal(ht_tracker_create(&c, NULL, NULL, &t), HT_OK);
    ht_pose p;
    ht_pose_default(&p);
    uint16_t *d = calloc((size_t)c.width * c.height, sizeof *d);
    assert_non_null(d);
    assert_int_equal(ht_render_depth(NULL, &p, 1, d), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_render_depth(t, NULL, 1, d), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(ht_tracker_last_error(t), "poses"));
    assert_int_equal(ht_render_depth(t, &p, 1, NULL), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(ht_tracker_last_error(t), "depth_mm"));
    assert_int_equal(ht_render_depth(t, &p, 0, d), HT_ERR_INVALID_ARG);
    p.p[HT_MIDDLE_PIP_FLEX] = NAN;
    assert_int_equal(ht_render_depth(t, &p, 1, d), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(ht_tracker_last_error(t), "pose 0"));
    free(d);
    ht_tracker_destroy(t);
}

/* The default pose rendered through the public API lands where the pinhole
 * model puts the keypoints: the pixel of the middle fingertip's projection is
 * near hand depth, and the image corners are empty. */
static void test_render_depth_matches_keypoint_projection(void **state)
{
    (void)state;
    ht_camera c;
    ht_camera_default(&c);
    ht_tracker *t = NULL;
    assert_int_equal(ht_tracker_create(&c, NULL, NULL, &t), HT_OK);
    ht_pose p[2];
    ht_pose_default(&p[0]);
    p[1] = p[0];
    p[1].p[HT_PALM_TX] += 40.0;
    const size_t npix = (size_t)c.width * c.height;
    uint16_t *d = calloc(2 * npix, sizeof *d);
    assert_non_null(d);
    assert_int_equal(ht_render_depth(t, p, 2, d), HT_OK);
    for (int k = 0; k < 2; k++) {
        double kp[HT_NUM_KEYPOINTS * 3];
        assert_int_equal(ht_pose_keypoints(NULL, &p[k], kp), HT_OK);
        /* the palm centre itself is inside the palm: the pixel it projects to
         * shows the palm's front surface, a little nearer than the centre */
        const double X = p[k].p[HT_PALM_TX], Y = p[k].p[HT_PALM_TY], Z = p[k].p[HT_PALM_TZ];
        int u = (int)lrint(c.fx * X / Z + c.cx), v = (int)lrint(c.fy * Y / Z + c.cy);
        uint16_t z = d[k * npix + (size_t)v * c.width + u];
        /* the palm faces the camera (its z axis along the ray within a few
         * degrees): the front surface lies half the palm's thickness in
         * front of the centre; measured 14 mm with depth in whole mm */
        ht_hand_shape sh;
        ht_hand_shape_default(&sh);
        const double half = 0.5 * sh.scale * sh.palm_thickness_mm;
        print_message("pose %d: the palm centre's pixel %.0f mm in front of the centre (half "
                      "the palm's thickness: %.1f mm)\n", k, Z - z, half);
        assert_true(z > 0 && fabs((Z - z) - half) <= 1.0);
        assert_int_equal(d[k * npix + 0], 0);
        assert_int_equal(d[k * npix + npix - 1], 0);
    }
    /* the second pose is the first moved 40 mm right: its hand pixels start
     * about fx * 40 / Z pixels further right */
    int first[2] = {-1, -1};
    for (int k = 0; k < 2; k++)
        for (int x = 0; x < c.width && first[k] < 0; x++)
            for (int y = 0; y < c.height; y++)
                if (d[k * npix + (size_t)y * c.width + x]) {
                    first[k] = x;
                    break;
                }
    const double shift = c.fx * 40.0 / p[0].p[HT_PALM_TZ];
    print_message("first hand column %d and %d: moved %d px, fx * 40 / Z = %.2f\n", first[0],
                  first[1], first[1] - first[0], shift);
    /* measured 25 px against 25.33: within one pixel */
    assert_true(fabs((first[1] - first[0]) - shift) <= 1.0);
    free(d);
    ht_tracker_destroy(t);
}

/* A camera larger than the 2048 x 2048 framebuffer is rendered in blocks.
 * Oracle: a small camera whose principal point is shifted so that its
 * image is a window of the large one; every pixel is ray-cast through its
 * centre with the same intrinsics, so the window must equal the large
 * image's pixels bit for bit, across the blocks' seams. */
static void render_window_check(const ht_camera *big, const ht_pose *p, int ou, int ov, int ww,
                                int wh, int seam_u, int seam_v)
{
    ht_tracker *tb = NULL, *tw = NULL;
    ht_camera win = *big;
    win.width = ww;
    win.height = wh;
    win.cx = big->cx - ou;
    win.cy = big->cy - ov;
    assert_int_equal(ht_tracker_create(big, NULL, NULL, &tb), HT_OK);
    assert_int_equal(ht_tracker_create(&win, NULL, NULL, &tw), HT_OK);
    uint16_t *db = calloc((size_t)big->width * big->height, sizeof *db);
    uint16_t *dw = calloc((size_t)ww * wh, sizeof *dw);
    assert_non_null(db);
    assert_non_null(dw);
    assert_int_equal(ht_render_depth(tb, p, 1, db), HT_OK);
    assert_int_equal(ht_render_depth(tw, p, 1, dw), HT_OK);
    size_t hand = 0, before_seam = 0, after_seam = 0;
    for (int y = 0; y < wh; y++)
        for (int x = 0; x < ww; x++) {
            const uint16_t a = db[(size_t)(ov + y) * big->width + (size_t)(ou + x)];
            assert_int_equal(a, dw[(size_t)y * ww + x]);
            hand += a > 0;
            if (a > 0 && seam_u >= 0)
                *(ou + x < seam_u ? &before_seam : &after_seam) += 1;
            if (a > 0 && seam_v >= 0)
                *(ov + y < seam_v ? &before_seam : &after_seam) += 1;
        }
    /* the window shows the hand on both sides of the seam */
    assert_true(hand > 100);
    assert_true(before_seam > 0 && after_seam > 0);
    free(db);
    free(dw);
    ht_tracker_destroy(tb);
    ht_tracker_destroy(tw);
}

static void test_render_depth_of_cameras_larger_than_the_framebuffer(void **state)
{
    (void)state;
    ht_pose p;
    ht_pose_default(&p);
    p.p[HT_PALM_TY] = 40.0; /* the hand's lower half over the v = 2048 seam */
    ht_camera big = {4096, 3072, 4000, 4000, 2048, 1536};
    render_window_check(&big, &p, 1800, 1300, 500, 400, 2048, -1); /* u seam */
    render_window_check(&big, &p, 1700, 1900, 700, 300, -1, 2048); /* v seam */
    ht_camera strip = {8192, 16, 2000, 2000, 4096, 8};
    ht_pose q;
    ht_pose_default(&q);
    render_window_check(&strip, &q, 3900, 0, 400, 16, 4096, -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_status_table_is_complete),
        cmocka_unit_test(test_version_matches_header),
        cmocka_unit_test(test_camera_check_rejects_bad_intrinsics),
        cmocka_unit_test(test_options_check_names_the_field),
        cmocka_unit_test(test_tracker_create_rejects_misuse),
        cmocka_unit_test(test_render_depth_rejects_misuse),
        cmocka_unit_test(test_render_depth_matches_keypoint_projection),
        cmocka_unit_test(test_render_depth_of_cameras_larger_than_the_framebuffer),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
