/* ht_initialize() through the public API: frames rendered here at poses the
 * initialisation is not told, found from the frame alone. */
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


/* A tracker with the default options and the depth of n hands (n images,
 * malloc'd) rendered by it. */
static uint16_t *render_hands(const ht_camera *cam, const ht_pose *truth, size_t n,
                              ht_tracker **t)
{
    assert_int_equal(HT_OK, ht_tracker_create(cam, NULL, NULL, t));
    uint16_t *depth = malloc(n * (size_t)cam->width * cam->height * sizeof *depth);
    assert_non_null(depth);
    assert_int_equal(HT_OK, ht_render_depth(*t, truth, n, depth));
    return depth;
}

/* Three hands: spread and facing the camera; moved, turned in the image
 * plane and with two fingers bent; turned 0.5 rad away about the vertical.
 * Measured: largest keypoint errors of 0.29, 0.55 and 2.04 mm. */
static void test_initialisation_finds_the_pose_alone(void **state)
{
    (void)state;
    ht_camera cam;
    ht_camera_default(&cam);
    ht_pose truth[3];
    for (int i = 0; i < 3; i++)
        ht_pose_default(&truth[i]);
    truth[0].p[HT_PALM_TZ] = 480;
    truth[0].p[HT_INDEX_MCP_ABD] = 0.15;
    truth[0].p[HT_LITTLE_MCP_ABD] = -0.3;
    truth[0].p[HT_THUMB_CMC_ABD] = 0.3;
    truth[1].p[HT_PALM_TZ] = 520;
    truth[1].p[HT_PALM_TX] = 20;
    truth[1].p[HT_PALM_RZ] = 0.4;
    truth[1].p[HT_MIDDLE_PIP_FLEX] = 0.5;
    truth[1].p[HT_RING_PIP_FLEX] = 0.5;
    truth[2].p[HT_PALM_TZ] = 450;
    truth[2].p[HT_PALM_RY] = 0.5;
    truth[2].p[HT_PALM_RZ] = -0.3;
    ht_tracker *t = NULL;
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *depth = render_hands(&cam, truth, 3, &t);
    for (int i = 0; i < 3; i++) {
        ht_pose found;
        ht_pose_default(&found);
        ht_init_stats st;
        ht_status s = ht_initialize(t, depth + (size_t)i * npix, &found, &st);
        if (s != HT_OK)
            fail_msg("%s", ht_tracker_last_error(t));
        const double e = ts_max_keypoint_error_mm(&found, &truth[i]);
        print_message("hand %d: largest keypoint error %.2f mm; %zu hypotheses, %zu refined, "
                      "cost %.2f, %.1f s\n", i, e, st.hypotheses, st.refined, st.cost, st.time_s);
        assert_true(e < 5.0);
        assert_true(st.hypotheses == 1200 && st.refined == 8);
        assert_true(st.hand_pixels > 3000 && isfinite(st.cost) && st.cost < 2.0);
        /* tracking goes on from it */
        assert_int_equal(HT_OK, ht_track_frame(t, depth + (size_t)i * npix, &found, NULL));
        assert_true(ts_max_keypoint_error_mm(&found, &truth[i]) < 5.0);
    }
    free(depth);
    ht_tracker_destroy(t);
}

/* Three of tools/init_experiment.py's random hands (seed 13, frames 1, 9
 * and 11, rounded to 0.01): every finger bent its own way, the palm
 * turned by 8-13 degrees. The four finger sets alone, refined by the
 * tracker's steps, ended 15-21 mm off on average (the code before the
 * finger sweeps); the sweeps find them. Measured here: largest keypoint
 * errors of 3.7, 4.4 and 3.5 mm (OSMesa), bound 6 mm. */
