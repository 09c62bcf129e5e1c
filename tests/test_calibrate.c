/* ht_calibrate_shape() through the public API: frames rendered here with a
 * hand that differs from the tracker's model (7% larger, palm 10% wider,
 * fingers 15% thicker), at three poses given to the calibration. */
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

enum { FRAMES = 3 };

typedef struct fixture {
    ht_camera cam;
    ht_hand_shape truth;
    ht_pose poses[FRAMES];
    uint16_t *depth; /* FRAMES images */
    double kp[FRAMES][HT_NUM_KEYPOINTS * 3];
} fixture;

static void true_shape(ht_hand_shape *s)
{
    ht_hand_shape_default(s);
    s->scale = 1.07;
    s->palm_width_mm *= 1.10;
    for (int f = 0; f < HT_NUM_FINGERS; f++) {
        s->finger_base_mm[f][0] *= 1.10;
        for (int k = 0; k < 4; k++)
            s->finger_radius_mm[f][k] *= 1.15;
    }
}

static int setup(void **state)
{
    fixture *fx = calloc(1, sizeof *fx);
    if (!fx)
        return -1;
    ht_camera_default(&fx->cam);
    true_shape(&fx->truth);
    for (int i = 0; i < FRAMES; i++)
        ht_pose_default(&fx->poses[i]);
    ht_pose *p = fx->poses;
    p[0].p[HT_PALM_TZ] = 480;
    p[0].p[HT_INDEX_MCP_ABD] = 0.15;
    p[0].p[HT_LITTLE_MCP_ABD] = -0.2;
    p[0].p[HT_THUMB_CMC_ABD] = 0.3;
    p[1].p[HT_PALM_TZ] = 500;
    p[1].p[HT_PALM_TX] = 10;
    p[1].p[HT_PALM_RX] = 0.2;
    p[1].p[HT_MIDDLE_MCP_FLEX] = 0.6;
    p[1].p[HT_MIDDLE_PIP_FLEX] = 0.8;
    p[1].p[HT_RING_MCP_FLEX] = 0.5;
    p[2].p[HT_PALM_TZ] = 460;
    p[2].p[HT_PALM_TY] = -10;
    p[2].p[HT_PALM_RY] = 0.3;
    p[2].p[HT_INDEX_PIP_FLEX] = 0.5;
    p[2].p[HT_THUMB_MCP_FLEX] = 0.4;
    p[2].p[HT_LITTLE_MCP_FLEX] = 0.7;
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    fx->depth = malloc(FRAMES * npix * sizeof *fx->depth);
    ht_tracker *t = NULL;
    if (!fx->depth || ht_tracker_create(&fx->cam, &fx->truth, NULL, &t) != HT_OK ||
        ht_render_depth(t, fx->poses, FRAMES, fx->depth) != HT_OK) {
        ht_tracker_destroy(t);
        free(fx->depth);
        free(fx);
        return -1;
    }
    ht_tracker_destroy(t);
    for (int i = 0; i < FRAMES; i++)
        ht_pose_keypoints(&fx->truth, &fx->poses[i], fx->kp[i]);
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

/* Mean keypoint distance (mm) of shape s at poses p to the truth's. */
static double keypoint_error(const fixture *fx, const ht_hand_shape *s, const ht_pose *p)
{
    double sum = 0;
    for (int i = 0; i < FRAMES; i++) {
        double kp[HT_NUM_KEYPOINTS * 3];
        assert_int_equal(HT_OK, ht_pose_keypoints(s, &p[i], kp));
        for (int k = 0; k < HT_NUM_KEYPOINTS; k++) {
            const double dx = kp[3 * k] - fx->kp[i][3 * k];
            const double dy = kp[3 * k + 1] - fx->kp[i][3 * k + 1];
            const double dz = kp[3 * k + 2] - fx->kp[i][3 * k + 2];
            sum += sqrt(dx * dx + dy * dy + dz * dz);
        }
    }
    return sum / (FRAMES * HT_NUM_KEYPOINTS);
}

static double mean_radius_mm(const ht_hand_shape *s)
{
    double r = 0;
    for (int f = 0; f < HT_NUM_FINGERS; f++)
        for (int k = 0; k < 4; k++)
            r += s->finger_radius_mm[f][k];
    return s->scale * r / (4 * HT_NUM_FINGERS);
}

static void frames_of(const fixture *fx, const uint16_t *frames[FRAMES])
{
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    for (int i = 0; i < FRAMES; i++)
        frames[i] = fx->depth + (size_t)i * npix;
}

/* From the default hand and the poses that tracking with it finds, the
 * fitted hand comes close to the true one: measured, keypoints 8.65 -> 1.90
 * mm, palm width 96.5 mm (true 100.0), mean finger radius 10.08 mm (true
 * 10.61), the two-sided cost 6.98 -> 2.03 mm. The bounds leave that much
 * again on each; a calibration that fits nothing, skips the radii or skips
 * the rounds' pose steps (palm width 91.7 mm) misses them. */
static void test_calibration_finds_a_larger_hand(void **state)
{
    const fixture *fx = *state;
    ht_tracker *t = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&fx->cam, NULL, NULL, &t));
    ht_hand_shape start, fit, in_tracker;
    ht_hand_shape_default(&start);
    /* the poses as tracking with the default hand finds them */
    ht_pose poses[FRAMES];
    const uint16_t *frames[FRAMES];
    frames_of(fx, frames);
    for (int i = 0; i < FRAMES; i++) {
        poses[i] = fx->poses[i];
        assert_int_equal(HT_OK, ht_track_frame(t, frames[i], &poses[i], NULL));
    }
    const double before = keypoint_error(fx, &start, poses);
    ht_calibrate_stats st;
    ht_status s = ht_calibrate_shape(t, frames, FRAMES, poses, NULL, &fit, &st);
    if (s != HT_OK)
        fail_msg("%s", ht_tracker_last_error(t));
    const double after = keypoint_error(fx, &fit, poses);
    print_message("keypoints %.2f -> %.2f mm; cost %.3f -> %.3f; scale %.4f, palm width %.1f "
                  "mm (true %.1f), mean radius %.2f mm (true %.2f); %zu shapes, %.1f s\n",
                  before, after, st.cost_start, st.cost_end, fit.scale,
                  fit.scale * fit.palm_width_mm, fx->truth.scale * fx->truth.palm_width_mm,
                  mean_radius_mm(&fit), mean_radius_mm(&fx->truth), st.evaluations, st.time_s);
    assert_true(before > 5.0);
    assert_true(after < 3.5);
    assert_true(st.cost_end < 0.5 * st.cost_start);
    const double w = fit.scale * fit.palm_width_mm, w_true = fx->truth.scale * fx->truth.palm_width_mm;
    assert_true(fabs(w - w_true) < 0.05 * w_true);
    assert_true(fabs(mean_radius_mm(&fit) - mean_radius_mm(&fx->truth)) <
                0.08 * mean_radius_mm(&fx->truth));
    assert_int_equal(st.rounds, 3);
    assert_true(st.evaluations > 100);
    /* the tracker now uses the fitted shape */
    assert_int_equal(HT_OK, ht_tracker_get_shape(t, &in_tracker));
    assert_memory_equal(&in_tracker, &fit, sizeof fit);
    ht_tracker_destroy(t);
}

