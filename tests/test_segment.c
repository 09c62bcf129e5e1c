/* ht_segment_hand() on scenes drawn here in pixels: a hand (a palm disc and
 * five fingers) at 450 mm, its forearm running down to the image's edge and
 * away from the camera, a body behind, and objects beside. The known
 * answer: the hand's pixels, the forearm up to forearm_keep_mm beyond the
 * wrist, nothing else. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "handtrack.h"

enum { W = 320, H = 240 };

/* What a pixel is, for the checks. */
enum { BG = 0, PALM, FINGER, FOREARM, BODY, OBJECT };

typedef struct scene {
    ht_camera cam;
    uint16_t depth[W * H];
    uint8_t what[W * H];
    double forearm_mm[W * H]; /* along the forearm, from the palm's lower edge */
} scene;

static void put(scene *s, int u, int v, double z, int what)
{
    if (u < 0 || v < 0 || u >= W || v >= H)
        return;
    const size_t i = (size_t)v * W + (size_t)u;
    if (s->depth[i] && s->depth[i] <= z)
        return; /* nearer surface wins */
    s->depth[i] = (uint16_t)lrint(z);
    s->what[i] = (uint8_t)what;
}

/* The palm: a disc of 30 px (47 mm at 450 mm) centred at (160, 110);
 * fingers: 10 px wide, 48 px long, spread across the top; the forearm: 36
 * px wide (57 mm), from the palm's centre down to the image's bottom edge,
 * its depth growing 0.6 mm a pixel below the palm (it leaves the camera). */
static void draw_hand(scene *s, double z_hand, int with_body, int arm_to_body)
{
    memset(s, 0, sizeof *s);
    ht_camera_default(&s->cam);
    const int cu = 160, cv = 110, r = 30;
    for (int v = cv; v < H; v++)
        for (int u = cu - 18; u < cu + 18; u++) {
            /* continuous with the palm's lower edge, then away */
            const double z = z_hand - 8.0 + 0.6 * fmax(0.0, v - (cv + r - 5));
            put(s, u, v, z, FOREARM);
            s->forearm_mm[(size_t)v * W + u] = (v - (cv + r)) * z / s->cam.fy;
        }
    for (int v = cv - r; v <= cv + r; v++)
        for (int u = cu - r; u <= cu + r; u++)
            if ((u - cu) * (u - cu) + (v - cv) * (v - cv) <= r * r)
                put(s, u, v, z_hand - 8.0 * cos(0.05 * (u - cu)), PALM);
    const int fx0[5] = {cu - 26, cu - 13, cu, cu + 13, cu + 26};
    for (int f = 0; f < 5; f++)
        for (int v = cv - r - 48; v < cv - r + 6; v++)
            for (int u = fx0[f] - 5; u < fx0[f] + 5; u++)
                put(s, u, v, z_hand - 2.0, FINGER);
    if (with_body)
        for (int v = 0; v < H; v++)
            for (int u = 0; u < W; u++)
                put(s, u, v, 900.0, BODY);
    if (arm_to_body) /* the forearm's depth reaches the body's at the bottom */
        for (int v = cv; v < H; v++)
            for (int u = cu - 18; u < cu + 18; u++) {
                const double z = z_hand - 8.0 + (908.0 - z_hand) * (v - cv) / (double)(H - 1 - cv);
                const size_t i = (size_t)v * W + u;
                if (s->what[i] == FOREARM || s->what[i] == BODY) {
                    s->depth[i] = (uint16_t)lrint(z);
                    s->what[i] = FOREARM;
                }
            }
}

static void draw_box(scene *s, int u0, int v0, int w, int h, double z)
{
    for (int v = v0; v < v0 + h; v++)
        for (int u = u0; u < u0 + w; u++)
            put(s, u, v, z, OBJECT);
}

typedef struct tally {
    int hand, hand_kept, forearm_near_kept, forearm_far_kept, other_kept;
} tally;

/* Counts what the segmentation kept: the forearm within 25 mm of the palm
 * ("near") and from forearm_keep_mm + 60 mm on ("far": past the wrist, at
 * most 100 mm from the tip, plus what it keeps, plus the slices' size). */