static void test_initialisation_finds_bent_fingers(void **state)
{
    (void)state;
    static const double p[3][HT_POSE_DOF] = {
        {4.02, 17.79, 510.55, 0.16, -0.10, 0.14, 0.33, -0.13, 0.44, 0.27, 0.07, 0.25, 0.75,
         0.38, 0.70, -0.01, 0.14, 0.51, 0.72, 0.08, 0.63, 0.78, 0.91, 0.12, 0.42, 0.22},
        {15.70, -29.51, 503.21, 0.02, 0.01, -0.01, 0.24, 0.23, 0.46, 0.08, 0.05, 0.24, 0.55,
         0.35, 0.15, 0.00, 0.76, 0.75, 0.38, -0.16, 0.86, 0.26, 0.69, 0.08, 1.10, 0.14},
        {-23.08, 15.61, 405.45, -0.13, 0.01, -0.01, 0.41, 0.30, 0.23, 0.35, 0.46, -0.14, 1.06,
         0.35, 0.64, -0.14, 1.00, 0.59, 0.24, 0.14, 1.00, 0.39, 0.27, 0.10, 0.01, 0.80}};
    ht_camera cam;
    ht_camera_default(&cam);
    ht_pose truth[3];
    for (int i = 0; i < 3; i++)
        memcpy(truth[i].p, p[i], sizeof p[i]);
    ht_tracker *t = NULL;
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *depth = render_hands(&cam, truth, 3, &t);
    for (int i = 0; i < 3; i++) {
        ht_pose found;
        ht_init_stats st;
        if (ht_initialize(t, depth + (size_t)i * npix, &found, &st) != HT_OK)
            fail_msg("%s", ht_tracker_last_error(t));
        const double e = ts_max_keypoint_error_mm(&found, &truth[i]);
        print_message("bent hand %d: largest keypoint error %.2f mm, cost %.2f, %.1f s\n", i, e,
                      st.cost, st.time_s);
        assert_true(e < 6.0);
    }
    free(depth);
    ht_tracker_destroy(t);
}

/* A hand that leaves the view for 10 frames and comes back 150 mm away is
 * re-acquired on the first frame it is back (nothing is near the last
 * pose: the tracker re-initialises), and a frame without hand keeps the
 * pose as before. */
static void test_a_hand_that_leaves_and_comes_back_elsewhere(void **state)
{
    (void)state;
    ht_camera cam;
    ht_camera_default(&cam);
    ht_pose before, after;
    ht_pose_default(&before);
    before.p[HT_PALM_TZ] = 480;
    before.p[HT_PALM_TX] = -60;
    before.p[HT_INDEX_MCP_ABD] = 0.15;
    before.p[HT_LITTLE_MCP_ABD] = -0.3;
    after = before;
    after.p[HT_PALM_TX] += 150;
    after.p[HT_PALM_RZ] = 0.3;
    ht_tracker *t = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&cam, NULL, NULL, &t));
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *a = malloc(npix * sizeof *a), *b = malloc(npix * sizeof *b);
    uint16_t *none = calloc(npix, sizeof *none);
    assert_int_equal(HT_OK, ht_render_depth(t, &before, 1, a));
    assert_int_equal(HT_OK, ht_render_depth(t, &after, 1, b));
    ht_pose pose = before;
    ht_frame_stats st;
    for (int i = 0; i < 3; i++) {
        assert_int_equal(HT_OK, ht_track_frame(t, a, &pose, &st));
        assert_int_equal(0, st.reinitialized);
        assert_true(st.coverage_data > 0.95 && st.coverage_model > 0.95);
    }
    for (int i = 0; i < 10; i++) {
        const ht_pose kept = pose;
        assert_int_equal(HT_ERR_NO_HAND, ht_track_frame(t, none, &pose, &st));
        assert_memory_equal(&pose, &kept, sizeof pose);
    }
    assert_int_equal(HT_OK, ht_track_frame(t, b, &pose, &st));
    const double e = ts_max_keypoint_error_mm(&pose, &after);
    print_message("back 150 mm away: re-initialised %d, largest keypoint error %.2f mm, "
                  "coverage %.3f / %.3f\n", st.reinitialized, e, st.coverage_data,
                  st.coverage_model);
    assert_int_equal(1, st.reinitialized);
    assert_true(e < 5.0);
    /* with re-initialisation off, the same return is not found */
    ht_options o;
    ht_options_default(&o);
    o.reinit_below = 0;
    ht_tracker *t2 = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&cam, NULL, &o, &t2));
    pose = before;
    assert_int_equal(HT_OK, ht_track_frame(t2, a, &pose, &st));
    const ht_status s2 = ht_track_frame(t2, b, &pose, &st);
    print_message("without re-initialisation: %s, largest keypoint error %.1f mm\n",
                  ht_status_name(s2), ts_max_keypoint_error_mm(&pose, &after));
    assert_true(s2 == HT_ERR_NO_HAND || ts_max_keypoint_error_mm(&pose, &after) > 20.0);
    ht_tracker_destroy(t2);
    free(a);
    free(b);
    free(none);
    ht_tracker_destroy(t);
}

