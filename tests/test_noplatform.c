/* No OpenCL platform: run with OCL_ICD_VENDORS pointing at an empty folder
 * (tests/meson.build does) and HT_TEST_EXPECT_NO_PLATFORM=1. The library must
 * say that the platform is missing, HT_BACKEND_OPENCL must fail with
 * HT_ERR_NO_PLATFORM, and HT_BACKEND_AUTO must fall back to plain C and give
 * the same bits as HT_BACKEND_C, for tracking and for the distance volume.
 * Without the variable the tests skip: the ICD loader reads its environment
 * once, so the test cannot empty it itself. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <sys/stat.h>

#include <cmocka.h>

#include "track_seq.h"

static int expect_no_platform(void)
{
    const char *m = getenv("HT_TEST_EXPECT_NO_PLATFORM");
    return m && !strcmp(m, "1");
}

static void test_auto_reports_the_missing_platform(void **state)
{
    (void)state;
    if (!expect_no_platform())
        skip();
    ht_camera c;
    ht_camera_default(&c);
    ht_tracker *t = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&c, NULL, NULL, &t));
    const char *dev = ht_tracker_device(t);
    assert_non_null(strstr(dev, "C (no OpenCL: no OpenCL platform found"));
    assert_non_null(strstr(dev, "pocl-opencl-icd"));
    ht_tracker_destroy(t);
}

static void test_opencl_backend_fails_with_no_platform(void **state)
{
    (void)state;
    if (!expect_no_platform())
        skip();
    ts_seq s;
    assert_int_equal(HT_OK, ts_seq_make(0, 1, &s));
    ht_options o;
    ts_options(&o, HT_BACKEND_OPENCL);
    ht_tracker *t = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&s.cam, NULL, &o, &t));
    ht_pose p = s.truth[0], before = p;
    assert_int_equal(HT_ERR_NO_PLATFORM, ht_track_frame(t, s.depth, &p, NULL));
    assert_memory_equal(&p, &before, sizeof p);
    assert_non_null(strstr(ht_tracker_last_error(t), "no OpenCL platform found"));
    double cost = 0;
    assert_int_equal(HT_ERR_NO_PLATFORM, ht_evaluate_costs(t, s.depth, &p, 1, &cost, NULL));
    float pt[3] = {0, 0, 450};
    ht_volume_info info;
    assert_int_equal(HT_ERR_NO_PLATFORM, ht_distance_volume(t, pt, 1, &info, NULL, 0));
    ht_tracker_destroy(t);
    ts_seq_free(&s);
}

static void test_auto_fallback_tracks_like_backend_c(void **state)
{
    (void)state;
    if (!expect_no_platform())
        skip();
    ts_seq s;
    assert_int_equal(HT_OK, ts_seq_make(1, 3, &s));
    ht_pose pa[TS_MAX_FRAMES], pc[TS_MAX_FRAMES];
    ht_status sa[TS_MAX_FRAMES], sc[TS_MAX_FRAMES];
    char dev[640];
    assert_int_equal(HT_OK, ts_track(&s, HT_BACKEND_AUTO, pa, sa, dev, sizeof dev));
    assert_non_null(strstr(dev, "C (no OpenCL"));
    assert_int_equal(HT_OK, ts_track(&s, HT_BACKEND_C, pc, sc, NULL, 0));
    for (int k = 0; k < 3; k++) {
        assert_int_equal(HT_OK, sa[k]);
        assert_int_equal(HT_OK, sc[k]);
        assert_memory_equal(&pa[k], &pc[k], sizeof(ht_pose));
    }
    /* and the tracking did something: the first pose moved off its start */
    assert_true(fabs(pa[0].p[HT_PALM_TX] - (s.truth[0].p[HT_PALM_TX] + 5.0)) > 0.0);

    /* the costs of a few poses and the distance volume, the same way */
    ht_options oa, oc;
    ts_options(&oa, HT_BACKEND_AUTO);
    ts_options(&oc, HT_BACKEND_C);
    ht_tracker *ta = NULL, *tc = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&s.cam, NULL, &oa, &ta));
    assert_int_equal(HT_OK, ht_tracker_create(&s.cam, NULL, &oc, &tc));
    double ca[3], cc[3];
    assert_int_equal(HT_OK, ht_evaluate_costs(ta, s.depth, s.truth, 3, ca, NULL));
    assert_int_equal(HT_OK, ht_evaluate_costs(tc, s.depth, s.truth, 3, cc, NULL));
    assert_memory_equal(ca, cc, sizeof ca);
    size_t n = 0;
    assert_int_equal(HT_OK, ht_depth_to_points(&s.cam, s.depth, 100, 2000, NULL, 0, &n));
    assert_true(n > 1000);
    float *pts = malloc(n * 3 * sizeof *pts);
    assert_non_null(pts);
    assert_int_equal(HT_OK, ht_depth_to_points(&s.cam, s.depth, 100, 2000, pts, n, &n));
    ht_volume_info ia, ic;
    assert_int_equal(HT_OK, ht_distance_volume(ta, pts, n, &ia, NULL, 0));
    assert_int_equal(HT_OK, ht_distance_volume(tc, pts, n, &ic, NULL, 0));
    assert_memory_equal(&ia, &ic, sizeof ia);
    const size_t nv = (size_t)ia.nx * ia.ny * ia.nz;
    float *va = malloc(nv * sizeof *va), *vc = malloc(nv * sizeof *vc);
    assert_non_null(va);
    assert_non_null(vc);
    assert_int_equal(HT_OK, ht_distance_volume(ta, pts, n, &ia, va, nv));
    assert_int_equal(HT_OK, ht_distance_volume(tc, pts, n, &ic, vc, nv));
    assert_memory_equal(va, vc, nv * sizeof *va);
    free(va);
    free(vc);
    free(pts);
    ht_tracker_destroy(ta);
    ht_tracker_destroy(tc);
    ts_seq_free(&s);
}

int main(void)
{
    /* the folder the loader is pointed at: make sure it exists and is empty */
    const char *dir = getenv("OCL_ICD_VENDORS");
    if (expect_no_platform() && dir && mkdir(dir, 0755) != 0 && errno != EEXIST) {
        fprintf(stderr, "cannot create %s\n", dir);
        return 1;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_auto_reports_the_missing_platform),
        cmocka_unit_test(test_opencl_backend_fails_with_no_platform),
        cmocka_unit_test(test_auto_fallback_tracks_like_backend_c),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