static tally count(const scene *s, const uint16_t *hand, double keep_mm)
{
    tally t = {0, 0, 0, 0, 0};
    for (size_t i = 0; i < (size_t)W * H; i++) {
        const int k = hand[i] > 0;
        if (k && hand[i] != s->depth[i])
            fail_msg("pixel %zu kept with depth %u, the frame has %u", i, hand[i], s->depth[i]);
        switch (s->what[i]) {
        case PALM:
        case FINGER:
            t.hand++;
            t.hand_kept += k;
            break;
        case FOREARM:
            if (s->forearm_mm[i] <= 25.0)
                t.forearm_near_kept += k;
            if (s->forearm_mm[i] >= keep_mm + 60.0)
                t.forearm_far_kept += k;
            break;
        default:
            t.other_kept += k;
        }
    }
    return t;
}

/* The hand kept whole, some forearm next to it, nothing far down the
 * forearm, nothing else; the axis up the image (-y) to the fingers; the
 * wrist 100 to wrist_max_mm from the tip. info (may be NULL) receives the
 * segmentation's info. Returns the forearm pixels kept near the palm. */
static int expect_the_hand(const scene *s, const ht_segment_options *o, const char *what,
                           double wrist_max_mm, ht_segment_info *info_out)
{
    uint16_t *hand = malloc(sizeof s->depth);
    ht_segment_info info;
    char err[256];
    ht_status st = ht_segment_hand(&s->cam, s->depth, o, hand, &info, err, sizeof err);
    if (st != HT_OK)
        fail_msg("%s: %s", what, err);
    ht_segment_options def;
    ht_segment_options_default(&def);
    const tally t = count(s, hand, o ? o->forearm_keep_mm : def.forearm_keep_mm);
    print_message("%s: hand %d/%d kept, forearm near %d, far %d, other %d; wrist %.0f mm, "
                  "length %.0f mm, axis (%.2f, %.2f, %.2f)\n", what, t.hand_kept, t.hand,
                  t.forearm_near_kept, t.forearm_far_kept, t.other_kept, info.wrist_mm,
                  info.length_mm, info.axis[0], info.axis[1], info.axis[2]);
    assert_int_equal(t.hand_kept, t.hand);
    assert_true(t.forearm_near_kept > 100);
    assert_int_equal(t.forearm_far_kept, 0);
    assert_int_equal(t.other_kept, 0);
    size_t kept = 0;
    for (size_t i = 0; i < (size_t)W * H; i++)
        kept += hand[i] > 0;
    assert_int_equal(kept, info.pixels);
    assert_true(info.axis[1] < -0.8); /* from the wrist up to the fingers: -y */
    assert_true(isfinite(info.wrist_mm) && info.wrist_mm > 100 && info.wrist_mm < wrist_max_mm);
    if (info_out)
        *info_out = info;
    free(hand);
    return t.forearm_near_kept;
}

static void test_the_hand_and_no_more_of_the_forearm(void **state)
{
    (void)state;
    scene *s = malloc(sizeof *s);
    draw_hand(s, 450.0, 0, 0);
    expect_the_hand(s, NULL, "hand and forearm", 160.0, NULL);
    /* a body behind, a small object nearer than the hand (under
     * min_area_mm2), a larger one beside and farther */
    draw_hand(s, 450.0, 1, 0);
    draw_box(s, 10, 10, 12, 12, 300.0);  /* 19 x 19 mm at 300 mm */
    draw_box(s, 240, 60, 40, 50, 700.0); /* 98 x 123 mm at 700 mm */
    const int near45 = expect_the_hand(s, NULL, "with a body and objects", 160.0, NULL);
    /* forearm_keep_mm moves the cut: at 0 the cut is at the wrist, where
     * the round palm has narrowed to the forearm's width */
    ht_segment_options o;
    ht_segment_options_default(&o);
    o.forearm_keep_mm = 0;
    uint16_t *hand = malloc(sizeof s->depth);
    ht_segment_info info;
    assert_int_equal(HT_OK, ht_segment_hand(&s->cam, s->depth, &o, hand, &info, NULL, 0));
    const tally t = count(s, hand, 0.0);
    assert_true(t.forearm_far_kept == 0 && t.other_kept == 0);
    assert_true(t.hand_kept > 0.97 * t.hand && t.forearm_near_kept < near45);
    assert_true(info.length_mm <= info.wrist_mm + 1e-9);
    free(hand);
    free(s);
}

