/* ht_track_frame() and ht_evaluate_costs() through the public API, on a
 * short synthetic sequence rendered here: the middle, ring and little
 * fingers close over 10 frames while the palm drifts. */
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

enum { FRAMES = 10 };

typedef struct fixture {
    ht_camera cam;
    ht_pose truth[FRAMES];
    uint16_t *depth; /* FRAMES images */
} fixture;

static void truth_of_frame(int i, ht_pose *p)
{
    ht_pose_default(p);
    const double s = 0.2 + 0.05 * i; /* flexion grows 0.05 rad a frame */
    p->p[HT_PALM_TX] = 1.5 * i;
    p->p[HT_PALM_TZ] = 560.0 - 1.0 * i;
    p->p[HT_PALM_RX] = 0.15;
    p->p[HT_PALM_RZ] = 0.01 * i;
    for (int f = HT_MIDDLE; f <= HT_LITTLE; f++) {
        const int b = HT_FINGER_PARAM(f);
        p->p[b + 0] = 0.8 * s;
        p->p[b + 2] = 1.0 * s;
        p->p[b + 3] = 0.6 * s;
    }
    p->p[HT_INDEX_MCP_ABD] = 0.08;
}

static int setup(void **state)
{
    fixture *fx = calloc(1, sizeof *fx);
    if (!fx)
        return -1;
    ht_camera_default(&fx->cam);
    for (int i = 0; i < FRAMES; i++)
        truth_of_frame(i, &fx->truth[i]);
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    fx->depth = malloc(FRAMES * npix * sizeof *fx->depth);
    /* the frames from OSMesa's shaders (EGL's in a build without OSMesa:
     * the same bits), whatever the default renderer: the OpenCL runs below
     * then fit the ray caster's model to another renderer's frames */
    ht_options o;
    ht_options_default(&o);
    o.renderer = ht_renderer_built(HT_RENDERER_OSMESA) ? HT_RENDERER_OSMESA : HT_RENDERER_EGL;
    ht_tracker *t = NULL;
    if (!fx->depth || ht_tracker_create(&fx->cam, NULL, &o, &t) != HT_OK ||
        ht_render_depth(t, fx->truth, FRAMES, fx->depth) != HT_OK) {
        ht_tracker_destroy(t);
        free(fx->depth);
        free(fx);
        return -1;
    }
    ht_tracker_destroy(t);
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


/* Tracking from the true first pose follows the truth. The frames come from
 * OSMesa; the OpenCL backend tracks them with the OpenCL ray caster (the
 * default renderer), the C backend with OSMesa. Measured on this sequence,
 * the same with both: F at most 3.48 mm and 0.162 rad (the thumb's MCP),
 * 0.037 rad mean over the 20 finger angles; the two-sided cost at most
 * 2.05 mm and 0.211 rad (the little finger's PIP, half hidden behind the
 * ring finger: its angle moves the keypoints little), 0.038 rad mean. The
 * bounds are those plus about 1 mm, 0.04 rad and 0.013 rad: a broken
 * cost, renderer or optimizer exceeds them within a few frames, since the
 * fingers move 0.03-0.05 rad a frame. */
/* HT_TEST_FRAMES (1..FRAMES): track only the first frames; the sanitized
 * suite (tools/setup_env.sh) sets 4, for the same code at less cost. */
static int frames_to_track(void)
{
    const char *e = getenv("HT_TEST_FRAMES");
    const int n = e && e[0] ? atoi(e) : FRAMES;
    return n >= 1 && n <= FRAMES ? n : FRAMES;
}

/* Tracks the sequence with options.contraction (0: the default); evals[0]
 * and [1] receive its frames' palm and finger steps' evaluations. */
static void run_sequence_with(const fixture *fx, ht_backend backend, ht_cost cost,
                              double contraction, double kp_mm, double angle_rad,
                              double mean_rad, size_t evals[2])
{
    ht_options o;
    ht_options_default(&o);
    o.backend = backend;
    o.cost = cost;
    if (contraction > 0)
        o.contraction = contraction;
    evals[0] = evals[1] = 0;
    ht_tracker *t = NULL;
    assert_int_equal(ht_tracker_create(&fx->cam, NULL, &o, &t), HT_OK);
    ht_pose pose = fx->truth[0];
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    const int frames = frames_to_track();
    double worst_kp = 0, worst_angle = 0, sum_angle = 0;
    for (int i = 0; i < frames; i++) {
        ht_frame_stats st;
        assert_int_equal(ht_track_frame(t, fx->depth + i * npix, &pose, &st), HT_OK);
        assert_true(st.observed_points > 1000);
        assert_true(st.evaluations_palm >= 7 && st.evaluations_fingers >= 21);
        assert_true(st.batches > 0 && isfinite(st.cost) && st.cost >= 0);
        evals[0] += st.evaluations_palm;
        evals[1] += st.evaluations_fingers;
        const double kp = ts_max_keypoint_error_mm(&pose, &fx->truth[i]);
        worst_kp = fmax(worst_kp, kp);
        for (int j = HT_THUMB_CMC_FLEX; j < HT_POSE_DOF; j++) {
            worst_angle = fmax(worst_angle, fabs(pose.p[j] - fx->truth[i].p[j]));
            sum_angle += fabs(pose.p[j] - fx->truth[i].p[j]);
        }
    }
    const double mean_angle = sum_angle / (frames * (HT_POSE_DOF - HT_THUMB_CMC_FLEX));
    print_message("%s, %s, renderer %s, contraction %g: %zu + %zu evaluations, largest "
                  "keypoint error %.2f mm (bound %.1f), finger angle errors: largest %.3f rad "
                  "(bound %.2f), mean %.4f rad (bound %.3f)\n",
                  backend == HT_BACKEND_C ? "C" : "auto", cost == HT_COST_FD ? "FD" : "F",
                  ht_tracker_renderer(t), o.contraction, evals[0], evals[1], worst_kp, kp_mm,
                  worst_angle, angle_rad, mean_angle, mean_rad);
    assert_true(worst_kp < kp_mm);
    assert_true(worst_angle < angle_rad);
    assert_true(mean_angle < mean_rad);
    ht_tracker_destroy(t);
}

static void run_sequence(const fixture *fx, ht_backend backend, ht_cost cost, double kp_mm,
                         double angle_rad, double mean_rad)
{
    size_t evals[2];
    run_sequence_with(fx, backend, cost, 0, kp_mm, angle_rad, mean_rad, evals);
}

static void test_tracking_follows_the_truth_opencl(void **state)
{
    run_sequence(*state, HT_BACKEND_AUTO, HT_COST_F_TRILINEAR, 4.5, 0.20, 0.05);
    run_sequence(*state, HT_BACKEND_AUTO, HT_COST_FD, 3.0, 0.25, 0.05);
}

static void test_tracking_follows_the_truth_c(void **state)
{
    run_sequence(*state, HT_BACKEND_C, HT_COST_F_TRILINEAR, 4.5, 0.20, 0.05);
    run_sequence(*state, HT_BACKEND_C, HT_COST_FD, 3.0, 0.25, 0.05);
}

/* A finger-swap start: the observation's fingers are spread, and every
 * model finger starts turned one finger over towards the little finger
 * (abduction -0.45 rad, clamped to the joint limits), so that model fingers
 * lie on their neighbours and the index finger's data is bare. Tracking
 * that frame (three times, as a hand held still) with the two-sided cost
 * brings every finger back: measured 0.3 mm largest keypoint error after
 * the first frame. F alone keeps the swap (measured 43 mm): no model pixel
 * is far from the data, only data is left unexplained. */
static void test_two_sided_cost_undoes_a_finger_swap(void **state)
{
    const fixture *fx = *state;
    ht_pose truth, start, lo, hi;
    ht_pose_default(&truth);
    truth.p[HT_PALM_TZ] = 450;
    truth.p[HT_INDEX_MCP_ABD] = 0.25;
    truth.p[HT_RING_MCP_ABD] = -0.2;
    truth.p[HT_LITTLE_MCP_ABD] = -0.35;
    truth.p[HT_THUMB_CMC_ABD] = 0.3;
    ht_pose_limits(&lo, &hi);
    start = truth;
    for (int f = HT_INDEX; f <= HT_LITTLE; f++) {
        const int i = HT_FINGER_PARAM(f) + 1;
        start.p[i] = fmax(start.p[i] - 0.45, lo.p[i]);
    }
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    uint16_t *depth = malloc(npix * sizeof *depth);
    assert_non_null(depth);
    double err[2] = {0, 0};
    const ht_cost costs[2] = {HT_COST_FD, HT_COST_F_TRILINEAR};
    for (int c = 0; c < 2; c++) {
        ht_options o;
        ht_options_default(&o);
        o.cost = costs[c];
        ht_tracker *t = NULL;
        assert_int_equal(ht_tracker_create(&fx->cam, NULL, &o, &t), HT_OK);
        assert_int_equal(ht_render_depth(t, &truth, 1, depth), HT_OK);
        ht_pose pose = start;
        assert_true(ts_max_keypoint_error_mm(&pose, &truth) > 25.0);
        for (int i = 0; i < 3; i++)
            assert_int_equal(ht_track_frame(t, depth, &pose, NULL), HT_OK);
        err[c] = ts_max_keypoint_error_mm(&pose, &truth);
        ht_tracker_destroy(t);
    }
    print_message("largest keypoint error after a finger-swap start: FD %.2f mm, F %.2f mm\n",
                  err[0], err[1]);
    assert_true(err[0] < 2.0);
    free(depth);
}

/* An empty frame returns HT_ERR_NO_HAND, leaves the pose untouched, and the
 * next frame with a hand carries on from it. */
/* A later round stops at the first round's final simplex size: round a's
 * steps start step_shrink^a as large, so its tolerance is size_tol /
 * step_shrink^a, capped at size_tol_max and never under size_tol (the
 * closed form here, against the tracker's round by round update). */
static void test_later_rounds_stop_at_the_first_rounds_simplex_size(void **state)
{
    (void)state;
    const struct {
        double size_tol, shrink, max;
    } cases[] = {
        {1.0 / 64, 0.5, 1.0 / 16},  /* 1/64, 1/32, then 1/16 */
        {1.0 / 64, 0.5, 1.0 / 64},  /* the defaults: every round at size_tol */
        {1.0 / 64, 0.5, 0.001},     /* a cap under size_tol: the same */
        {1.0 / 64, 1.0, 1.0 / 16},  /* steps that do not shrink: size_tol */
        {1.0 / 64, 0.25, 1.0 / 16}, /* 1/64, then 1/16 */
        {0.01, 0.7, 0.5},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        ht_options o;
        ht_options_default(&o);
        o.size_tol = cases[c].size_tol;
        o.step_shrink = cases[c].shrink;
        o.size_tol_max = cases[c].max;
        for (int a = 0; a < 8; a++) {
            const double want =
                fmax(o.size_tol, fmin(o.size_tol / pow(o.step_shrink, a), o.size_tol_max));
            assert_true(fabs(tk_round_size_tol(&o, a) - want) <= 1e-12 * want);
        }
    }
    ht_options d;
    ht_options_default(&d);
    for (int a = 0; a < 8; a++)
        assert_true(tk_round_size_tol(&d, a) == 1.0 / 64);
    d.size_tol_max = 1.0 / 16;
    assert_true(tk_round_size_tol(&d, 0) == 1.0 / 64 && tk_round_size_tol(&d, 1) == 1.0 / 32 &&
                tk_round_size_tol(&d, 2) == 1.0 / 16 && tk_round_size_tol(&d, 5) == 1.0 / 16);
}

/* Tracks the first `frames` frames from the true first pose with options o;
 * returns their steps' evaluations, and the poses into poses (NULL: not
 * kept). */
static size_t track_first_frames(const fixture *fx, const ht_options *o, int frames,
                                 ht_pose *poses)
{
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    ht_tracker *t = NULL;
    assert_int_equal(ht_tracker_create(&fx->cam, NULL, o, &t), HT_OK);
    ht_pose pose = fx->truth[0];
    size_t evals = 0;
    for (int i = 0; i < frames; i++) {
        ht_frame_stats st;
        assert_int_equal(ht_track_frame(t, fx->depth + i * npix, &pose, &st), HT_OK);
        evals += st.evaluations_palm + st.evaluations_fingers;
        if (poses)
            poses[i] = pose;
    }
    ht_tracker_destroy(t);
    return evals;
}

/* The tracker uses those tolerances: size_tol_max 1/16 evaluates fewer
 * poses than the default, every round to size_tol of its start, over the
 * same frames (measured: 6020 against 8826 over these 3, with reuse). */
static void test_later_rounds_at_the_first_rounds_size_evaluate_less(void **state)
{
    const fixture *fx = *state;
    size_t evals[2] = {0, 0};
    for (int k = 0; k < 2; k++) {
        ht_options o;
        ht_options_default(&o);
        if (k == 0)
            o.size_tol_max = 1.0 / 16;
        evals[k] = track_first_frames(fx, &o, 3, NULL);
    }
    print_message("3 frames: %zu evaluations (size_tol_max 1/16), %zu (the default, every "
                  "round to size_tol of its start)\n", evals[0], evals[1]);
    assert_true(evals[0] < evals[1]);
}

/* options.reuse_points (default 1): a step scores no pose again that it
 * scored among its last 4 (n + 1). With the C backend a pose costs the
 * same bits in any batch, so the frames' poses must be those of
 * reuse_points 0 bit for bit, with the same steps' budgets (they count the
 * reused poses), in fewer evaluations: measured 4-5% fewer on this
 * sequence. F and FD. */
static void test_reused_poses_give_the_same_poses_in_fewer_evaluations(void **state)
{
    const fixture *fx = *state;
    const int frames = frames_to_track() < 4 ? frames_to_track() : 4;
    const ht_cost costs[2] = {HT_COST_F_TRILINEAR, HT_COST_FD};
    for (int c = 0; c < 2; c++) {
        ht_pose out[2][FRAMES];
        size_t evals[2] = {0, 0};
        for (int reuse = 0; reuse < 2; reuse++) {
            ht_options o;
            ht_options_default(&o);
            assert_int_equal(1, o.reuse_points);
            o.backend = HT_BACKEND_C;
            o.cost = costs[c];
            o.reuse_points = reuse;
            evals[reuse] = track_first_frames(fx, &o, frames, out[reuse]);
        }
        print_message("%s: %zu evaluations with reuse, %zu without (%.3f), over %d frames\n",
                      c ? "FD" : "F", evals[1], evals[0], (double)evals[1] / evals[0], frames);
        assert_memory_equal(out[0], out[1], (size_t)frames * sizeof(ht_pose));
        assert_true(evals[1] < evals[0]);
    }
}

/* Tracks the first `frames` frames from the truth's first pose with o;
 * poses[i], scale[i] and palm[i] receive each frame's pose, its
 * stats.palm_step_scale and its palm steps' evaluations. */
static void track_palm_scales(const fixture *fx, const ht_options *o, int frames, ht_pose *poses,
                              double *scale, size_t *palm)
{
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    ht_tracker *t = NULL;
    assert_int_equal(ht_tracker_create(&fx->cam, NULL, o, &t), HT_OK);
    ht_pose pose = fx->truth[0];
    for (int i = 0; i < frames; i++) {
        ht_frame_stats st;
        assert_int_equal(ht_track_frame(t, fx->depth + i * npix, &pose, &st), HT_OK);
        assert_int_equal(0, st.reinitialized);
        poses[i] = pose;
        scale[i] = st.palm_step_scale;
        palm[i] = st.evaluations_palm;
    }
    ht_tracker_destroy(t);
}

/* options.palm_step_motion (default 0: off): a frame with two returned frames
 * behind it starts its palm steps at palm_step_motion times the palm's
 * last frame-to-frame change (the largest of the six, each in its start
 * step), within [1/4, 1], and stops them at the same simplex size. The
 * scale stats.palm_step_scale reports is computed here again from the
 * poses returned (1 on the first two frames). At scale 1 the search is the
 * unscaled one bit for bit (palm_step_motion 1000 against 0, the C
 * backend); at the floor (palm_step_motion 1 on this palm, which moves
 * about 0.19 of a step a frame) each palm step skips two contractions, so
 * the palm steps evaluate fewer poses (measured over frames 2-4: 0.49 of
 * the unscaled count). palm_step_motion 4 scales them by 0.76-0.91 and
 * tracks within run_sequence()'s FD bound (measured 2.57 mm, bound 3). */
static void test_palm_steps_start_from_the_palms_motion(void **state)
{
    const fixture *fx = *state;
    const int frames = frames_to_track() < 5 ? 4 : 5;
    const double motion[4] = {0, 1000, 1, 4};
    ht_pose out[4][FRAMES];
    double scale[4][FRAMES];
    size_t palm[4][FRAMES], later[4] = {0, 0, 0, 0};
    for (int k = 0; k < 4; k++) {
        ht_options o;
        ht_options_default(&o);
        assert_true(o.palm_step_motion == 0.0);
        o.backend = HT_BACKEND_C;
        o.palm_step_motion = motion[k];
        track_palm_scales(fx, &o, frames, out[k], scale[k], palm[k]);
        for (int i = 0; i < frames; i++) {
            double want = 1;
            if (i >= 2 && motion[k] > 0) {
                double m = 0;
                for (int j = 0; j < 6; j++)
                    m = fmax(m, fabs(out[k][i - 1].p[HT_PALM_TX + j] -
                                     out[k][i - 2].p[HT_PALM_TX + j]) /
                                    (j < 3 ? o.palm_step_mm : o.palm_step_rad));
                want = fmin(fmax(motion[k] * m, 0.25), 1.0);
            }
            assert_float_equal(want, scale[k][i], 1e-12);
            if (i >= 2)
                later[k] += palm[k][i];
        }
        print_message("palm_step_motion %g: scales %.3f %.3f %.3f, palm evaluations of frames "
                      "2-%d %zu\n", motion[k], scale[k][2], scale[k][3],
                      scale[k][frames - 1], frames - 1, later[k]);
    }
    /* the first two frames start at full size whatever the option */
    for (int k = 1; k < 4; k++)
        assert_memory_equal(out[0], out[k], 2 * sizeof(ht_pose));
    assert_memory_equal(out[0], out[1], (size_t)frames * sizeof(ht_pose));
    for (int i = 2; i < frames; i++)
        assert_float_equal(0.25, scale[2][i], 1e-12);
    print_message("at the floor: %.2f of the unscaled palm evaluations\n",
                  (double)later[2] / (double)later[0]);
    assert_true((double)later[2] < 0.85 * (double)later[0]);
    double worst = 0;
    for (int i = 0; i < frames; i++)
        worst = fmax(worst, ts_max_keypoint_error_mm(&out[3][i], &fx->truth[i]));
    print_message("palm_step_motion 4: largest keypoint error %.2f mm (bound 3)\n", worst);
    assert_true(worst < 3.0);
}

/* options.contraction 0.25: each step's simplex reaches size_tol in half
 * the contractions, so the frames' palm and finger steps each take fewer
 * evaluations (measured over the 10 frames with FD: 3403 against 5681 and
 * 16436 against 27575, 0.60 both), and the sequence is tracked within the
 * default's bounds (measured: at most 1.18 mm, 0.146 rad, 0.026 rad mean,
 * against 2.05 mm, 0.211 rad, 0.038 rad). The start pose's search
 * (tk_fit_pose(), ht_initialize()'s) keeps 0.5 whatever the option: the
 * same pose bit for bit from a start 6 mm and 0.3 rad off. A contraction
 * left out of the frame's steps saves nothing (1.00); one given to the
 * start pose's search moves its pose. */
static void test_contraction_of_the_frames_steps(void **state)
{
    const fixture *fx = *state;
    size_t half[2], quarter[2];
    run_sequence_with(fx, HT_BACKEND_AUTO, HT_COST_FD, 0.5, 3.0, 0.25, 0.05, half);
    run_sequence_with(fx, HT_BACKEND_AUTO, HT_COST_FD, 0.25, 3.0, 0.25, 0.05, quarter);
    for (int k = 0; k < 2; k++) {
        print_message("%s steps: contraction 0.25 %zu evaluations, 0.5 %zu (%.2f)\n",
                      k == 0 ? "palm" : "finger", quarter[k], half[k],
                      (double)quarter[k] / (double)half[k]);
        assert_true((double)quarter[k] < 0.9 * (double)half[k]);
    }

    ht_pose fitted[2];
    for (int k = 0; k < 2; k++) {
        ht_options o;
        ht_options_default(&o);
        o.contraction = k == 0 ? 0.5 : 0.25;
        ht_tracker *t = NULL;
        assert_int_equal(ht_tracker_create(&fx->cam, NULL, &o, &t), HT_OK);
        ht_pose start = fx->truth[5];
        start.p[HT_PALM_TX] += 6;
        start.p[HT_RING_PIP_FLEX] -= 0.3;
        tk_frame *f = NULL;
        const size_t npix = (size_t)fx->cam.width * fx->cam.height;
        assert_int_equal(tk_frame_make(t, HT_COST_FD, fx->depth + 5 * npix, &start, &f), HT_OK);
        fitted[k] = start;
        double cost = 0;
        assert_int_equal(tk_fit_pose(t, f, &fitted[k], &cost), HT_OK);
        tk_frame_destroy(f);
        ht_tracker_destroy(t);
    }
    assert_memory_equal(&fitted[0], &fitted[1], sizeof fitted[0]);
}

/* options.search_threads 2 runs the first round's other order on a second
 * thread, with a renderer and a command queue of its own, when the
 * renderer is the OpenCL ray caster: the same poses, bit for bit, and the
 * same counts of evaluations, iterations and batches as one thread, under
 * FD, F and the silhouette cost; tk_search_lanes() says the second lane
 * ran (and that one thread, or another renderer, made none). */
static void test_two_search_threads_give_one_threads_poses(void **state)
{
    const fixture *fx = *state;
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    const ht_cost costs[] = {HT_COST_FD, HT_COST_F_TRILINEAR, HT_COST_SILHOUETTE};
    for (size_t c = 0; c < sizeof costs / sizeof costs[0]; c++) {
        ht_pose poses[2][3];
        ht_frame_stats stats[2][3];
        int lanes[2] = {0, 0};
        const char *renderer = NULL;
        for (int k = 0; k < 2; k++) {
            ht_options o;
            ht_options_default(&o);
            o.cost = costs[c];
            o.search_threads = 2 - k;
            ht_tracker *t = NULL;
            assert_int_equal(ht_tracker_create(&fx->cam, NULL, &o, &t), HT_OK);
            ht_pose pose = fx->truth[0];
            for (int i = 0; i < 3; i++) {
                assert_int_equal(ht_track_frame(t, fx->depth + i * npix, &pose,
                                                &stats[k][i]), HT_OK);
                poses[k][i] = pose;
            }
            lanes[k] = tk_search_lanes(t);
            renderer = ht_tracker_renderer(t);
            ht_tracker_destroy(t);
        }
        print_message("cost %d, renderer %s: %d search lanes with search_threads 2, %d with 1\n",
                      (int)costs[c], renderer, lanes[0], lanes[1]);
        assert_int_equal(strcmp(renderer, "opencl") == 0 ? 2 : 1, lanes[0]);
        assert_int_equal(1, lanes[1]);
        for (int i = 0; i < 3; i++) {
            assert_memory_equal(&poses[0][i], &poses[1][i], sizeof poses[0][i]);
            assert_true(stats[0][i].cost == stats[1][i].cost);
            assert_int_equal(stats[0][i].evaluations_palm, stats[1][i].evaluations_palm);
            assert_int_equal(stats[0][i].evaluations_fingers, stats[1][i].evaluations_fingers);
            assert_int_equal(stats[0][i].iterations_palm, stats[1][i].iterations_palm);
            assert_int_equal(stats[0][i].iterations_fingers, stats[1][i].iterations_fingers);
            assert_int_equal(stats[0][i].batches, stats[1][i].batches);
        }
    }
    /* a cost the ray caster does not score (d1, the exact baseline): the
     * orders one after the other, on either setting, with the same pose */
    ht_pose d1[2];
    for (int k = 0; k < 2; k++) {
        ht_options o;
        ht_options_default(&o);
        o.cost = HT_COST_D1_MODEL;
        o.alternations = 1;
        o.max_evals_palm = 60;
        o.max_evals_fingers = 120;
        o.search_threads = 2 - k;
        ht_tracker *t = NULL;
        assert_int_equal(ht_tracker_create(&fx->cam, NULL, &o, &t), HT_OK);
        d1[k] = fx->truth[0];
        assert_int_equal(ht_track_frame(t, fx->depth + npix, &d1[k], NULL), HT_OK);
        assert_int_equal(1, tk_search_lanes(t));
        ht_tracker_destroy(t);
    }
    assert_memory_equal(&d1[0], &d1[1], sizeof d1[0]);
    /* the other order's counts are in the frame's: one round, from the
     * same start, with it and without it (the first order's searches are
     * the same in both) */
    ht_frame_stats one[2];
    for (int both = 0; both < 2; both++) {
        ht_options o;
        ht_options_default(&o);
        o.alternations = 1;
        o.both_orders = both;
        ht_tracker *t = NULL;
        assert_int_equal(ht_tracker_create(&fx->cam, NULL, &o, &t), HT_OK);
        ht_pose pose = fx->truth[0];
        assert_int_equal(ht_track_frame(t, fx->depth + npix, &pose, &one[both]), HT_OK);
        ht_tracker_destroy(t);
    }
    assert_true(one[1].evaluations_palm > one[0].evaluations_palm);
    assert_true(one[1].evaluations_fingers > one[0].evaluations_fingers);
    assert_true(one[1].iterations_palm > one[0].iterations_palm);
    assert_true(one[1].iterations_fingers > one[0].iterations_fingers);
    assert_true(one[1].batches > one[0].batches);
}

static void test_frame_without_hand_keeps_the_pose(void **state)
{
    const fixture *fx = *state;
    ht_tracker *t = NULL;
    assert_int_equal(ht_tracker_create(&fx->cam, NULL, NULL, &t), HT_OK);
    const size_t npix = (size_t)fx->cam.width * fx->cam.height;
    uint16_t *empty = calloc(npix, sizeof *empty);
    assert_non_null(empty);
    ht_pose pose = fx->truth[0], before;
    assert_int_equal(ht_track_frame(t, fx->depth, &pose, NULL), HT_OK);
    before = pose;
    ht_frame_stats st;
    assert_int_equal(ht_track_frame(t, empty, &pose, &st), HT_ERR_NO_HAND);
    assert_memory_equal(&pose, &before, sizeof pose);
    assert_int_equal(st.observed_points, 0);
    assert_non_null(strstr(ht_tracker_last_error(t), "no observed pixel"));
    /* a hand far outside the depth range is no hand either */
    for (size_t i = 0; i < npix; i++)
        empty[i] = 5000;
    assert_int_equal(ht_track_frame(t, empty, &pose, NULL), HT_ERR_NO_HAND);
    assert_memory_equal(&pose, &before, sizeof pose);
    assert_int_equal(ht_track_frame(t, fx->depth + npix, &pose, NULL), HT_OK);
    assert_true(ts_max_keypoint_error_mm(&pose, &fx->truth[1]) < 10.0);
    free(empty);
    ht_tracker_destroy(t);
}

static void test_track_frame_rejects_misuse(void **state)
{
    const fixture *fx = *state;
    ht_tracker *t = NULL;
    assert_int_equal(ht_tracker_create(&fx->cam, NULL, NULL, &t), HT_OK);
    ht_pose pose = fx->truth[0];
    assert_int_equal(ht_track_frame(NULL, fx->depth, &pose, NULL), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_track_frame(t, NULL, &pose, NULL), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(ht_tracker_last_error(t), "depth_mm"));
    assert_int_equal(ht_track_frame(t, fx->depth, NULL, NULL), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(ht_tracker_last_error(t), "pose"));
    pose.p[HT_RING_PIP_FLEX] = NAN;
    assert_int_equal(ht_track_frame(t, fx->depth, &pose, NULL), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(ht_tracker_last_error(t), "ring_pip_flex"));
    pose = fx->truth[0];
    pose.p[HT_PALM_TZ] = INFINITY;
    assert_int_equal(ht_track_frame(t, fx->depth, &pose, NULL), HT_ERR_INVALID_ARG);
    ht_tracker_destroy(t);
}

/* The true pose scores best among perturbed ones under every cost; a pose
 * behind the camera renders nothing and costs +inf. */
static void test_costs_prefer_the_true_pose(void **state)
{
    const fixture *fx = *state;
    for (int c = HT_COST_F_TRILINEAR; c <= HT_COST_LAST; c++) {
        ht_options o;
        ht_options_default(&o);
        o.cost = (ht_cost)c;
        ht_tracker *t = NULL;
        assert_int_equal(ht_tracker_create(&fx->cam, NULL, &o, &t), HT_OK);
        ht_pose p[5];
        for (int k = 0; k < 5; k++)
            p[k] = fx->truth[5];
        p[1].p[HT_PALM_TX] += 6.0;
        p[2].p[HT_MIDDLE_PIP_FLEX] += 0.4;
        p[3].p[HT_PALM_RZ] += 0.1;
        p[4].p[HT_PALM_TZ] = -500.0; /* behind the camera */
        double cost[5];
        const size_t npix = (size_t)fx->cam.width * fx->cam.height;
        ht_frame_stats st;
        assert_int_equal(ht_evaluate_costs(t, fx->depth + 5 * npix, p, 5, cost, &st), HT_OK);
        assert_true(st.observed_points > 1000);
        for (int k = 1; k < 4; k++)
            assert_true(cost[0] < cost[k]);
        assert_true(isinf(cost[4]) && cost[4] > 0);
        if (c == HT_COST_SILHOUETTE)
            assert_true(cost[0] == 0.0); /* the same model renders the same mask */
        else
            assert_true(cost[0] >= 0 && cost[0] < 1.5);
        assert_int_equal(ht_evaluate_costs(t, fx->depth, p, 0, cost, NULL), HT_ERR_INVALID_ARG);
        assert_int_equal(ht_evaluate_costs(t, NULL, p, 1, cost, NULL), HT_ERR_INVALID_ARG);
        assert_int_equal(ht_evaluate_costs(t, fx->depth, p, 1, NULL, NULL), HT_ERR_INVALID_ARG);
        ht_tracker_destroy(t);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tracking_follows_the_truth_opencl),
        cmocka_unit_test(test_two_sided_cost_undoes_a_finger_swap),
        cmocka_unit_test(test_tracking_follows_the_truth_c),
        cmocka_unit_test(test_later_rounds_stop_at_the_first_rounds_simplex_size),
        cmocka_unit_test(test_later_rounds_at_the_first_rounds_size_evaluate_less),
        cmocka_unit_test(test_two_search_threads_give_one_threads_poses),
        cmocka_unit_test(test_contraction_of_the_frames_steps),
        cmocka_unit_test(test_reused_poses_give_the_same_poses_in_fewer_evaluations),
        cmocka_unit_test(test_palm_steps_start_from_the_palms_motion),
        cmocka_unit_test(test_frame_without_hand_keeps_the_pose),
        cmocka_unit_test(test_track_frame_rejects_misuse),
        cmocka_unit_test(test_costs_prefer_the_true_pose),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
