/* Black-box sweep of misuse over every HT_API function (tests/handtrack.sym):
 * NULL handles and pointers, zero and negative sizes, NaN and infinite
 * camera intrinsics, pose values and option fields, images over
 * HT_MAX_IMAGE_SIDE, zero batch counts and counts over a maximum. Each case
 * asserts the exact status and, where an err buffer or the tracker's last
 * error exists, that the message names the argument. Functions that cannot
 * fail get their documented NULL / out-of-range behaviour checked. Linked
 * against libhandtrack like a user. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "handtrack.h"

#define ERR_LEN 512

/* Asserts status `want` from `call`, whose err buffer is `err`, and that the
 * message contains `needle`. */
#define EXPECT_FAIL(want, needle, call)                                        \
    do {                                                                       \
        err[0] = '\0';                                                         \
        assert_int_equal((want), (call));                                      \
        if (!strstr(err, (needle)))                                            \
            fail_msg("message \"%s\" does not name \"%s\"", err, (needle));    \
    } while (0)

/* Same for a tracker call: the message is the tracker's last error. */
#define EXPECT_TFAIL(t, want, needle, call)                                    \
    do {                                                                       \
        assert_int_equal((want), (call));                                      \
        if (!strstr(ht_tracker_last_error(t), (needle)))                       \
            fail_msg("last error \"%s\" does not name \"%s\"",                 \
                     ht_tracker_last_error(t), (needle));                      \
    } while (0)

static void temp_path(char *buf, size_t len, const char *name)
{
    snprintf(buf, len, "/tmp/ht_misuse_%ld_%s", (long)getpid(), name);
}

/* ---------------------------------------------------------------------- */
/* Functions that cannot fail                                              */
/* ---------------------------------------------------------------------- */

static void test_status_names_never_null_out_of_range(void **state)
{
    (void)state;
    const int bad[] = {1, -15, -1000, 1000};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        const char *n = ht_status_name((ht_status)bad[i]);
        const char *s = ht_status_string((ht_status)bad[i]);
        assert_non_null(n);
        assert_non_null(s);
        /* an unknown code must not borrow a known code's text */
        assert_string_not_equal(n, "HT_OK");
        assert_string_not_equal(n, "HT_ERR_STATE");
        assert_string_not_equal(s, "success");
    }
    assert_non_null(ht_version_string());
    assert_int_equal(HT_VERSION_NUMBER, ht_version_number());
}

static void test_name_lookups_out_of_range_are_null(void **state)
{
    (void)state;
    assert_null(ht_pose_param_name(-1));
    assert_null(ht_pose_param_name(HT_POSE_DOF));
    assert_null(ht_pose_param_name(1 << 30));
    assert_non_null(ht_pose_param_name(0));
    assert_non_null(ht_pose_param_name(HT_POSE_DOF - 1));
    assert_null(ht_keypoint_name(-1));
    assert_null(ht_keypoint_name(HT_NUM_KEYPOINTS));
    assert_non_null(ht_keypoint_name(HT_NUM_KEYPOINTS - 1));
    assert_string_equal("unknown", ht_mds_stop_name((ht_mds_stop)-1));
    assert_string_equal("unknown",
                        ht_mds_stop_name((ht_mds_stop)(HT_MDS_STOP_MAX_EVALUATIONS + 1)));
    assert_string_equal("none", ht_mds_stop_name(HT_MDS_STOP_NONE));
}

static void test_void_functions_accept_null(void **state)
{
    (void)state;
    /* must not crash */
    ht_camera_default(NULL);
    ht_pose_default(NULL);
    ht_hand_shape_default(NULL);
    ht_options_default(NULL);
    ht_mds_options_default(NULL);
    ht_tracker_destroy(NULL);
    ht_pose_limits(NULL, NULL);
    ht_pose lo, hi;
    ht_pose_limits(&lo, NULL);
    ht_pose_limits(NULL, &hi);
    assert_true(lo.p[HT_PALM_TX] == -HUGE_VAL);
    assert_true(hi.p[HT_PALM_TX] == HUGE_VAL);
    assert_non_null(ht_tracker_last_error(NULL)); /* "tracker is NULL" */
    assert_non_null(ht_tracker_device(NULL));
    assert_null(ht_tracker_renderer(NULL));
    assert_string_equal(ht_tracker_renderer_note(NULL), "tracker is NULL");
}

static void test_mds_workspace_size_zero_and_overflow(void **state)
{
    (void)state;
    assert_int_equal(0, ht_mds_workspace_size(0, NULL));
    assert_int_equal(0, ht_mds_workspace_size(SIZE_MAX, NULL));
    assert_int_equal(0, ht_mds_workspace_size(SIZE_MAX / 2, NULL));
    assert_true(ht_mds_workspace_size(1, NULL) > 0);
}

/* ---------------------------------------------------------------------- */
/* Checks: camera, hand shape, options                                     */
/* ---------------------------------------------------------------------- */

