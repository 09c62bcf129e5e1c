/* tk_frame_make_coarse() (tracker.h), white-box: the coarse frame's camera
 * against an independent render at full resolution, and its costs against
 * the full frame's; and ht_track_frame() on a large hand, which fits the
 * pose against such a frame (options.score_pixels, tk_pixel_step()).
 * Links the static library for the internal header. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "handtrack.h"
#include "track_seq.h"
#include "tracker.h"

enum { STEP = 2 };

static void hand_pose(ht_pose *p)
{
    ht_pose_default(p);
    p->p[HT_PALM_TX] = 12;
    p->p[HT_PALM_TY] = -8;
    p->p[HT_PALM_TZ] = 420;
    p->p[HT_PALM_RY] = 0.4;
    p->p[HT_INDEX_MCP_FLEX] = 0.5;
    p->p[HT_THUMB_CMC_ABD] = 0.4;
}

/* A tracker on the default camera *cam and the depth of hand_pose() *pose
 * rendered by it (malloc'd). */
static uint16_t *render_hand(ht_camera *cam, ht_tracker **t, ht_pose *pose)
{
    ht_camera_default(cam);
    assert_int_equal(HT_OK, ht_tracker_create(cam, NULL, NULL, t));
    hand_pose(pose);
    uint16_t *depth = malloc((size_t)cam->width * cam->height * sizeof *depth);
    assert_non_null(depth);
    assert_int_equal(HT_OK, ht_render_depth(*t, pose, 1, depth));
    return depth;
}

/* The coarse camera renders every STEP-th pixel of the full image: a
 * second tracker on tk_frame_camera()'s camera draws the pose, and its
 * depth must be the full render's at (STEP u, STEP v). A camera off by
 * half a coarse pixel (cx / STEP - 0.5) moves the model by one full pixel:
 * measured 94 of 1522 silhouette pixels changed and 283 depths off by more
 * than 1 mm, against none of either here. */
static void test_the_coarse_camera_samples_every_other_pixel(void **state)
{
    (void)state;
    ht_camera cam;
    ht_tracker *t = NULL, *tc = NULL;
    ht_pose pose;
    uint16_t *full = render_hand(&cam, &t, &pose);

    tk_frame *f = NULL;
    tk_frame *whole = NULL;
    assert_int_equal(HT_OK, tk_frame_make(t, HT_COST_FD, full, NULL, &whole));
    assert_int_equal(HT_ERR_INVALID_ARG, tk_frame_make_coarse(t, whole, 0, &f));
    assert_null(f);
    assert_int_equal(HT_OK, tk_frame_make_coarse(t, whole, STEP, &f));
    ht_camera cc;
    tk_frame_camera(f, &cc);
    assert_int_equal(cam.width / STEP, cc.width);
    assert_int_equal(cam.height / STEP, cc.height);

    assert_int_equal(HT_OK, ht_tracker_create(&cc, NULL, NULL, &tc));
    uint16_t *coarse = malloc((size_t)cc.width * cc.height * sizeof *coarse);
    assert_non_null(coarse);
    assert_int_equal(HT_OK, ht_render_depth(tc, &pose, 1, coarse));
    size_t hand = 0, differ = 0, depth_off = 0;
    for (int v = 0; v < cc.height; v++)
        for (int u = 0; u < cc.width; u++) {
            const uint16_t a = coarse[(size_t)v * cc.width + u];
            const uint16_t b = full[(size_t)(STEP * v) * cam.width + (size_t)(STEP * u)];
            hand += b > 0;
            differ += (a > 0) != (b > 0);
            depth_off += a > 0 && b > 0 && abs((int)a - (int)b) > 1;
        }
    assert_true(hand > 500);
    /* the same rays, up to float rounding at a grazing edge */
    assert_true(differ <= hand / 200);
    assert_int_equal(0, depth_off);
    free(coarse);
    tk_frame_destroy(f);
    tk_frame_destroy(whole);
    ht_tracker_destroy(tc);
    free(full);
    ht_tracker_destroy(t);
}

/* hand_pose() rendered, and the costs under `kind` of hand_pose() moved
 * as move(k, pose) says for k = 0 .. n - 1 (k = 0 unmoved, n at most 8),
 * against the frame itself (full) and its coarse frame at STEP
 * (coarse). */