/* A wrist bent 35 degrees: the forearm runs down and to the right. The
 * axis reported is the kept pixels' (measured 12.5 degrees from the hand's
 * own, up the image: the 45 mm of forearm kept pull it), not the whole
 * blob's, which the forearm pulls over by 27.6 degrees (measured with the
 * recomputation removed); bound 16. */
static void test_a_bent_wrist_keeps_the_hands_axis(void **state)
{
    (void)state;
    scene *s = malloc(sizeof *s);
    draw_hand(s, 450.0, 0, 0);
    const int cu = 160, cv = 110;
    const double slant = tan(35.0 * 3.14159265358979 / 180.0);
    for (size_t i = 0; i < (size_t)W * H; i++)
        if (s->what[i] == FOREARM) {
            s->depth[i] = 0;
            s->what[i] = BG;
        }
    for (int v = cv; v < H; v++)
        for (int du = -18; du < 18; du++) {
            const int u = cu + du + (int)lrint(slant * (v - cv));
            const double z = 450.0 - 8.0 + 0.6 * fmax(0.0, v - (cv + 25));
            put(s, u, v, z, FOREARM);
        }
    uint16_t *hand = malloc(sizeof s->depth);
    ht_segment_info info;
    assert_int_equal(HT_OK, ht_segment_hand(&s->cam, s->depth, NULL, hand, &info, NULL, 0));
    const double off = acos(fmin(1.0, -info.axis[1] / sqrt(info.axis[0] * info.axis[0] +
                                                             info.axis[1] * info.axis[1]))) *
                       180.0 / 3.14159265358979;
    print_message("bent wrist: %zu kept, %zu cut off, axis (%.2f, %.2f, %.2f), %.1f degrees "
                  "from the hand's\n", info.pixels, info.forearm_pixels, info.axis[0],
                  info.axis[1], info.axis[2], off);
    assert_true(info.forearm_pixels > 500);
    assert_true(off < 16.0);
    free(hand);
    free(s);
}

/* An arm that comes towards the camera (0.5 mm a pixel below the palm: its
 * end at the image's bottom edge 50 mm nearer than the hand) is the blob's
 * nearer end, but it leaves the image and the hand does not: the hand is
 * the end away from the border (with the nearer end taken as the hand,
 * the forearm is kept and the fingers are cut off). With the frame
 * cropped above the forearm's end, so that neither end touches the
 * border, the nearer end is taken: the forearm. */
static void test_an_arm_towards_the_camera_is_not_the_hand(void **state)
{
    (void)state;
    scene *s = malloc(sizeof *s);
    draw_hand(s, 450.0, 0, 0);
    const int cv = 110, r = 30;
    for (size_t i = 0; i < (size_t)W * H; i++)
        if (s->what[i] == FOREARM) {
            const int v = (int)(i / W);
            s->depth[i] = (uint16_t)lrint(450.0 - 8.0 - 0.5 * fmax(0.0, v - (cv + r - 5)));
        }
    /* the wrist is found farther from the tip here (165 mm measured): the
     * nearer forearm is narrower in mm */
    ht_segment_info info;
    expect_the_hand(s, NULL, "arm towards the camera", 200.0, &info);
    assert_true(info.forearm_pixels > 500);
    uint16_t *hand = malloc(sizeof s->depth);
    for (size_t i = (size_t)(H - 3) * W; i < (size_t)W * H; i++) { /* off the bottom edge */
        s->depth[i] = 0;
        s->what[i] = BG;
    }
    assert_int_equal(HT_OK, ht_segment_hand(&s->cam, s->depth, NULL, hand, &info, NULL, 0));
    print_message("cropped: axis (%.2f, %.2f, %.2f)\n", info.axis[0], info.axis[1], info.axis[2]);
    assert_true(info.axis[1] > 0.8); /* the hand's end taken at the bottom */
    free(hand);
    free(s);
}

/* An arm that joins the body in depth: one blob of hand, arm and body; its
 * part near the camera is the hand. */
static void test_an_arm_joined_to_the_body(void **state)
{
    (void)state;
    scene *s = malloc(sizeof *s);
    draw_hand(s, 450.0, 1, 1);
    assert_true(expect_the_hand(s, NULL, "arm joined to the body", 160.0, NULL) > 100);
    free(s);
}