static void test_camera_check_sweep(void **state)
{
    (void)state;
    char err[ERR_LEN];
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "camera", ht_camera_check(NULL, err, sizeof err));
    /* NULL err buffer is allowed */
    assert_int_equal(HT_ERR_INVALID_ARG, ht_camera_check(NULL, NULL, 0));
    const int sizes[][2] = {{0, 240}, {320, 0}, {-1, 240}, {320, -5},
                            {HT_MAX_IMAGE_SIDE + 1, 240}, {320, HT_MAX_IMAGE_SIDE + 1}};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        ht_camera c;
        ht_camera_default(&c);
        c.width = sizes[i][0];
        c.height = sizes[i][1];
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "size", ht_camera_check(&c, err, sizeof err));
    }
    const double bad[] = {NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < 3; i++) {
        for (int field = 0; field < 4; field++) {
            ht_camera c;
            ht_camera_default(&c);
            double *f[4] = {&c.fx, &c.fy, &c.cx, &c.cy};
            *f[field] = bad[i];
            const char *needle[4] = {"fx", "fy", "cx", "cy"};
            EXPECT_FAIL(HT_ERR_INVALID_ARG, needle[field],
                        ht_camera_check(&c, err, sizeof err));
        }
    }
    ht_camera c;
    ht_camera_default(&c);
    c.fx = 0;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "fx", ht_camera_check(&c, err, sizeof err));
    c.fx = 285;
    c.fy = -1;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "fy", ht_camera_check(&c, err, sizeof err));
    c.fy = 285;
    assert_int_equal(HT_OK, ht_camera_check(&c, err, sizeof err));
    c.width = c.height = HT_MAX_IMAGE_SIDE;
    assert_int_equal(HT_OK, ht_camera_check(&c, err, sizeof err));
}

static void test_hand_shape_check_sweep(void **state)
{
    (void)state;
    char err[ERR_LEN];
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "shape", ht_hand_shape_check(NULL, err, sizeof err));
    const double bad[] = {NAN, INFINITY, -INFINITY, 0.0, -1.0};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        ht_hand_shape s;
        ht_hand_shape_default(&s);
        s.scale = bad[i];
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "scale", ht_hand_shape_check(&s, err, sizeof err));
        ht_hand_shape_default(&s);
        s.palm_width_mm = bad[i];
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "width", ht_hand_shape_check(&s, err, sizeof err));
        ht_hand_shape_default(&s);
        s.palm_thickness_mm = bad[i];
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "thickness",
                    ht_hand_shape_check(&s, err, sizeof err));
    }
    for (size_t i = 0; i < 3; i++) {
        ht_hand_shape s;
        ht_hand_shape_default(&s);
        s.finger_base_mm[HT_RING][1] = bad[i];
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "base", ht_hand_shape_check(&s, err, sizeof err));
        ht_hand_shape_default(&s);
        s.finger_length_mm[HT_INDEX][2] = bad[i];
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "index", ht_hand_shape_check(&s, err, sizeof err));
        ht_hand_shape_default(&s);
        s.finger_radius_mm[HT_LITTLE][3] = bad[i];
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "little", ht_hand_shape_check(&s, err, sizeof err));
    }
}

typedef struct opt_case {
    const char *needle;
    void (*set)(ht_options *o, double v);
} opt_case;

static void set_voxel(ht_options *o, double v) { o->voxel_mm = v; }
static void set_margin(ht_options *o, double v) { o->margin_mm = v; }
static void set_dmin(ht_options *o, double v) { o->depth_min_mm = v; }
static void set_dmax(ht_options *o, double v) { o->depth_max_mm = v; }
static void set_seg(ht_options *o, double v) { o->segment_margin_mm = v; }
static void set_roi(ht_options *o, double v) { o->roi_margin_mm = v; }
static void set_alt_tol(ht_options *o, double v) { o->alternation_tol = v; }
static void set_shrink(ht_options *o, double v) { o->step_shrink = v; }
static void set_palm_mm(ht_options *o, double v) { o->palm_step_mm = v; }
static void set_palm_rad(ht_options *o, double v) { o->palm_step_rad = v; }
static void set_finger_rad(ht_options *o, double v) { o->finger_step_rad = v; }
static void set_size_tol(ht_options *o, double v) { o->size_tol = v; }
static void set_size_tol_max(ht_options *o, double v) { o->size_tol_max = v; }
static void set_fd_weight(ht_options *o, double v) { o->fd_weight = v; }
static void set_fd_tau(ht_options *o, double v) { o->fd_tau_mm = v; }
static void set_cov_mm(ht_options *o, double v) { o->coverage_mm = v; }
static void set_reinit(ht_options *o, double v) { o->reinit_below = v; }