/* From the true shape the calibration stays there (measured: every
 * dimension to 0.1%, keypoints 0.11 mm). */
static void test_calibration_keeps_the_right_shape(void **state)
{
    const fixture *fx = *state;
    ht_tracker *t = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&fx->cam, &fx->truth, NULL, &t));
    ht_pose poses[FRAMES];
    memcpy(poses, fx->poses, sizeof poses);
    const uint16_t *frames[FRAMES];
    frames_of(fx, frames);
    ht_hand_shape fit;
    assert_int_equal(HT_OK, ht_calibrate_shape(t, frames, FRAMES, poses, NULL, &fit, NULL));
    const ht_hand_shape *tr = &fx->truth;
    assert_true(fabs(fit.scale - tr->scale) < 0.01 * tr->scale);
    assert_true(fabs(fit.scale * fit.palm_width_mm - tr->scale * tr->palm_width_mm) <
                0.01 * tr->scale * tr->palm_width_mm);
    assert_true(fabs(mean_radius_mm(&fit) - mean_radius_mm(tr)) < 0.01 * mean_radius_mm(tr));
    assert_true(keypoint_error(fx, &fit, poses) < 0.5);
    ht_tracker_destroy(t);
}

/* design.md: calibration scores by FD whatever the tracking cost: trackers
 * made with F, the silhouette or FD give the same shape, poses and costs,
 * bit for bit (a short calibration: one round, few evaluations). */
static void test_calibration_scores_by_fd_whatever_the_tracking_cost(void **state)
{
    const fixture *fx = *state;
    const uint16_t *frames[FRAMES];
    frames_of(fx, frames);
    ht_calibrate_options co;
    ht_calibrate_options_default(&co);
    co.rounds = 1;
    co.max_evals = 40;
    const ht_cost costs[3] = {HT_COST_FD, HT_COST_F_TRILINEAR, HT_COST_SILHOUETTE};
    ht_hand_shape fit[3];
    ht_pose poses[3][FRAMES];
    ht_calibrate_stats st[3];
    for (int k = 0; k < 3; k++) {
        ht_options o;
        ht_options_default(&o);
        o.cost = costs[k];
        ht_tracker *t = NULL;
        assert_int_equal(HT_OK, ht_tracker_create(&fx->cam, NULL, &o, &t));
        memcpy(poses[k], fx->poses, sizeof poses[k]);
        assert_int_equal(HT_OK,
                         ht_calibrate_shape(t, frames, FRAMES, poses[k], &co, &fit[k], &st[k]));
        ht_tracker_destroy(t);
    }
    for (int k = 1; k < 3; k++) {
        assert_memory_equal(&fit[0], &fit[k], sizeof fit[0]);
        assert_memory_equal(poses[0], poses[k], sizeof poses[0]);
        assert_true(st[0].cost_start == st[k].cost_start && st[0].cost_end == st[k].cost_end);
    }
    /* and it did calibrate: the shape moved off the default */
    ht_hand_shape d;
    ht_hand_shape_default(&d);
    assert_true(fit[0].scale != d.scale);
}

