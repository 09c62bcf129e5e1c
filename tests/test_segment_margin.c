/* The tracker's segmentation around the previous pose (ht_track_frame(),
 * options.segment_margin_mm) against a mask computed here by hand: a hand
 * rendered at a known pose in front of a flat wall at the depth of the
 * middle of the model's box. A pixel is kept when its depth is in range and
 * its back-projection X = (u - cx) z / fx, Y = (v - cy) z / fy, z lies in
 * the model's axis-aligned box (hm_geometry_bounds()) grown by the margin
 * on every side; so the wall's kept pixels are a rectangle of the image
 * that grows with the margin, and the count of kept points
 * (ht_frame_stats.observed_points) is known exactly. White box: the box
 * comes from the model module. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "hand_model.h"
#include "handtrack.h"

/* The pixels a margin keeps, counted from the definition above. */
static size_t expected_kept(const ht_camera *c, const uint16_t *depth, const double lo[3],
                            const double hi[3], double m)
{
    size_t n = 0;
    for (int v = 0; v < c->height; v++)
        for (int u = 0; u < c->width; u++) {
            const double z = depth[(size_t)v * c->width + u];
            if (z < 100 || z > 2000)
                continue;
            const double X = (u - c->cx) * z / c->fx, Y = (v - c->cy) * z / c->fy;
            if (m <= 0 || (X >= lo[0] - m && X <= hi[0] + m && Y >= lo[1] - m &&
                           Y <= hi[1] + m && z >= lo[2] - m && z <= hi[2] + m))
                n++;
        }
    return n;
}

static void test_the_margin_keeps_exactly_the_grown_box(void **state)
{
    (void)state;
    ht_camera cam;
    ht_camera_default(&cam);
    ht_pose pose;
    ht_pose_default(&pose);
    pose.p[HT_PALM_TZ] = 450;
    ht_hand_shape shape;
    ht_hand_shape_default(&shape);
    hm_geometry g;
    assert_int_equal(HT_OK, hm_geometry_of(&shape, &pose, &g));
    double lo[3], hi[3];
    hm_geometry_bounds(&g, lo, hi);
    const size_t npix = (size_t)cam.width * cam.height;
    uint16_t *depth = malloc(npix * sizeof *depth);
    assert_non_null(depth);
    ht_tracker *t = NULL;
    assert_int_equal(HT_OK, ht_tracker_create(&cam, NULL, NULL, &t));
    assert_int_equal(HT_OK, ht_render_depth(t, &pose, 1, depth));
    ht_tracker_destroy(t);
    /* the wall: every other pixel at the box's middle depth */
    const uint16_t wall = (uint16_t)lrint(0.5 * (lo[2] + hi[2]));
    size_t hand = 0;
    for (size_t i = 0; i < npix; i++) {
        hand += depth[i] != 0;
        if (!depth[i])
            depth[i] = wall;
    }
    static const double margins[] = {40.0, 15.0, 0.0}; /* 40: the default; 0: no box */
    size_t kept[3];
    for (int k = 0; k < 3; k++) {
        ht_options o;
        ht_options_default(&o);
        o.segment_margin_mm = margins[k];
        o.reinit_below = 0; /* the wall is not a hand: no re-initialisation */
        o.alternations = 1;
        o.max_evals_palm = 20;
        o.max_evals_fingers = 40;
        assert_int_equal(HT_OK, ht_tracker_create(&cam, NULL, &o, &t));
        ht_pose p = pose;
        ht_frame_stats st;
        const ht_status s = ht_track_frame(t, depth, &p, &st);
        assert_int_equal(HT_OK, s);
        const size_t want = expected_kept(&cam, depth, lo, hi, margins[k]);
        print_message("margin %2.0f mm: %zu points kept, %zu by the definition (%zu of them "
                      "the hand's)\n", margins[k], st.observed_points, want, hand);
        assert_int_equal(want, st.observed_points);
        kept[k] = st.observed_points;
        ht_tracker_destroy(t);
    }
    /* the margins' masks differ: the wall is cut at the grown box */
    assert_true(hand < kept[1] && kept[1] < kept[0] && kept[0] < kept[2]);
    assert_int_equal(npix, kept[2]);
    free(depth);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_margin_keeps_exactly_the_grown_box),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