static void test_options_check_rejects_nonfinite_fields(void **state)
{
    (void)state;
    char err[ERR_LEN];
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "options", ht_options_check(NULL, err, sizeof err));
    const opt_case cases[] = {
        {"voxel_mm", set_voxel},        {"margin_mm", set_margin},
        {"depth range", set_dmin},      {"depth range", set_dmax},
        {"segment_margin_mm", set_seg}, {"roi_margin_mm", set_roi},
        {"alternation_tol", set_alt_tol}, {"step_shrink", set_shrink},
        {"palm_step_mm", set_palm_mm},  {"palm_step_rad", set_palm_rad},
        {"finger_step_rad", set_finger_rad}, {"size_tol", set_size_tol},
        {"size_tol_max", set_size_tol_max},
        {"fd_weight", set_fd_weight},   {"fd_tau_mm", set_fd_tau},
        {"coverage_mm", set_cov_mm},    {"reinit_below", set_reinit},
    };
    const double bad[] = {NAN, INFINITY, -INFINITY};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        for (size_t i = 0; i < 3; i++) {
            ht_options o;
            ht_options_default(&o);
            cases[c].set(&o, bad[i]);
            EXPECT_FAIL(HT_ERR_INVALID_ARG, cases[c].needle,
                        ht_options_check(&o, err, sizeof err));
        }
    }
}

static void test_options_check_rejects_out_of_range_counts(void **state)
{
    (void)state;
    char err[ERR_LEN];
    ht_options o;
#define OPT_BAD(field, value, needle)                                          \
    do {                                                                       \
        ht_options_default(&o);                                                \
        o.field = value;                                                       \
        EXPECT_FAIL(HT_ERR_INVALID_ARG, needle,                                \
                    ht_options_check(&o, err, sizeof err));                    \
    } while (0)
    OPT_BAD(backend, (ht_backend)-1, "backend");
    OPT_BAD(backend, (ht_backend)(HT_BACKEND_C + 1), "backend");
    OPT_BAD(cost, (ht_cost)-1, "cost");
    OPT_BAD(cost, (ht_cost)(HT_COST_LAST + 1), "cost");
    OPT_BAD(fd_weight, -0.5, "fd_weight");
    OPT_BAD(fd_tau_mm, 0.0, "fd_tau_mm");
    OPT_BAD(fd_tau_mm, -1.0, "fd_tau_mm");
    OPT_BAD(coverage_mm, 0.0, "coverage_mm");
    OPT_BAD(reinit_below, -0.1, "reinit_below");
    OPT_BAD(reinit_below, 1.5, "reinit_below");
    OPT_BAD(voxel_mm, 0.0, "voxel_mm");
    OPT_BAD(voxel_mm, -2.0, "voxel_mm");
    OPT_BAD(margin_mm, -1.0, "margin_mm");
    OPT_BAD(max_voxels, 0, "max_voxels");
    OPT_BAD(depth_min_mm, -1.0, "depth range");
    OPT_BAD(max_batch, 0, "max_batch");
    OPT_BAD(max_batch, -1, "max_batch");
    OPT_BAD(max_batch, 1025, "max_batch");
    OPT_BAD(roi_margin_mm, -1.0, "roi_margin_mm");
    OPT_BAD(alternations, 0, "alternations");
    OPT_BAD(alternations, -3, "alternations");
    OPT_BAD(alternations, 101, "alternations");
    OPT_BAD(palm_step_mm, 0.0, "palm_step_mm");
    OPT_BAD(palm_step_rad, -0.1, "palm_step_rad");
    OPT_BAD(finger_step_rad, 0.0, "finger_step_rad");
    OPT_BAD(size_tol, 0.0, "size_tol");
    OPT_BAD(size_tol, 1.0, "size_tol");
    OPT_BAD(size_tol_max, 0.0, "size_tol_max");
    OPT_BAD(size_tol_max, 1.0, "size_tol_max");
    OPT_BAD(max_evals_palm, 6, "max_evals_palm");
    OPT_BAD(max_evals_palm, -1, "max_evals_palm");
    OPT_BAD(max_evals_fingers, 20, "max_evals_fingers");
    OPT_BAD(alternation_tol, -0.1, "alternation_tol");
    OPT_BAD(alternation_tol, 1.0, "alternation_tol");
    OPT_BAD(step_shrink, 0.0, "step_shrink");
    OPT_BAD(step_shrink, 1.5, "step_shrink");
    OPT_BAD(restarts, -1, "restarts");
    OPT_BAD(restarts, 101, "restarts");
    OPT_BAD(segment_frame, 2, "segment_frame");
    OPT_BAD(segment_frame, -1, "segment_frame");
    OPT_BAD(score_pixels, -1, "score_pixels");
    OPT_BAD(score_pixels, 10000001, "score_pixels");
    OPT_BAD(search_threads, 0, "search_threads");
    OPT_BAD(search_threads, 3, "search_threads");
    OPT_BAD(contraction, 0.0, "contraction");
    OPT_BAD(contraction, 1.0, "contraction");
    OPT_BAD(contraction, NAN, "contraction");
    OPT_BAD(reuse_points, 2, "reuse_points");
    OPT_BAD(reuse_points, -1, "reuse_points");
    OPT_BAD(palm_step_motion, -0.5, "palm_step_motion");
    OPT_BAD(palm_step_motion, NAN, "palm_step_motion");
    OPT_BAD(palm_step_motion, INFINITY, "palm_step_motion");
#undef OPT_BAD
    char longname[300];
    memset(longname, 'x', sizeof longname - 1);
    longname[sizeof longname - 1] = '\0';
    ht_options_default(&o);
    o.opencl_device = longname;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "opencl_device", ht_options_check(&o, err, sizeof err));
    /* the limits themselves are accepted */
    ht_options_default(&o);
    o.max_batch = 1024;
    o.alternations = 100;
    o.restarts = 100;
    o.max_evals_palm = 7;
    o.max_evals_fingers = 21;
    o.segment_frame = 1;
    assert_int_equal(HT_OK, ht_options_check(&o, err, sizeof err));
}