/* A finger crossing in front of the others by more than the depth step is
 * a blob of its own beside the hand: it is the hand's. */
static void test_a_finger_in_front_is_merged(void **state)
{
    (void)state;
    scene *s = malloc(sizeof *s);
    draw_hand(s, 450.0, 1, 0);
    int moved = 0;
    for (size_t i = 0; i < (size_t)W * H; i++) {
        const int u = (int)(i % W), v = (int)(i / W);
        if (s->what[i] == FINGER && u >= 155 && u < 165 && v < 110 - 30 - 20) {
            s->depth[i] = (uint16_t)(s->depth[i] - 25); /* 25 mm nearer */
            moved++;
        }
    }
    assert_true(moved > 100);
    expect_the_hand(s, NULL, "a finger 25 mm in front", 160.0, NULL);
    ht_segment_options o;
    ht_segment_options_default(&o);
    o.merge_mm = 10; /* within 10 mm: no longer merged */
    uint16_t *hand = malloc(sizeof s->depth);
    assert_int_equal(HT_OK, ht_segment_hand(&s->cam, s->depth, &o, hand, NULL, NULL, 0));
    const tally t = count(s, hand, o.forearm_keep_mm);
    assert_int_equal(t.hand - t.hand_kept, moved);
    free(hand);
    free(s);
}

/* No hand, and misuse: exact statuses. */
static void test_no_hand_and_misuse(void **state)
{
    (void)state;
    scene *s = malloc(sizeof *s);
    memset(s, 0, sizeof *s);
    ht_camera_default(&s->cam);
    uint16_t *hand = malloc(sizeof s->depth);
    char err[256];
    /* all zero */
    assert_int_equal(HT_ERR_NO_HAND,
                     ht_segment_hand(&s->cam, s->depth, NULL, hand, NULL, err, sizeof err));
    /* all background, beyond the range */
    for (size_t i = 0; i < (size_t)W * H; i++)
        s->depth[i] = 2500;
    assert_int_equal(HT_ERR_NO_HAND,
                     ht_segment_hand(&s->cam, s->depth, NULL, hand, NULL, err, sizeof err));
    assert_non_null(strstr(err, "no hand"));
    /* only small specks */
    memset(s->depth, 0, sizeof s->depth);
    for (int k = 0; k < 20; k++)
        s->depth[(size_t)(10 + 10 * k) * W + 15 * k] = 500;
    assert_int_equal(HT_ERR_NO_HAND,
                     ht_segment_hand(&s->cam, s->depth, NULL, hand, NULL, err, sizeof err));
    for (size_t i = 0; i < (size_t)W * H; i++)
        assert_int_equal(hand[i], 0);
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_segment_hand(NULL, s->depth, NULL, hand, NULL, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_segment_hand(&s->cam, NULL, NULL, hand, NULL, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_segment_hand(&s->cam, s->depth, NULL, NULL, NULL, err, sizeof err));
    ht_segment_options o;
    double *fields[] = {&o.step_mm, &o.min_area_mm2, &o.max_area_mm2, &o.max_extent_mm,
                        &o.near_mm, &o.merge_mm, &o.forearm_keep_mm, &o.depth_min_mm};
    const double bad[] = {NAN, -1.0, INFINITY};
    for (size_t f = 0; f < sizeof fields / sizeof fields[0]; f++)
        for (size_t b = 0; b < 3; b++) {
            ht_segment_options_default(&o);
            *fields[f] = bad[b];
            assert_int_equal(HT_ERR_INVALID_ARG, ht_segment_hand(&s->cam, s->depth, &o, hand,
                                                                 NULL, err, sizeof err));
        }
    ht_segment_options_default(&o);
    o.depth_min_mm = 900;
    o.depth_max_mm = 100;
    assert_int_equal(HT_ERR_INVALID_ARG,
                     ht_segment_hand(&s->cam, s->depth, &o, hand, NULL, err, sizeof err));
    free(hand);
    free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_hand_and_no_more_of_the_forearm),
        cmocka_unit_test(test_an_arm_joined_to_the_body),
        cmocka_unit_test(test_a_bent_wrist_keeps_the_hands_axis),
        cmocka_unit_test(test_an_arm_towards_the_camera_is_not_the_hand),
        cmocka_unit_test(test_a_finger_in_front_is_merged),
        cmocka_unit_test(test_no_hand_and_misuse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
