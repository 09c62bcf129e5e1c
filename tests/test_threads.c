/* Trackers on threads and determinism: two trackers on two threads, each
 * tracking its own synthetic sequence at the same time, give bit-identical
 * poses to the same runs done one after the other; the same frames tracked
 * twice by two trackers in one process give the same bits; and the plain-C
 * and OpenCL backends are compared (reported, not asserted: the F cost sums
 * floats in another order on the device). Black-box: libhandtrack only. */
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include <cmocka.h>

#include "track_seq.h"

enum { FRAMES = 4 };

typedef struct job {
    const ts_seq *seq;
    ht_backend backend;
    pthread_barrier_t *start; /* NULL: no waiting */
    ht_status created;
    ht_pose out[TS_MAX_FRAMES];
    ht_status status[TS_MAX_FRAMES];
} job;

static void *run_job(void *arg)
{
    job *j = arg;
    if (j->start)
        pthread_barrier_wait(j->start);
    j->created = ts_track(j->seq, j->backend, j->out, j->status, NULL, 0);
    return NULL;
}

static void assert_jobs_equal(const job *a, const job *b, int frames)
{
    assert_int_equal(HT_OK, a->created);
    assert_int_equal(HT_OK, b->created);
    for (int k = 0; k < frames; k++) {
        assert_int_equal(HT_OK, a->status[k]);
        assert_int_equal(a->status[k], b->status[k]);
        if (memcmp(&a->out[k], &b->out[k], sizeof(ht_pose)) != 0) {
            for (int i = 0; i < HT_POSE_DOF; i++)
                if (memcmp(&a->out[k].p[i], &b->out[k].p[i], sizeof(double)))
                    print_message("frame %d %s: %.17g vs %.17g\n", k, ht_pose_param_name(i),
                                  a->out[k].p[i], b->out[k].p[i]);
            fail_msg("frame %d: the poses differ", k);
        }
    }
}

/* The runs must really have tracked the hand, or the comparison is empty:
 * every frame's pose moved off the start (the first true pose, moved 5 mm,
 * fingers straight) and near the truth. Measured: largest keypoint errors
 * of 1.43 and 5.21 mm over the two sequences' frames (the budgets are
 * small: one round, 120 and 240 evaluations), where a pose left at the
 * start would be 30-50 mm off; bound 7 mm. */
static void assert_tracked(const job *j, const ts_seq *s)
{
    ht_pose start;
    ht_pose_default(&start);
    for (int i = 0; i < 6; i++)
        start.p[i] = s->truth[0].p[i];
    start.p[HT_PALM_TX] += 5.0;
    double worst = 0, stuck = 0;
    for (int k = 0; k < FRAMES; k++) {
        assert_true(memcmp(&j->out[k], &start, sizeof start) != 0);
        worst = fmax(worst, ts_max_keypoint_error_mm(&j->out[k], &s->truth[k]));
        stuck = fmax(stuck, ts_max_keypoint_error_mm(&start, &s->truth[k]));
    }
    print_message("tracked: largest keypoint error %.2f mm over %d frames (a pose left at the "
                  "start: %.2f mm)\n", worst, FRAMES, stuck);
    assert_true(worst < 7.0);
}

static void two_threads_match_sequential(ht_backend backend)
{
    ts_seq s[2];
    assert_int_equal(HT_OK, ts_seq_make(0, FRAMES, &s[0]));
    assert_int_equal(HT_OK, ts_seq_make(1, FRAMES, &s[1]));
    /* the two sequences differ, so a mix-up between threads would show */
    assert_true(memcmp(s[0].depth, s[1].depth,
                       (size_t)s[0].cam.width * s[0].cam.height * sizeof(uint16_t) * FRAMES));

    job seq[2], par[2];
    for (int i = 0; i < 2; i++) {
        memset(&seq[i], 0, sizeof seq[i]);
        seq[i].seq = &s[i];
        seq[i].backend = backend;
        run_job(&seq[i]);
        assert_tracked(&seq[i], &s[i]);
    }
    pthread_barrier_t start;
    assert_int_equal(0, pthread_barrier_init(&start, NULL, 2));
    pthread_t th[2];
    for (int i = 0; i < 2; i++) {
        memset(&par[i], 0, sizeof par[i]);
        par[i].seq = &s[i];
        par[i].backend = backend;
        par[i].start = &start;
        assert_int_equal(0, pthread_create(&th[i], NULL, run_job, &par[i]));
    }
    for (int i = 0; i < 2; i++)
        assert_int_equal(0, pthread_join(th[i], NULL));
    pthread_barrier_destroy(&start);
    for (int i = 0; i < 2; i++)
        assert_jobs_equal(&seq[i], &par[i], FRAMES);
    ts_seq_free(&s[0]);
    ts_seq_free(&s[1]);
}