/* ---------------------------------------------------------------------- */
/* Keypoints                                                               */
/* ---------------------------------------------------------------------- */

static void test_pose_keypoints_misuse(void **state)
{
    (void)state;
    ht_pose p;
    ht_pose_default(&p);
    double kp[HT_NUM_KEYPOINTS * 3];
    assert_int_equal(HT_ERR_INVALID_ARG, ht_pose_keypoints(NULL, NULL, kp));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_pose_keypoints(NULL, &p, NULL));
    const double bad[] = {NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < 3; i++) {
        for (int j = 0; j < HT_POSE_DOF; j += 5) {
            ht_pose q = p;
            q.p[j] = bad[i];
            assert_int_equal(HT_ERR_INVALID_ARG, ht_pose_keypoints(NULL, &q, kp));
        }
    }
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    s.scale = NAN;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_pose_keypoints(&s, &p, kp));
    assert_int_equal(HT_OK, ht_pose_keypoints(NULL, &p, kp));
}

/* ---------------------------------------------------------------------- */
/* Files                                                                   */
/* ---------------------------------------------------------------------- */

static void test_depth_png_misuse(void **state)
{
    (void)state;
    char err[ERR_LEN], path[256];
    temp_path(path, sizeof path, "d.png");
    uint16_t px[4] = {1, 2, 3, 4};
    int w = -7, h = -7;

    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path", ht_depth_png_size(NULL, &w, &h, err, sizeof err));
    assert_int_equal(0, w);
    assert_int_equal(0, h);
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "width",
                ht_depth_png_size(path, NULL, &h, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "height",
                ht_depth_png_size(path, &w, NULL, err, sizeof err));

    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path",
                ht_depth_png_write(NULL, px, 2, 2, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "buffer",
                ht_depth_png_write(path, NULL, 2, 2, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path",
                ht_depth_png_read(NULL, px, 2, 2, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "buffer",
                ht_depth_png_read(path, NULL, 2, 2, err, sizeof err));
    const int sizes[][2] = {{0, 2}, {2, 0}, {-1, 2}, {2, -1}, {-8193, -8193}};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "size",
                    ht_depth_png_write(path, px, sizes[i][0], sizes[i][1], err, sizeof err));
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "size",
                    ht_depth_png_read(path, px, sizes[i][0], sizes[i][1], err, sizeof err));
    }
    /* over the cap: refused before touching the (too small) buffer or disk */
    const int big[][2] = {{HT_MAX_IMAGE_SIDE + 1, 1}, {1, HT_MAX_IMAGE_SIDE + 1},
                          {HT_MAX_IMAGE_SIDE + 1, HT_MAX_IMAGE_SIDE + 1}, {INT32_MAX, 1}};
    for (size_t i = 0; i < sizeof big / sizeof big[0]; i++) {
        EXPECT_FAIL(HT_ERR_SIZE, "limit",
                    ht_depth_png_write(path, px, big[i][0], big[i][1], err, sizeof err));
        EXPECT_FAIL(HT_ERR_SIZE, "limit",
                    ht_depth_png_read(path, px, big[i][0], big[i][1], err, sizeof err));
    }
    assert_int_equal(-1, access(path, F_OK));
    /* NULL err buffer with a failure is fine */
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_png_write(NULL, px, 2, 2, NULL, 0));
    /* a tiny err buffer truncates without overflow */
    char tiny[4] = {'x', 'x', 'x', 'x'};
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_png_read(NULL, px, 2, 2, tiny, 1));
    assert_int_equal('\0', tiny[0]);
    assert_int_equal('x', tiny[1]);
}

static void test_depth_to_points_misuse(void **state)
{
    (void)state;
    ht_camera cam;
    ht_camera_default(&cam);
    cam.width = 2;
    cam.height = 2;
    uint16_t d[4] = {500, 0, 600, 700};
    float pts[12];
    size_t n = 99;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(NULL, d, 0, 0, pts, 4, &n));
    assert_int_equal(0, n);
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&cam, NULL, 0, 0, pts, 4, &n));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&cam, d, 0, 0, pts, 4, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&cam, d, 0, 0, NULL, 4, &n));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&cam, d, NAN, 0, pts, 4, &n));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&cam, d, 0, NAN, pts, 4, &n));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&cam, d, 800, 600, pts, 4, &n));
    const double bad[] = {NAN, INFINITY, 0.0};
    for (size_t i = 0; i < 3; i++) {
        ht_camera c = cam;
        c.fx = bad[i];
        assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&c, d, 0, 0, pts, 4, &n));
        c = cam;
        c.cy = bad[i] == 0.0 ? -INFINITY : bad[i];
        assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&c, d, 0, 0, pts, 4, &n));
    }
    ht_camera c = cam;
    c.width = HT_MAX_IMAGE_SIDE + 1;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&c, d, 0, 0, pts, 4, &n));
    c.width = 0;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_to_points(&c, d, 0, 0, pts, 4, &n));
    /* capacity 0 with NULL points counts */
    assert_int_equal(HT_OK, ht_depth_to_points(&cam, d, 0, 0, NULL, 0, &n));
    assert_int_equal(3, n);
}