/* Misuse is refused with exact statuses and the shape left as it was; a
 * frame with no hand near its pose is HT_ERR_NO_HAND, shape unchanged. */
static void test_calibration_misuse(void **state)
{
    const fixture *fx = *state;
    ht_tracker *t = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&fx->cam, NULL, NULL, &t));
    ht_pose poses[FRAMES];
    memcpy(poses, fx->poses, sizeof poses);
    const uint16_t *frames[FRAMES];
    frames_of(fx, frames);
    ht_hand_shape before, after;
    ht_tracker_get_shape(t, &before);
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_calibrate_shape(NULL, frames, FRAMES, poses, NULL, NULL, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_calibrate_shape(t, NULL, FRAMES, poses, NULL, NULL, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_calibrate_shape(t, frames, 0, poses, NULL, NULL, NULL));
    assert_non_null(strstr(ht_tracker_last_error(t), "no frame"));
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_calibrate_shape(t, frames, FRAMES, NULL, NULL, NULL, NULL));
    const uint16_t *with_null[2] = {frames[0], NULL};
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_calibrate_shape(t, with_null, 2, poses, NULL, NULL, NULL));
    assert_non_null(strstr(ht_tracker_last_error(t), "frame 1"));
    ht_calibrate_options o;
    const struct {
        int what;
        double v;
    } bad[] = {{0, 0}, {0, 16}, {1, 0}, {1, 101}, {2, 10}, {3, 0}, {3, NAN},
               {4, 0}, {4, 1.0}, {5, 1.0}, {5, INFINITY}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        ht_calibrate_options_default(&o);
        switch (bad[i].what) {
        case 0: o.params = (unsigned)bad[i].v; break;
        case 1: o.rounds = (int)bad[i].v; break;
        case 2: o.max_evals = (int)bad[i].v; break;
        case 3: o.step = bad[i].v; break;
        case 4: o.min_factor = bad[i].v; break;
        case 5: o.max_factor = bad[i].v; break;
        }
        assert_int_equal(HT_ERR_INVALID_ARG,
                         ht_calibrate_shape(t, frames, FRAMES, poses, &o, NULL, NULL));
        assert_non_null(strstr(ht_tracker_last_error(t), "options"));
    }
    /* a frame without hand: NO_HAND, the shape and the poses untouched */
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    uint16_t *empty = calloc(npix, sizeof *empty);
    const uint16_t *with_empty[2] = {frames[0], empty};
    assert_int_equal(HT_ERR_NO_HAND,
                     ht_calibrate_shape(t, with_empty, 2, poses, NULL, NULL, NULL));
    assert_memory_equal(poses, fx->poses, sizeof poses);
    ht_tracker_get_shape(t, &after);
    assert_memory_equal(&before, &after, sizeof before);
    /* the shape accessors */
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_get_shape(NULL, &after));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_get_shape(t, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_set_shape(NULL, &after));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_set_shape(t, NULL));
    after.scale = -1;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_tracker_set_shape(t, &after));
    assert_non_null(strstr(ht_tracker_last_error(t), "scale"));
    ht_tracker_get_shape(t, &after);
    assert_memory_equal(&before, &after, sizeof before);
    free(empty);
    ht_tracker_destroy(t);
}

/* The shape file round-trips bit for bit; a bad shape is not written. */
static void test_shape_json_round_trip(void **state)
{
    const fixture *fx = *state;
    char path[] = "/tmp/ht_shape_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    char err[512];
    ht_hand_shape s = fx->truth, back;
    s.finger_length_mm[HT_RING][1] = 27.123456789012345; /* all 17 digits matter */
    s.finger_base_mm[HT_THUMB][2] = -5.000000000000001;
    assert_int_equal(HT_OK, ht_hand_shape_write_json(path, &s, err, sizeof err));
    ht_hand_shape_default(&back);
    assert_int_equal(HT_OK, ht_hand_shape_read_json(path, &back, err, sizeof err));
    assert_memory_equal(&s, &back, sizeof s);
    s.palm_width_mm = NAN;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_hand_shape_write_json(path, &s, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_hand_shape_write_json(NULL, &back, err, sizeof err));
    assert_int_equal(HT_ERR_IO,
                     ht_hand_shape_write_json("/nonexistent-dir/x.json", &back, err, sizeof err));
    remove(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_calibration_finds_a_larger_hand),
        cmocka_unit_test(test_calibration_keeps_the_right_shape),
        cmocka_unit_test(test_calibration_scores_by_fd_whatever_the_tracking_cost),
        cmocka_unit_test(test_calibration_misuse),
        cmocka_unit_test(test_shape_json_round_trip),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