/* pose's depth (rendered by t) with a forearm drawn on: a strip 56 mm wide
 * from the wrist keypoint away from the middle finger's knuckle, down to the
 * image's edge, leaving the camera 0.4 mm a pixel, joined to the palm's
 * depth where it starts; nearer surfaces win. */
static void add_forearm(const ht_camera *cam, const ht_pose *pose, uint16_t *depth)
{
    double kp[HT_NUM_KEYPOINTS * 3];
    assert_int_equal(HT_OK, ht_pose_keypoints(NULL, pose, kp));
    const double *w = &kp[0], *m = &kp[9 * 3]; /* wrist, middle_mcp */
    const double uw = cam->fx * w[0] / w[2] + cam->cx, vw = cam->fy * w[1] / w[2] + cam->cy;
    const double um = cam->fx * m[0] / m[2] + cam->cx, vm = cam->fy * m[1] / m[2] + cam->cy;
    double du = uw - um, dv = vw - vm;
    const double n = sqrt(du * du + dv * dv);
    du /= n;
    dv /= n;
    const double half_px = 28.0 * cam->fx / w[2];
    /* the palm's depth where the strip starts, or the wrist's behind it */
    double z0 = w[2] - 10.0;
    const int u0 = (int)lrint(uw - 3 * du), v0 = (int)lrint(vw - 3 * dv);
    if (u0 >= 0 && v0 >= 0 && u0 < cam->width && v0 < cam->height &&
        depth[(size_t)v0 * cam->width + u0])
        z0 = depth[(size_t)v0 * cam->width + u0];
    for (double s = -3; s < cam->width + cam->height; s += 0.5)
        for (double q = -half_px; q <= half_px; q += 0.5) {
            const int u = (int)lrint(uw + s * du - q * dv), v = (int)lrint(vw + s * dv + q * du);
            if (u < 0 || v < 0 || u >= cam->width || v >= cam->height)
                continue;
            const uint16_t z = (uint16_t)lrint(z0 + 0.4 * fmax(0.0, s));
            uint16_t *d = &depth[(size_t)v * cam->width + u];
            if (*d == 0 || *d > z)
                *d = z;
        }
}

/* The angle (degrees) between a's and b's wrist-to-middle-knuckle axes. */
static double axis_angle_deg(const ht_pose *a, const ht_pose *b)
{
    double ka[HT_NUM_KEYPOINTS * 3], kb[HT_NUM_KEYPOINTS * 3];
    assert_int_equal(HT_OK, ht_pose_keypoints(NULL, a, ka));
    assert_int_equal(HT_OK, ht_pose_keypoints(NULL, b, kb));
    double dot = 0, na = 0, nb = 0;
    for (int k = 0; k < 3; k++) {
        const double x = ka[27 + k] - ka[k], y = kb[27 + k] - kb[k];
        dot += x * y;
        na += x * x;
        nb += y * y;
    }
    return acos(fmax(-1.0, fmin(1.0, dot / sqrt(na * nb)))) * 180.0 / 3.14159265358979;
}

/* A fist seen from the front has no telling end by its shape; with its
 * forearm in view the segmentation cuts the forearm off (forearm_pixels:
 * exactly the drawn pixels it did not keep) and the hypotheses come from
 * the fingers' end alone (600, not 1200, and 6 palms refined, not 8);
 * without the forearm, from both. The model's own frames have no
 * forearm. Measured: the axis 8.6 degrees off without the forearm, 6.9
 * with it; the largest
 * keypoint error 14 mm without the forearm, 34 mm with it (the model slides
 * down over the 45 mm of forearm the segmentation keeps, which it does
 * not have: docs/benchmarks.md, "With no pose given"). */