static void test_camera_json_misuse(void **state)
{
    (void)state;
    char err[ERR_LEN], path[256];
    temp_path(path, sizeof path, "camera.json");
    ht_camera cam;
    ht_camera_default(&cam);
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path", ht_camera_read_json(NULL, &cam, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "camera",
                ht_camera_read_json(path, NULL, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path",
                ht_camera_write_json(NULL, &cam, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "camera",
                ht_camera_write_json(path, NULL, err, sizeof err));
    ht_camera c = cam;
    c.fx = NAN;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "fx", ht_camera_write_json(path, &c, err, sizeof err));
    c = cam;
    c.cx = INFINITY;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "cx", ht_camera_write_json(path, &c, err, sizeof err));
    c = cam;
    c.width = HT_MAX_IMAGE_SIDE + 1;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "size", ht_camera_write_json(path, &c, err, sizeof err));
    c.width = -1;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "size", ht_camera_write_json(path, &c, err, sizeof err));
    assert_int_equal(-1, access(path, F_OK));
}

static void test_hand_shape_json_misuse(void **state)
{
    (void)state;
    char err[ERR_LEN], path[256];
    temp_path(path, sizeof path, "shape.json");
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path",
                ht_hand_shape_read_json(NULL, &s, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "shape",
                ht_hand_shape_read_json(path, NULL, err, sizeof err));
}

static void test_csv_misuse(void **state)
{
    (void)state;
    char err[ERR_LEN], path[256];
    temp_path(path, sizeof path, "seq.csv");
    ht_pose poses[2];
    ht_pose_default(&poses[0]);
    ht_pose_default(&poses[1]);
    double kp[2 * HT_NUM_KEYPOINTS * 3];
    for (size_t i = 0; i < sizeof kp / sizeof kp[0]; i++)
        kp[i] = (double)i;
    size_t n = 99;

    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path",
                ht_poses_csv_read(NULL, poses, 2, &n, err, sizeof err));
    assert_int_equal(0, n);
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "count",
                ht_poses_csv_read(path, poses, 2, NULL, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "capacity",
                ht_poses_csv_read(path, NULL, 2, &n, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path",
                ht_keypoints_csv_read(NULL, kp, 2, &n, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "count",
                ht_keypoints_csv_read(path, kp, 2, NULL, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "capacity",
                ht_keypoints_csv_read(path, NULL, 2, &n, err, sizeof err));

    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path",
                ht_poses_csv_write(NULL, poses, 2, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "NULL",
                ht_poses_csv_write(path, NULL, 2, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "path",
                ht_keypoints_csv_write(NULL, kp, 2, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "NULL",
                ht_keypoints_csv_write(path, NULL, 2, err, sizeof err));
    /* non-finite values are refused and name their column */
    const double bad[] = {NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < 3; i++) {
        ht_pose q[2] = {poses[0], poses[1]};
        q[1].p[HT_MIDDLE_PIP_FLEX] = bad[i];
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "middle_pip_flex",
                    ht_poses_csv_write(path, q, 2, err, sizeof err));
        double k2[sizeof kp / sizeof kp[0]];
        memcpy(k2, kp, sizeof kp);
        k2[HT_NUM_KEYPOINTS * 3 + HT_KP_RING_DIP * 3 + 2] = bad[i];
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "ring_dip_z",
                    ht_keypoints_csv_write(path, k2, 2, err, sizeof err));
    }
    assert_int_equal(-1, access(path, F_OK));
}

/* ---------------------------------------------------------------------- */
/* Tracker                                                                 */
/* ---------------------------------------------------------------------- */

static ht_tracker *make_tracker(void)
{
    ht_camera cam;
    ht_camera_default(&cam);
    cam.width = 64;
    cam.height = 48;
    cam.cx = 32;
    cam.cy = 24;
    cam.fx = cam.fy = 60;
    ht_options o;
    ht_options_default(&o);
    o.backend = HT_BACKEND_C;
    ht_tracker *t = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&cam, NULL, &o, &t));
    assert_non_null(t);
    return t;
}