static void costs_full_and_coarse(ht_cost kind, void (*move)(int k, ht_pose *p), int n,
                                  double *full, double *coarse)
{
    ht_camera cam;
    ht_tracker *t = NULL;
    ht_pose truth;
    uint16_t *depth = render_hand(&cam, &t, &truth);
    tk_frame *f = NULL, *fc = NULL;
    assert_int_equal(HT_OK, tk_frame_make(t, kind, depth, NULL, &f));
    assert_int_equal(HT_OK, tk_frame_make_coarse(t, f, STEP, &fc));
    hm_geometry geoms[8];
    ht_hand_shape shape;
    ht_tracker_get_shape(t, &shape);
    assert_true(n <= 8);
    for (int k = 0; k < n; k++) {
        ht_pose p = truth;
        move(k, &p);
        assert_int_equal(HT_OK, hm_geometry_of(&shape, &p, &geoms[k]));
    }
    assert_int_equal(HT_OK, tk_score(t, f, geoms, (size_t)n, full));
    assert_int_equal(HT_OK, tk_score(t, fc, geoms, (size_t)n, coarse));
    tk_frame_destroy(fc);
    tk_frame_destroy(f);
    free(depth);
    ht_tracker_destroy(t);
}

static void move_hand(int k, ht_pose *p)
{
    if (k == 1) p->p[HT_PALM_TX] += 6;
    if (k == 2) p->p[HT_PALM_TZ] += 10;
    if (k == 3) p->p[HT_PALM_RZ] += 0.2;
    if (k == 4) p->p[HT_INDEX_MCP_FLEX] += 0.6;
    if (k == 5) p->p[HT_THUMB_CMC_ABD] -= 0.5;
    if (k == 6) p->p[HT_PALM_TY] -= 15;
}

/* Against the coarse frame a pose costs about what it costs against the
 * frame itself (F's lookups in the same volume, the data term over a
 * quarter of the observed pixels): within 5% here (measured: at most 1.7%),
 * and the pose that made the frame is the cheapest on both. A data term
 * counted over the full frame's observed pixels would put about 3/4 tau
 * (19 mm) on every pose. */
static void test_coarse_costs_follow_the_full_frames(void **state)
{
    (void)state;
    enum { N = 7 };
    double full[N], coarse[N];
    costs_full_and_coarse(HT_COST_FD, move_hand, N, full, coarse);
    for (int k = 0; k < N; k++) {
        print_message("pose %d: full %.3f coarse %.3f\n", k, full[k], coarse[k]);
        assert_true(isfinite(full[k]) && isfinite(coarse[k]));
        assert_true(fabs(coarse[k] - full[k]) <= 0.05 * full[k]);
        if (k > 0) {
            assert_true(full[k] > full[0]);
            assert_true(coarse[k] > coarse[0]);
        }
    }
}

/* The step keeps at least score_pixels of the hand's pixels: the values
 * at each boundary, worked by hand (10000 / 2^2 = 2500, 22500 / 3^2 =
 * 2500), and the cap. */
static void test_pixel_step_keeps_score_pixels_of_the_hand(void **state)
{
    (void)state;
    const struct {
        size_t pixels;
        int score, step;
    } cases[] = {
        {0, 2500, 1},        {2937, 2500, 1},    {9999, 2500, 1},      {10000, 2500, 2},
        {12500, 2500, 2},    {22499, 2500, 2},   {22500, 2500, 3},     {39999, 2500, 3},
        {40000, 2500, 4},    {100, 0, 1},        {1000000, 0, 1},      {1000000, 1, 8},
        {64, 1, 8},          {63, 1, 7},         {3, 1, 1},            {4, 1, 2},
        {12500, 10000000, 1}, {400, 100, 2},     {899, 100, 2},        {900, 100, 3},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        const int got = tk_pixel_step(cases[c].pixels, cases[c].score);
        if (got != cases[c].step)
            print_error("%zu pixels, score_pixels %d: step %d, want %d\n", cases[c].pixels,
                        cases[c].score, got, cases[c].step);
        assert_int_equal(cases[c].step, got);
    }
}

/* A hand that fills a 640x480 frame (about 12000 pixels) is tracked on the
 * coarse frame: ht_track_frame()'s first frame (no prediction) gives, bit
 * for bit, the pose that tk_fit_pose() fits against tk_frame_make_coarse()
 * of the frame at the step that stats.pixel_step reports (2 here), and with
 * score_pixels 0 the pose fitted against the frame itself (step 1). Both
 * land on the truth. A tracker that fitted on the full frame whatever the
 * step, or sampled another step than it reports, fails the comparison. */