static ht_pose a_fist(void)
{
    ht_pose p;
    ht_pose_default(&p);
    p.p[HT_PALM_TZ] = 480;
    p.p[HT_PALM_RZ] = 0.3;
    for (int f = HT_INDEX; f <= HT_LITTLE; f++) {
        p.p[HT_FINGER_PARAM(f) + 0] = 1.2;
        p.p[HT_FINGER_PARAM(f) + 2] = 1.3;
        p.p[HT_FINGER_PARAM(f) + 3] = 0.9;
    }
    p.p[HT_THUMB_CMC_FLEX] = 0.5;
    p.p[HT_THUMB_MCP_FLEX] = 0.5;
    return p;
}

/* The default camera, a_fist() and its depth rendered by a new tracker. */
static uint16_t *render_a_fist(ht_camera *cam, ht_pose *truth, ht_tracker **t)
{
    ht_camera_default(cam);
    *truth = a_fist();
    return render_hands(cam, truth, 1, t);
}

static void test_a_forearm_tells_the_fingers_end(void **state)
{
    (void)state;
    ht_camera cam;
    ht_pose truth;
    ht_tracker *t = NULL;
    uint16_t *depth = render_a_fist(&cam, &truth, &t);
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *arm = malloc(npix * sizeof *arm), *hand = malloc(npix * sizeof *hand);
    assert_non_null(arm);
    assert_non_null(hand);
    memcpy(arm, depth, npix * sizeof *arm);
    add_forearm(&cam, &truth, arm);
    ht_segment_info info;
    assert_int_equal(HT_OK, ht_segment_hand(&cam, depth, NULL, hand, &info, NULL, 0));
    assert_int_equal(0, info.forearm_pixels);
    assert_int_equal(HT_OK, ht_segment_hand(&cam, arm, NULL, hand, &info, NULL, 0));
    size_t drawn = 0, kept = 0;
    for (size_t i = 0; i < npix; i++) {
        drawn += arm[i] > 0;
        kept += hand[i] > 0;
    }
    assert_int_equal(kept, info.pixels);
    assert_int_equal(drawn - kept, info.forearm_pixels);
    assert_true(info.forearm_pixels > 1000);
    const uint16_t *frames[2] = {depth, arm};
    for (int k = 0; k < 2; k++) {
        ht_pose found;
        ht_init_stats st;
        if (ht_initialize(t, frames[k], &found, &st) != HT_OK)
            fail_msg("%s", ht_tracker_last_error(t));
        const double e = ts_max_keypoint_error_mm(&found, &truth);
        const double turn = axis_angle_deg(&found, &truth);
        print_message("fist %s its forearm: %zu hypotheses, %zu refined, wrist-to-knuckle "
                      "axis %.1f deg off, largest keypoint error %.2f mm, cost %.2f, %.1f s\n",
                      k ? "with" : "without", st.hypotheses, st.refined, turn, e, st.cost,
                      st.time_s);
        assert_int_equal(k ? 600 : 1200, st.hypotheses);
        assert_int_equal(k ? 6 : 8, st.refined);
        assert_true(turn < 20.0); /* the fingers at their own end */
    }
    free(arm);
    free(hand);
    free(depth);
    ht_tracker_destroy(t);
}

/* options.segment_frame: the tracker finds the hand in the whole frame and
 * tracks that, exactly as it tracks the frame segmented beforehand, and
 * its re-initialisation sees the whole frame (the forearm's end): a fist
 * 200 mm from the previous pose is re-initialised to exactly
 * ht_initialize()'s pose on the whole frame (600 hypotheses), not to its
 * pose on the segmented frame (1200: on this frame they differ in their
 * last bits only, which is enough to tell them apart). */