static void test_tracker_create_sweep(void **state)
{
    (void)state;
    ht_camera cam;
    ht_camera_default(&cam);
    ht_tracker *t = (ht_tracker *)&cam; /* must be overwritten with NULL */
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_create(&cam, NULL, NULL, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_create(NULL, NULL, NULL, &t));
    assert_null(t);
    ht_camera c = cam;
    c.fy = INFINITY;
    t = (ht_tracker *)&cam;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_create(&c, NULL, NULL, &t));
    assert_null(t);
    c = cam;
    c.height = HT_MAX_IMAGE_SIDE + 1;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_create(&c, NULL, NULL, &t));
    assert_null(t);
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    s.finger_radius_mm[HT_THUMB][0] = NAN;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_create(&cam, &s, NULL, &t));
    assert_null(t);
    ht_options o;
    ht_options_default(&o);
    o.voxel_mm = NAN;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_create(&cam, NULL, &o, &t));
    assert_null(t);
    ht_options_default(&o);
    o.max_batch = 1025;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_create(&cam, NULL, &o, &t));
    assert_null(t);
}

static void test_tracker_calls_reject_null_handle(void **state)
{
    (void)state;
    ht_pose p;
    ht_pose_default(&p);
    uint16_t d[4] = {0};
    double cost;
    float pts[3] = {0, 0, 500};
    ht_volume_info info;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_render_depth(NULL, &p, 1, d));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_track_frame(NULL, d, &p, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_evaluate_costs(NULL, d, &p, 1, &cost, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_distance_volume(NULL, pts, 1, &info, NULL, 0));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_set_history(NULL, &p, 1));
}

static void test_tracker_calls_reject_null_pointers_and_zero_counts(void **state)
{
    (void)state;
    ht_tracker *t = make_tracker();
    ht_pose p;
    ht_pose_default(&p);
    uint16_t *d = calloc(64 * 48, sizeof *d);
    assert_non_null(d);
    double cost;
    ht_frame_stats st;

    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "poses", ht_render_depth(t, NULL, 1, d));
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "depth_mm", ht_render_depth(t, &p, 1, NULL));
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "count", ht_render_depth(t, &p, 0, d));

    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "depth_mm", ht_track_frame(t, NULL, &p, &st));
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "pose", ht_track_frame(t, d, NULL, &st));

    ht_pose two[3] = {p, p, p};
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "at most 2", ht_tracker_set_history(t, two, 3));
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "poses is NULL", ht_tracker_set_history(t, NULL, 1));
    two[1].p[HT_PALM_RX] = NAN;
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "not finite", ht_tracker_set_history(t, two, 2));
    assert_int_equal(HT_OK, ht_tracker_set_history(t, NULL, 0));
    assert_int_equal(HT_OK, ht_tracker_set_history(t, two, 1));

    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "observed_depth_mm",
                 ht_evaluate_costs(t, NULL, &p, 1, &cost, &st));
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "poses", ht_evaluate_costs(t, d, NULL, 1, &cost, &st));
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "costs", ht_evaluate_costs(t, d, &p, 1, NULL, &st));
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "count", ht_evaluate_costs(t, d, &p, 0, &cost, &st));

    float pts[3] = {0, 0, 500};
    ht_volume_info info;
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "info", ht_distance_volume(t, pts, 1, NULL, NULL, 0));
    EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "points_xyz",
                 ht_distance_volume(t, NULL, 1, &info, NULL, 0));
    /* the device string is never NULL */
    assert_non_null(ht_tracker_device(t));
    free(d);
    ht_tracker_destroy(t);
}

static void test_tracker_calls_reject_nonfinite_poses(void **state)
{
    (void)state;
    ht_tracker *t = make_tracker();
    uint16_t *d = calloc(64 * 48, sizeof *d);
    assert_non_null(d);
    const double bad[] = {NAN, INFINITY, -INFINITY};
    const int idx[] = {HT_PALM_TX, HT_PALM_TZ, HT_PALM_RY, HT_THUMB_IP_FLEX,
                       HT_LITTLE_DIP_FLEX};
    for (size_t i = 0; i < 3; i++) {
        for (size_t j = 0; j < sizeof idx / sizeof idx[0]; j++) {
            ht_pose p;
            ht_pose_default(&p);
            p.p[idx[j]] = bad[i];
            const ht_pose before = p;
            EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, ht_pose_param_name(idx[j]),
                         ht_track_frame(t, d, &p, NULL));
            assert_memory_equal(&before, &p, sizeof p);
            EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "not finite", ht_render_depth(t, &p, 1, d));
            double cost;
            EXPECT_TFAIL(t, HT_ERR_INVALID_ARG, "not finite",
                         ht_evaluate_costs(t, d, &p, 1, &cost, NULL));
        }
    }
    free(d);
    ht_tracker_destroy(t);
}

static void test_distance_volume_nonfinite_points_and_small_buffer(void **state)
{
    (void)state;
    ht_tracker *t = make_tracker();
    ht_volume_info info;
    const float bad[] = {NAN, INFINITY, -INFINITY};
    /* non-finite points are skipped (src/volume.c); a cloud with no finite
     * point is empty */
    for (size_t i = 0; i < 3; i++) {
        float pts[6] = {bad[i], 0, 500, 10, 10, bad[i]};
        EXPECT_TFAIL(t, HT_ERR_EMPTY, "finite", ht_distance_volume(t, pts, 2, &info, NULL, 0));
        pts[0] = 0;
        pts[5] = 510;
        pts[4] = bad[i];
        assert_int_equal(HT_OK, ht_distance_volume(t, pts, 2, &info, NULL, 0));
    }
    /* a dist_mm buffer smaller than the volume is a size error */
    float pts[6] = {0, 0, 500, 10, 10, 510};
    float small[1];
    EXPECT_TFAIL(t, HT_ERR_SIZE, "dist_mm", ht_distance_volume(t, pts, 2, &info, small, 1));
    ht_tracker_destroy(t);
}