static void test_track_frame_fits_a_large_hand_on_the_coarse_frame(void **state)
{
    (void)state;
    ht_camera cam;
    ht_camera_default(&cam);
    cam.width = 640;
    cam.height = 480;
    cam.fx = cam.fy = 588;
    cam.cx = 320;
    cam.cy = 240;
    ht_pose truth, start;
    hand_pose(&truth);
    truth.p[HT_PALM_TZ] = 600;
    start = truth;
    start.p[HT_PALM_TX] += 3;
    start.p[HT_INDEX_MCP_FLEX] += 0.1;
    start.p[HT_MIDDLE_PIP_FLEX] += 0.1;
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *depth = malloc(npix * sizeof *depth);
    assert_non_null(depth);
    ht_pose tracked[2];
    for (int k = 0; k < 2; k++) {
        ht_options o;
        ht_options_default(&o);
        if (k == 1)
            o.score_pixels = 0;
        ht_tracker *t = NULL;
        assert_int_equal(HT_OK, ht_tracker_create(&cam, NULL, &o, &t));
        assert_int_equal(HT_OK, ht_render_depth(t, &truth, 1, depth));
        ht_frame_stats st;
        tracked[k] = start;
        assert_int_equal(HT_OK, ht_track_frame(t, depth, &tracked[k], &st));
        print_message("score_pixels %d: %zu observed pixels, step %d, keypoints within %.2f mm\n",
                      o.score_pixels, st.observed_points, st.pixel_step,
                      ts_max_keypoint_error_mm(&tracked[k], &truth));
        assert_true(st.observed_points > 10000 && st.observed_points < 22500);
        assert_int_equal(k == 0 ? 2 : 1, st.pixel_step);
        assert_int_equal(0, st.reinitialized);
        assert_true(ts_max_keypoint_error_mm(&tracked[k], &truth) < 3.0);

        /* the same fit through the internal frames */
        tk_frame *f = NULL, *fc = NULL;
        assert_int_equal(HT_OK, tk_frame_make(t, HT_COST_FD, depth, &start, &f));
        if (st.pixel_step > 1)
            assert_int_equal(HT_OK, tk_frame_make_coarse(t, f, st.pixel_step, &fc));
        ht_pose fitted = start;
        double cost = 0;
        assert_int_equal(HT_OK, tk_fit_pose(t, fc ? fc : f, &fitted, &cost));
        assert_memory_equal(&fitted, &tracked[k], sizeof fitted);
        assert_true(cost == st.cost);
        tk_frame_destroy(fc);
        tk_frame_destroy(f);
        ht_tracker_destroy(t);
    }
    assert_memory_not_equal(&tracked[0], &tracked[1], sizeof tracked[0]);
    free(depth);
}

/* The silhouette cost on a coarse frame compares with the coarse mask (its
 * own observed depth, made at the coarse camera): the pose that made the
 * frame costs nearly nothing there, and the moved poses (the palm 6 mm
 * aside, the index bent) more, as on the frame itself. */
static void test_the_silhouette_cost_on_a_coarse_frame(void **state)
{
    (void)state;
    enum { N = 5 };
    double full[N], coarse[N];
    costs_full_and_coarse(HT_COST_SILHOUETTE, move_hand, N, full, coarse);
    for (int k = 0; k < N; k++)
        print_message("silhouette, pose %d: full %.4f coarse %.4f\n", k, full[k], coarse[k]);
    assert_true(coarse[0] < 0.02 && full[0] < 0.02);
    assert_true(coarse[1] > coarse[0] + 0.05 && coarse[4] > coarse[0] + 0.02);
    for (int k = 1; k < N; k++)
        assert_true(fabs(coarse[k] - full[k]) < 0.05);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_coarse_camera_samples_every_other_pixel),
        cmocka_unit_test(test_coarse_costs_follow_the_full_frames),
        cmocka_unit_test(test_pixel_step_keeps_score_pixels_of_the_hand),
        cmocka_unit_test(test_track_frame_fits_a_large_hand_on_the_coarse_frame),
        cmocka_unit_test(test_the_silhouette_cost_on_a_coarse_frame),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