static void test_segment_frame_tracks_the_hand_and_reinitialises_on_the_frame(void **state)
{
    (void)state;
    ht_camera cam;
    ht_pose truth;
    ht_tracker *t = NULL;
    uint16_t *raw = render_a_fist(&cam, &truth, &t);
    const size_t npix = (size_t)cam.width * cam.height;
    add_forearm(&cam, &truth, raw);
    for (size_t i = 0; i < npix; i++)
        if (!raw[i])
            raw[i] = 900; /* a body behind */
    uint16_t *hand = malloc(npix * sizeof *hand);
    assert_non_null(hand);
    assert_int_equal(HT_OK, ht_segment_hand(&cam, raw, NULL, hand, NULL, NULL, 0));
    ht_options o;
    ht_options_default(&o);
    o.segment_frame = 1;
    ht_tracker *ts = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&cam, NULL, &o, &ts));
    /* from the true pose: the same pose and points as on the segmented frame */
    ht_pose a = truth, b = truth, c = truth;
    ht_frame_stats sa, sb, sc;
    assert_int_equal(HT_OK, ht_track_frame(t, raw, &a, &sa));
    assert_int_equal(HT_OK, ht_track_frame(ts, raw, &b, &sb));
    assert_int_equal(HT_OK, ht_tracker_set_history(t, NULL, 0));
    assert_int_equal(HT_OK, ht_track_frame(t, hand, &c, &sc));
    print_message("observed points: the whole frame %zu, segment_frame %zu, segmented before "
                  "%zu\n", sa.observed_points, sb.observed_points, sc.observed_points);
    assert_memory_equal(&b, &c, sizeof b);
    assert_int_equal(sb.observed_points, sc.observed_points);
    assert_true(sa.observed_points > sb.observed_points + 100); /* the forearm leaks in */
    /* from 200 mm away: nothing near, re-initialised on the whole frame */
    ht_pose far = truth;
    far.p[HT_PALM_TX] += 200;
    assert_int_equal(HT_OK, ht_tracker_set_history(ts, NULL, 0));
    assert_int_equal(HT_OK, ht_track_frame(ts, raw, &far, &sb));
    assert_int_equal(1, sb.reinitialized);
    ht_pose on_raw, on_hand;
    ht_init_stats ir, ih;
    assert_int_equal(HT_OK, ht_initialize(t, raw, &on_raw, &ir));
    assert_int_equal(HT_OK, ht_initialize(t, hand, &on_hand, &ih));
    print_message("re-initialised: %.2f mm from ht_initialize() on the frame (%zu hypotheses), "
                  "%.2f mm from it on the segmented frame (%zu)\n",
                  ts_max_keypoint_error_mm(&far, &on_raw), ir.hypotheses,
                  ts_max_keypoint_error_mm(&far, &on_hand), ih.hypotheses);
    assert_int_equal(600, ir.hypotheses);
    assert_int_equal(1200, ih.hypotheses);
    assert_memory_equal(&far, &on_raw, sizeof far);
    assert_memory_not_equal(&on_raw, &on_hand, sizeof on_raw); /* so the test can tell */
    /* a frame with nothing hand-sized in range is a frame without hand */
    for (size_t i = 0; i < npix; i++)
        raw[i] = 3000;
    ht_pose kept = far;
    assert_int_equal(HT_ERR_NO_HAND, ht_track_frame(ts, raw, &far, &sb));
    assert_memory_equal(&far, &kept, sizeof far);
    free(hand);
    free(raw);
    ht_tracker_destroy(ts);
    ht_tracker_destroy(t);
}

static void test_initialisation_without_a_hand_and_misuse(void **state)
{
    (void)state;
    ht_camera cam;
    ht_camera_default(&cam);
    ht_tracker *t = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&cam, NULL, NULL, &t));
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *depth = calloc(npix, sizeof *depth);
    ht_pose p, before;
    ht_pose_default(&p);
    before = p;
    assert_int_equal(HT_ERR_NO_HAND, ht_initialize(t, depth, &p, NULL));
    assert_non_null(strstr(ht_tracker_last_error(t), "no hand"));
    assert_memory_equal(&p, &before, sizeof p);
    for (size_t i = 0; i < npix; i++)
        depth[i] = 3000; /* a wall beyond the range */
    assert_int_equal(HT_ERR_NO_HAND, ht_initialize(t, depth, &p, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_initialize(NULL, depth, &p, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_initialize(t, NULL, &p, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_initialize(t, depth, NULL, NULL));
    free(depth);
    ht_tracker_destroy(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_initialisation_finds_the_pose_alone),
        cmocka_unit_test(test_initialisation_finds_bent_fingers),
        cmocka_unit_test(test_a_hand_that_leaves_and_comes_back_elsewhere),
        cmocka_unit_test(test_a_forearm_tells_the_fingers_end),
        cmocka_unit_test(test_segment_frame_tracks_the_hand_and_reinitialises_on_the_frame),
        cmocka_unit_test(test_initialisation_without_a_hand_and_misuse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