/* ---------------------------------------------------------------------- */
/* Multi-directional search                                                */
/* ---------------------------------------------------------------------- */

static int sphere(void *user, const double *x, size_t k, size_t n, double *f)
{
    (void)user;
    for (size_t i = 0; i < k; i++) {
        double s = 0;
        for (size_t j = 0; j < n; j++)
            s += x[i * n + j] * x[i * n + j];
        f[i] = s;
    }
    return 0;
}

static void test_mds_minimize_sweep(void **state)
{
    (void)state;
    char err[ERR_LEN];
    double x0[2] = {1, 1}, steps[2] = {0.5, 0.5}, xb[2];
    ht_mds_problem prob = {2, sphere, NULL, NULL, NULL};
    ht_mds_result res;

    EXPECT_FAIL(HT_ERR_INVALID_ARG, "prob",
                ht_mds_minimize(NULL, x0, steps, NULL, NULL, 0, xb, &res, err, sizeof err));
    ht_mds_problem p = prob;
    p.n = 0;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "n",
                ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &res, err, sizeof err));
    p = prob;
    p.fn = NULL;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "fn",
                ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &res, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "x0",
                ht_mds_minimize(&prob, NULL, steps, NULL, NULL, 0, xb, &res, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "steps",
                ht_mds_minimize(&prob, x0, NULL, NULL, NULL, 0, xb, &res, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "x_best",
                ht_mds_minimize(&prob, x0, steps, NULL, NULL, 0, NULL, &res, err, sizeof err));
    /* n so large that the workspace overflows */
    p = prob;
    p.n = SIZE_MAX / 2;
    EXPECT_FAIL(HT_ERR_SIZE, "overflow",
                ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &res, err, sizeof err));

    const double bad[] = {NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < 3; i++) {
        double x[2] = {1, bad[i]};
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "x0[1]",
                    ht_mds_minimize(&prob, x, steps, NULL, NULL, 0, xb, &res, err, sizeof err));
        double s[2] = {bad[i], 0.5};
        EXPECT_FAIL(HT_ERR_INVALID_ARG, "steps[0]",
                    ht_mds_minimize(&prob, x0, s, NULL, NULL, 0, xb, &res, err, sizeof err));
    }
    double s0[2] = {0.5, 0.0};
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "steps[1]",
                ht_mds_minimize(&prob, x0, s0, NULL, NULL, 0, xb, &res, err, sizeof err));

    /* bounds: one-sided, NaN, crossed */
    double lo[2] = {-5, -5}, hi[2] = {5, 5};
    p = prob;
    p.lower = lo;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "upper",
                ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &res, err, sizeof err));
    p.upper = hi;
    lo[1] = NAN;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "bound 1",
                ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &res, err, sizeof err));
    lo[1] = 6;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "lower[1]",
                ht_mds_minimize(&p, x0, steps, NULL, NULL, 0, xb, &res, err, sizeof err));
    lo[1] = -5;
    double xo[2] = {1, 7};
    EXPECT_FAIL(HT_ERR_INFEASIBLE, "x0",
                ht_mds_minimize(&p, xo, steps, NULL, NULL, 0, xb, &res, err, sizeof err));

    /* workspace too small, misaligned */
    size_t need = ht_mds_workspace_size(2, NULL);
    double *work = malloc(need + sizeof(double));
    assert_non_null(work);
    EXPECT_FAIL(HT_ERR_SIZE, "work_size",
                ht_mds_minimize(&prob, x0, steps, NULL, work, need - 1, xb, &res, err,
                                sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "aligned",
                ht_mds_minimize(&prob, x0, steps, NULL, (char *)work + 1, need, xb, &res, err,
                                sizeof err));
    free(work);
    /* no err buffer, no res: still the right status */
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_mds_minimize(&prob, NULL, steps, NULL, NULL, 0, xb, NULL, NULL, 0));
}