static void test_two_threads_match_sequential_runs_c(void **state)
{
    (void)state;
    two_threads_match_sequential(HT_BACKEND_C);
}

/* HT_BACKEND_AUTO: OpenCL (PoCL here) when a device can be had. */
static void test_two_threads_match_sequential_runs_auto(void **state)
{
    (void)state;
    two_threads_match_sequential(HT_BACKEND_AUTO);
}

/* Same 3 frames, same options, two trackers one after the other (and the
 * second tracker created while the first still exists): same bits. */
static void test_same_input_gives_same_bits(void **state)
{
    (void)state;
    ts_seq s;
    assert_int_equal(HT_OK, ts_seq_make(0, 3, &s));
    job a, b;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    a.seq = b.seq = &s;
    a.backend = b.backend = HT_BACKEND_AUTO;
    ht_options o;
    ts_options(&o, HT_BACKEND_AUTO);
    ht_tracker *other = NULL; /* alive during both runs: trackers share nothing */
    assert_int_equal(HT_OK, ht_tracker_create(&s.cam, NULL, &o, &other));
    run_job(&a);
    ht_pose p = s.truth[0];
    assert_int_equal(HT_OK, ht_track_frame(other, s.depth, &p, NULL));
    run_job(&b);
    ht_tracker_destroy(other);
    assert_tracked(&a, &s);
    assert_jobs_equal(&a, &b, 3);
    ts_seq_free(&s);
}

/* C against OpenCL on the same frames. The device sums the cost's float
 * terms per work-item and then across the group, the C loop in pixel order,
 * and the default renderer follows the backend (OSMesa for C, the OpenCL
 * ray caster for OpenCL), so the costs may differ in the last bits and the
 * search may take another path. Asserted: both track every frame, and
 * every pose parameter agrees within 1e-3 (mm or rad). Measured: the poses
 * were bit-identical here (printed). */
static void test_c_and_opencl_backends_compared(void **state)
{
    (void)state;
    ts_seq s;
    assert_int_equal(HT_OK, ts_seq_make(1, 3, &s));
    ht_pose pc[TS_MAX_FRAMES], po[TS_MAX_FRAMES];
    ht_status sc[TS_MAX_FRAMES], so[TS_MAX_FRAMES];
    char dev[640];
    assert_int_equal(HT_OK, ts_track(&s, HT_BACKEND_C, pc, sc, NULL, 0));
    ht_status st = ts_track(&s, HT_BACKEND_OPENCL, po, so, dev, sizeof dev);
    assert_int_equal(HT_OK, st);
    for (int k = 0; k < 3; k++)
        assert_int_equal(HT_OK, sc[k]);
    if (so[0] == HT_ERR_NO_PLATFORM) {
        print_message("no OpenCL device (%s): C only\n", dev);
        ts_seq_free(&s);
        return;
    }
    int same = 1;
    double worst = 0;
    for (int k = 0; k < 3; k++) {
        assert_int_equal(HT_OK, so[k]);
        same &= !memcmp(&pc[k], &po[k], sizeof(ht_pose));
        for (int i = 0; i < HT_POSE_DOF; i++)
            worst = fmax(worst, fabs(pc[k].p[i] - po[k].p[i]));
    }
    print_message("C vs %s over 3 frames: %s (largest parameter difference %.3g)\n", dev,
                  same ? "bit-identical poses" : "poses differ", worst);
    assert_true(worst < 1e-3);
    ts_seq_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_two_threads_match_sequential_runs_c),
        cmocka_unit_test(test_two_threads_match_sequential_runs_auto),
        cmocka_unit_test(test_same_input_gives_same_bits),
        cmocka_unit_test(test_c_and_opencl_backends_compared),
    };
    /* HT_TEST_FILTER: only the tests whose names match (the TSan pass) */
    const char *filter = getenv("HT_TEST_FILTER");
    if (filter && filter[0])
        cmocka_set_test_filter(filter);
    return cmocka_run_group_tests(tests, NULL, NULL);
}