static void test_mds_options_sweep(void **state)
{
    (void)state;
    char err[ERR_LEN];
    double x0[2] = {1, 1}, steps[2] = {0.5, 0.5}, xb[2];
    ht_mds_problem prob = {2, sphere, NULL, NULL, NULL};
    ht_mds_options o;
#define MDS_BAD(field, value, needle)                                          \
    do {                                                                       \
        ht_mds_options_default(&o);                                            \
        o.field = value;                                                       \
        EXPECT_FAIL(HT_ERR_INVALID_ARG, needle,                                \
                    ht_mds_minimize(&prob, x0, steps, &o, NULL, 0, xb, NULL,   \
                                    err, sizeof err));                         \
    } while (0)
    MDS_BAD(mode, (ht_mds_mode)2, "mode");
    MDS_BAD(mode, (ht_mds_mode)-1, "mode");
    MDS_BAD(bounds, (ht_mds_bounds)2, "bounds");
    MDS_BAD(size_tol, NAN, "size_tol");
    MDS_BAD(size_tol, INFINITY, "size_tol");
    MDS_BAD(size_tol, -1.0, "size_tol");
    MDS_BAD(f_tol, NAN, "f_tol");
    MDS_BAD(f_tol, INFINITY, "f_tol");
    MDS_BAD(f_tol, -1.0, "f_tol");
    MDS_BAD(f_target, NAN, "f_target");
    MDS_BAD(mu, NAN, "mu");
    MDS_BAD(mu, INFINITY, "mu");
    MDS_BAD(mu, 1.0, "mu");
    MDS_BAD(theta, NAN, "theta");
    MDS_BAD(theta, INFINITY, "theta");
    MDS_BAD(theta, 0.0, "theta");
    MDS_BAD(theta, 1.0, "theta");
    MDS_BAD(max_evaluations, 2, "max_evaluations"); /* < n + 1 = 3 */
#undef MDS_BAD
    ht_mds_options_default(&o);
    o.max_evaluations = 3;
    assert_int_equal(HT_OK, ht_mds_minimize(&prob, x0, steps, &o, NULL, 0, xb, NULL, err,
                                            sizeof err));
}

static void test_mds_minimize_simplex_sweep(void **state)
{
    (void)state;
    char err[ERR_LEN];
    double sx[6] = {1, 1, 1.5, 1, 1, 1.5}, xb[2];
    ht_mds_problem prob = {2, sphere, NULL, NULL, NULL};
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "prob",
                ht_mds_minimize_simplex(NULL, sx, NULL, NULL, 0, xb, NULL, err, sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "simplex",
                ht_mds_minimize_simplex(&prob, NULL, NULL, NULL, 0, xb, NULL, err,
                                        sizeof err));
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "x_best",
                ht_mds_minimize_simplex(&prob, sx, NULL, NULL, 0, NULL, NULL, err,
                                        sizeof err));
    ht_mds_problem p = prob;
    p.n = 0;
    EXPECT_FAIL(HT_ERR_INVALID_ARG, "n",
                ht_mds_minimize_simplex(&p, sx, NULL, NULL, 0, xb, NULL, err, sizeof err));
    const double bad[] = {NAN, INFINITY, -INFINITY};
    for (size_t i = 0; i < 3; i++) {
        double s[6];
        memcpy(s, sx, sizeof s);
        s[5] = bad[i];
        assert_int_equal(HT_ERR_INVALID_ARG,
                         ht_mds_minimize_simplex(&prob, s, NULL, NULL, 0, xb, NULL, err,
                                                 sizeof err));
        assert_true(strlen(err) > 0);
    }
    /* collinear (degenerate) simplex */
    double deg[6] = {0, 0, 1, 1, 2, 2};
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_mds_minimize_simplex(&prob, deg, NULL, NULL, 0, xb, NULL, err,
                                             sizeof err));
    assert_true(strlen(err) > 0);
    /* vertex outside the box */
    double lo[2] = {0, 0}, hi[2] = {1.2, 1.2};
    p = prob;
    p.lower = lo;
    p.upper = hi;
    EXPECT_FAIL(HT_ERR_INFEASIBLE, "",
                ht_mds_minimize_simplex(&p, sx, NULL, NULL, 0, xb, NULL, err, sizeof err));
    assert_true(strlen(err) > 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_status_names_never_null_out_of_range),
        cmocka_unit_test(test_name_lookups_out_of_range_are_null),
        cmocka_unit_test(test_void_functions_accept_null),
        cmocka_unit_test(test_mds_workspace_size_zero_and_overflow),
        cmocka_unit_test(test_camera_check_sweep),
        cmocka_unit_test(test_hand_shape_check_sweep),
        cmocka_unit_test(test_options_check_rejects_nonfinite_fields),
        cmocka_unit_test(test_options_check_rejects_out_of_range_counts),
        cmocka_unit_test(test_pose_keypoints_misuse),
        cmocka_unit_test(test_depth_png_misuse),
        cmocka_unit_test(test_depth_to_points_misuse),
        cmocka_unit_test(test_camera_json_misuse),
        cmocka_unit_test(test_hand_shape_json_misuse),
        cmocka_unit_test(test_csv_misuse),
        cmocka_unit_test(test_tracker_create_sweep),
        cmocka_unit_test(test_tracker_calls_reject_null_handle),
        cmocka_unit_test(test_tracker_calls_reject_null_pointers_and_zero_counts),
        cmocka_unit_test(test_tracker_calls_reject_nonfinite_poses),
        cmocka_unit_test(test_distance_volume_nonfinite_points_and_small_buffer),
        cmocka_unit_test(test_mds_minimize_sweep),
        cmocka_unit_test(test_mds_options_sweep),
        cmocka_unit_test(test_mds_minimize_simplex_sweep),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
