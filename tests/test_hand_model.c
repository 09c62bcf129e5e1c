/* Hand model: forward kinematics against hand-worked poses, bone lengths,
 * geometry, limits, the hand-shape JSON reader and misuse.
 *
 * Conventions under test (hand_model.c): palm frame = camera axes at rest,
 * fingers along -y, thumb +x, palm normal -z. Base joint R = Rz(abd) Rx(flex)
 * with Rx(+a) turning a bone (0, -1, 0) into (0, -cos a, -sin a) and Rz(+a)
 * into (sin a, -cos a, 0). Thumb rest frame Rz(35 deg) Rx(20 deg) Ry(60 deg). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "hand_model.h"
#include "handtrack.h"

#define PI 3.14159265358979323846
#define DEG(x) ((x) * (PI / 180.0))

/* The default hand, written out independently of hand_shape.c. */
static const double W = 85, L = 95, T = 28;
static const double BASE[5][3] = {
    {22, 30, -5}, {27, -43, 0}, {8, -47, 0}, {-11, -46.5, 0}, {-28, -42.5, 0}};
static const double LEN[5][3] = {
    {45, 33, 25}, {40, 24, 18}, {45, 28, 19}, {42, 27, 19}, {33, 20, 17}};
static const double RAD[5][4] = {{11, 10, 9, 8},
                                 {10, 9, 8, 7.5},
                                 {10.5, 9.5, 8.5, 7.5},
                                 {10, 9, 8, 7.5},
                                 {8.5, 7.5, 7, 6.5}};

static void assert_near(double want, double got, double tol)
{
    if (!(fabs(want - got) <= tol))
        fail_msg("want %.12g, got %.12g (tolerance %g)", want, got, tol);
}

static void assert_vec_near(const double want[3], const double got[3], double tol)
{
    for (int i = 0; i < 3; i++)
        assert_near(want[i], got[i], tol);
}

static double dist(const double a[3], const double b[3])
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

/* Deterministic uniform numbers in [lo, hi] (xorshift64*). */
static double urand(uint64_t *st, double lo, double hi)
{
    *st ^= *st >> 12;
    *st ^= *st << 25;
    *st ^= *st >> 27;
    uint64_t r = *st * 2685821657736338717ull;
    return lo + (hi - lo) * ((double)(r >> 11) / 9007199254740992.0);
}

static void kp_of(const ht_hand_shape *s, const ht_pose *p, double kp[21][3])
{
    assert_int_equal(HT_OK, hm_keypoints(s, p, kp));
}

/* Keypoint index of joint k of finger f. */
static int kpi(int f, int k)
{
    return 1 + 4 * f + k;
}

/* The relaxed thumb's direction and its flexion direction (local -y and -z
 * of Rz(a) Rx(b) Ry(c)), multiplied out by hand:
 *   Ry(c) (0, -1, 0) = (0, -1, 0)
 *   Rx(b) (0, -1, 0) = (0, -cos b, -sin b)
 *   Rz(a) (x, y, z)  = (cos a x - sin a y, sin a x + cos a y, z)
 *   => dir = (sin a cos b, -cos a cos b, -sin b)
 *   Ry(c) (0, 0, 1) = (sin c, 0, cos c); Rx(b) -> (sin c, -sin b cos c, cos b cos c)
 *   Rz(a) -> (cos a sin c + sin a sin b cos c, sin a sin c - cos a sin b cos c,
 *             cos b cos c); flexion moves towards minus that. */
static void thumb_dirs(double dir[3], double flex_dir[3])
{
    double a = DEG(35), b = DEG(20), c = DEG(60);
    dir[0] = sin(a) * cos(b);
    dir[1] = -cos(a) * cos(b);
    dir[2] = -sin(b);
    flex_dir[0] = -(cos(a) * sin(c) + sin(a) * sin(b) * cos(c));
    flex_dir[1] = -(sin(a) * sin(c) - cos(a) * sin(b) * cos(c));
    flex_dir[2] = -(cos(b) * cos(c));
}

/* ---------------------------------------------------------------------- */

static void test_default_shape_is_the_documented_hand(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    assert_true(s.scale == 1.0);
    assert_true(s.palm_width_mm == W && s.palm_length_mm == L &&
                s.palm_thickness_mm == T);
    for (int f = 0; f < 5; f++) {
        for (int i = 0; i < 3; i++) {
            assert_true(s.finger_base_mm[f][i] == BASE[f][i]);
            assert_true(s.finger_length_mm[f][i] == LEN[f][i]);
        }
        for (int i = 0; i < 4; i++)
            assert_true(s.finger_radius_mm[f][i] == RAD[f][i]);
    }
    assert_int_equal(HT_OK, ht_hand_shape_check(&s, NULL, 0));
}

static void test_rest_pose_keypoints_match_hand_computation(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    ht_pose p;
    ht_pose_default(&p);
    const double t[3] = {0, 0, 450};
    for (int i = 0; i < HT_POSE_DOF; i++)
        assert_true(p.p[i] == (i == HT_PALM_TZ ? 450.0 : 0.0));
    double kp[21][3];
    kp_of(&s, &p, kp);

    /* wrist: palm +y end, (0, L/2, 0) from the palm centre */
    double w[3] = {0, L / 2, 450};
    assert_vec_near(w, kp[HT_KP_WRIST], 1e-12);
    /* straight fingers: base + (0, -(l1 + ... + lk), 0) */
    for (int f = 1; f < 5; f++) {
        double y = BASE[f][1];
        for (int k = 0; k < 4; k++) {
            if (k > 0)
                y -= LEN[f][k - 1];
            double want[3] = {BASE[f][0] + t[0], y + t[1], BASE[f][2] + t[2]};
            assert_vec_near(want, kp[kpi(f, k)], 1e-12);
        }
    }
    /* index tip by hand: (27, -43 - 40 - 24 - 18, 0) + t */
    double tip[3] = {27, -125, 450};
    assert_vec_near(tip, kp[HT_KP_INDEX_TIP], 1e-12);
    /* thumb: a straight chain along the relaxed direction */
    double d[3], fd[3];
    thumb_dirs(d, fd);
    double acc = 0;
    for (int k = 0; k < 4; k++) {
        if (k > 0)
            acc += LEN[0][k - 1];
        double want[3];
        for (int i = 0; i < 3; i++)
            want[i] = BASE[0][i] + t[i] + acc * d[i];
        assert_vec_near(want, kp[kpi(0, k)], 1e-9);
    }
    /* and the public call gives the same with the default (NULL) shape */
    double flat[63];
    assert_int_equal(HT_OK, ht_pose_keypoints(NULL, &p, flat));
    for (int i = 0; i < 21; i++)
        assert_vec_near(kp[i], flat + 3 * i, 0.0);
}

static void test_palm_translation_shifts_every_keypoint(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    uint64_t rs = 42;
    for (int n = 0; n < 50; n++) {
        ht_pose p;
        for (int i = 0; i < HT_POSE_DOF; i++)
            p.p[i] = urand(&rs, -1.0, 1.0);
        double kp0[21][3], kp1[21][3];
        kp_of(&s, &p, kp0);
        double dt[3] = {urand(&rs, -300, 300), urand(&rs, -300, 300),
                        urand(&rs, -300, 300)};
        for (int i = 0; i < 3; i++)
            p.p[HT_PALM_TX + i] += dt[i];
        kp_of(&s, &p, kp1);
        for (int k = 0; k < 21; k++)
            for (int i = 0; i < 3; i++)
                assert_near(kp0[k][i] + dt[i], kp1[k][i], 1e-9);
    }
}

static void test_palm_rotation_maps_rest_keypoints(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    ht_pose p;
    ht_pose_default(&p);
    p.p[HT_PALM_TX] = 10;
    p.p[HT_PALM_TY] = -20;
    double rest[21][3], kp[21][3];
    kp_of(&s, &p, rest);

    /* pi/2 about z: (x, y, z) -> (-y, x, z) about the palm centre */
    p.p[HT_PALM_RZ] = PI / 2;
    kp_of(&s, &p, kp);
    for (int k = 0; k < 21; k++) {
        double x = rest[k][0] - 10, y = rest[k][1] + 20, z = rest[k][2];
        double want[3] = {10 - y, -20 + x, z};
        assert_vec_near(want, kp[k], 1e-9);
    }
    /* the index tip, relative (27, -125, 0), goes to (125, 27, 0) */
    double tip[3] = {10 + 125, -20 + 27, 450};
    assert_vec_near(tip, kp[HT_KP_INDEX_TIP], 1e-9);

    /* pi about x: (x, y, z) -> (x, -y, -z): the palm faces away, fingers down */
    p.p[HT_PALM_RZ] = 0;
    p.p[HT_PALM_RX] = PI;
    kp_of(&s, &p, kp);
    for (int k = 0; k < 21; k++) {
        double want[3] = {rest[k][0], -20 - (rest[k][1] + 20), 450 - (rest[k][2] - 450)};
        assert_vec_near(want, kp[k], 1e-9);
    }
}

static void test_mcp_flexion_90_points_finger_towards_palm_side(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    for (int f = 1; f < 5; f++) {
        ht_pose p;
        ht_pose_default(&p);
        p.p[HT_FINGER_PARAM(f)] = PI / 2;
        double kp[21][3];
        kp_of(&s, &p, kp);
        /* Rx(90) (0, -1, 0) = (0, 0, -1): the whole finger points at the
         * camera, tip = base + (0, 0, -(l1 + l2 + l3)) */
        double l = LEN[f][0] + LEN[f][1] + LEN[f][2];
        double want[3] = {BASE[f][0], BASE[f][1], 450 + BASE[f][2] - l};
        assert_vec_near(want, kp[kpi(f, 3)], 1e-9);
    }
}

static void test_pip_flexion_90_bends_middle_and_distal_phalanges(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    ht_pose p;
    ht_pose_default(&p);
    p.p[HT_MIDDLE_PIP_FLEX] = PI / 2;
    double kp[21][3];
    kp_of(&s, &p, kp);
    /* tip = base + (0, -l1, -(l2 + l3)) = (8, -47 - 45, 450 - 47) */
    double tip[3] = {8, -92, 403};
    assert_vec_near(tip, kp[HT_KP_MIDDLE_TIP], 1e-9);
    /* MCP and PIP 90 each: (0,-1,0) -> (0,0,-1) -> (0,1,0): the middle and
     * distal phalanges run back towards the wrist, l1 in front of the palm:
     * tip = base + (0, l2 + l3, -l1) */
    p.p[HT_MIDDLE_MCP_FLEX] = PI / 2;
    kp_of(&s, &p, kp);
    double tip2[3] = {8, -47 + 28 + 19, 450 - 45};
    assert_vec_near(tip2, kp[HT_KP_MIDDLE_TIP], 1e-9);
    /* DIP 90 alone: tip = dip + (0, 0, -l3) */
    ht_pose_default(&p);
    p.p[HT_RING_DIP_FLEX] = PI / 2;
    kp_of(&s, &p, kp);
    double tip3[3] = {-11, -46.5 - 42 - 27, 450 - 19};
    assert_vec_near(tip3, kp[HT_KP_RING_TIP], 1e-9);
}

static void test_abduction_turns_about_palm_normal_towards_thumb(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    ht_pose p;
    ht_pose_default(&p);
    const double l = 40 + 24 + 18, a = 0.3;
    p.p[HT_INDEX_MCP_ABD] = a;
    double kp[21][3];
    kp_of(&s, &p, kp);
    /* Rz(a) (0, -1, 0) = (sin a, -cos a, 0) */
    double want[3] = {27 + l * sin(a), -43 - l * cos(a), 450};
    assert_vec_near(want, kp[HT_KP_INDEX_TIP], 1e-9);
    /* R = Rz(a) Rx(90): the flexed finger points at the camera whatever
     * the abduction, (0, 0, -1) */
    p.p[HT_INDEX_MCP_FLEX] = PI / 2;
    kp_of(&s, &p, kp);
    double want2[3] = {27, -43, 450 - l};
    assert_vec_near(want2, kp[HT_KP_INDEX_TIP], 1e-9);
    /* and the little finger also goes to +x with positive abduction */
    ht_pose_default(&p);
    p.p[HT_LITTLE_MCP_ABD] = PI / 2;
    kp_of(&s, &p, kp);
    double want3[3] = {-28 + 33 + 20 + 17, -42.5, 450};
    assert_vec_near(want3, kp[HT_KP_LITTLE_TIP], 1e-9);
}

static void test_thumb_flexion_moves_across_the_palm(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    ht_pose p;
    ht_pose_default(&p);
    p.p[HT_THUMB_IP_FLEX] = PI / 2;
    double kp[21][3];
    kp_of(&s, &p, kp);
    double d[3], fd[3];
    thumb_dirs(d, fd);
    /* IP at 90 deg: the distal phalanx runs along the flexion direction */
    double want[3];
    for (int i = 0; i < 3; i++)
        want[i] = kp[HT_KP_THUMB_IP][i] + 25 * fd[i];
    assert_vec_near(want, kp[HT_KP_THUMB_TIP], 1e-9);
    /* which is across the front of the palm: towards -x and -z */
    assert_true(fd[0] < -0.5 && fd[2] < -0.3);
    /* the same 90 deg at the CMC turns the whole thumb that way */
    ht_pose_default(&p);
    p.p[HT_THUMB_CMC_FLEX] = PI / 2;
    kp_of(&s, &p, kp);
    for (int i = 0; i < 3; i++)
        want[i] = BASE[0][i] + (i == 2 ? 450 : 0) + (45 + 33 + 25) * fd[i];
    assert_vec_near(want, kp[HT_KP_THUMB_TIP], 1e-9);
}

/* Distances that must never change: every bone, and the rigid palm (wrist,
 * thumb CMC and the four MCPs, all fixed in the palm frame). */
static void assert_lengths_kept(const ht_hand_shape *s, double kp[21][3],
                                double rest[21][3])
{
    for (int f = 0; f < 5; f++)
        for (int k = 0; k < 3; k++) {
            double want = s->scale * s->finger_length_mm[f][k];
            double got = dist(kp[kpi(f, k)], kp[kpi(f, k + 1)]);
            if (!(fabs(got - want) <= 1e-9 * want))
                fail_msg("finger %d bone %d: length %.15g, want %.15g", f, k, got, want);
        }
    const int rigid[6] = {HT_KP_WRIST, HT_KP_THUMB_CMC, HT_KP_INDEX_MCP,
                          HT_KP_MIDDLE_MCP, HT_KP_RING_MCP, HT_KP_LITTLE_MCP};
    for (int i = 0; i < 6; i++)
        for (int j = i + 1; j < 6; j++) {
            double want = dist(rest[rigid[i]], rest[rigid[j]]);
            double got = dist(kp[rigid[i]], kp[rigid[j]]);
            if (!(fabs(got - want) <= 1e-9 * want))
                fail_msg("palm %d-%d: %.15g, want %.15g", rigid[i], rigid[j], got, want);
        }
}

static void test_keypoints_keep_bone_lengths(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    s.scale = 1.1;
    ht_pose lo, hi, p;
    ht_pose_limits(&lo, &hi);
    ht_pose_default(&p);
    double rest[21][3], kp[21][3];
    kp_of(&s, &p, rest);
    uint64_t rs = 7;
    for (int n = 0; n < 2000; n++) {
        const int inside = n < 1000;
        for (int i = 0; i < HT_POSE_DOF; i++) {
            if (i < 3)
                p.p[i] = urand(&rs, -2000, 2000);
            else if (inside)
                p.p[i] = urand(&rs, lo.p[i], hi.p[i]);
            else
                p.p[i] = urand(&rs, -20, 20); /* far outside every limit */
        }
        kp_of(&s, &p, kp);
        assert_lengths_kept(&s, kp, rest);
    }
}

static void test_keypoints_scale_with_shape_scale(void **state)
{
    (void)state;
    ht_hand_shape s1, s2;
    ht_hand_shape_default(&s1);
    s2 = s1;
    s2.scale = 1.3;
    uint64_t rs = 99;
    for (int n = 0; n < 100; n++) {
        ht_pose p;
        for (int i = 0; i < HT_POSE_DOF; i++)
            p.p[i] = i < 3 ? 0.0 : urand(&rs, -1.5, 1.5);
        double a[21][3], b[21][3];
        kp_of(&s1, &p, a);
        kp_of(&s2, &p, b);
        for (int k = 0; k < 21; k++)
            for (int i = 0; i < 3; i++)
                assert_near(1.3 * a[k][i], b[k][i], 1e-9);
    }
}

static void test_geometry_spheres_and_cones_follow_the_chains(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    s.scale = 0.9;
    uint64_t rs = 5;
    for (int n = 0; n < 50; n++) {
        ht_pose p;
        for (int i = 0; i < HT_POSE_DOF; i++)
            p.p[i] = i < 3 ? urand(&rs, -100, 100) + (i == 2 ? 500 : 0)
                           : urand(&rs, -1.5, 1.5);
        double kp[21][3];
        kp_of(&s, &p, kp);
        hm_geometry g;
        assert_int_equal(HT_OK, hm_geometry_of(&s, &p, &g));
        assert_int_equal(20, g.n_spheres);
        assert_int_equal(15, g.n_cones);
        assert_int_equal(3, g.n_patches);
        for (int f = 0; f < 5; f++) {
            for (int k = 0; k < 4; k++) {
                const hm_sphere *sp = &g.spheres[4 * f + k];
                assert_vec_near(kp[kpi(f, k)], sp->c, 1e-12);
                assert_near(0.9 * RAD[f][k], sp->r, 1e-12);
            }
            for (int k = 0; k < 3; k++) {
                const hm_cone *c = &g.cones[3 * f + k];
                assert_vec_near(kp[kpi(f, k)], c->a, 1e-12);
                assert_vec_near(kp[kpi(f, k + 1)], c->b, 1e-12);
                assert_near(0.9 * RAD[f][k], c->ra, 1e-12);
                assert_near(0.9 * RAD[f][k + 1], c->rb, 1e-12);
            }
        }
    }
}

/* m * (s, 1) */
static void patch_point(const hm_patch *pt, const double sv[3], double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = pt->m[i][0] * sv[0] + pt->m[i][1] * sv[1] + pt->m[i][2] * sv[2] +
                 pt->m[i][3];
}

static void test_palm_caps_close_the_truncated_ellipsoid(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    ht_pose p;
    ht_pose_default(&p);
    p.p[HT_PALM_RX] = 0.4;
    p.p[HT_PALM_RY] = -0.7;
    p.p[HT_PALM_RZ] = 1.1;
    p.p[HT_PALM_TX] = 30;
    hm_geometry g;
    assert_int_equal(HT_OK, hm_geometry_of(&s, &p, &g));
    const hm_patch *mid = &g.patches[0], *wcap = &g.patches[1], *kcap = &g.patches[2];
    double t = mid->yhi;
    assert_true(t > 0 && t < 1);
    assert_near(-t, mid->ylo, 0.0);
    assert_near(0.0, wcap->ylo, 0.0);
    assert_near(1.0, wcap->yhi, 0.0);
    assert_near(-1.0, kcap->ylo, 0.0);
    assert_near(0.0, kcap->yhi, 0.0);
    double k = sqrt(1 - t * t);
    for (int n = 0; n < 36; n++) {
        double th = 2 * PI * n / 36;
        /* the cut ellipse, on the truncated ellipsoid and on the cap */
        double sm[3] = {k * cos(th), t, k * sin(th)}, sc[3] = {cos(th), 0, sin(th)};
        double a[3], b[3];
        patch_point(mid, sm, a);
        patch_point(wcap, sc, b);
        assert_vec_near(a, b, 1e-9);
        sm[1] = -t;
        patch_point(mid, sm, a);
        patch_point(kcap, sc, b);
        assert_vec_near(a, b, 1e-9);
    }
    /* the wrist cap's apex is the wrist keypoint; the palm is L long */
    double kp[21][3];
    kp_of(&s, &p, kp);
    double apex[3], apex2[3];
    const double up[3] = {0, 1, 0}, down[3] = {0, -1, 0};
    patch_point(wcap, up, apex);
    patch_point(kcap, down, apex2);
    assert_vec_near(kp[HT_KP_WRIST], apex, 1e-9);
    assert_near(L, dist(apex, apex2), 1e-9);
    /* widest at the centre: W across, T thick */
    double c[3] = {mid->m[0][3], mid->m[1][3], mid->m[2][3]};
    const double ex[3] = {1, 0, 0}, ez[3] = {0, 0, 1};
    double px[3], pz[3];
    patch_point(mid, ex, px);
    patch_point(mid, ez, pz);
    assert_near(W / 2, dist(c, px), 1e-9);
    assert_near(T / 2, dist(c, pz), 1e-9);
    assert_vec_near(p.p + HT_PALM_TX, c, 1e-12);
}

static void test_mcp_joints_sit_on_the_palm_edge(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    ht_pose p;
    ht_pose_default(&p);
    hm_geometry g;
    assert_int_equal(HT_OK, hm_geometry_of(&s, &p, &g));
    const hm_patch *kc = &g.patches[2];
    /* rest pose: the map is diagonal, so s = (x - centre) / semi-axes */
    for (int f = 1; f < 5; f++) {
        const double *c = g.spheres[4 * f].c;
        double sv[3];
        for (int i = 0; i < 3; i++)
            sv[i] = (c[i] - kc->m[i][3]) / kc->m[i][i];
        double r = sqrt(sv[0] * sv[0] + sv[1] * sv[1] + sv[2] * sv[2]);
        /* on the knuckle cap within 1 mm, on its distal half */
        double surf_y = kc->m[1][3] + kc->m[1][1] * sv[1] / r;
        assert_near(c[1], surf_y, 1.0);
        assert_true(sv[1] < 0);
    }
}

static void test_bounds_contain_all_geometry_tightly(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    uint64_t rs = 11;
    for (int n = 0; n < 20; n++) {
        ht_pose p;
        for (int i = 0; i < HT_POSE_DOF; i++)
            p.p[i] = i < 3 ? urand(&rs, -100, 100) : urand(&rs, -PI, PI);
        hm_geometry g;
        assert_int_equal(HT_OK, hm_geometry_of(&s, &p, &g));
        double lo[3], hi[3];
        hm_geometry_bounds(&g, lo, hi);
        /* brute force: sphere extents and dense samples of every patch */
        double blo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL};
        double bhi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
        for (int k = 0; k < g.n_spheres; k++)
            for (int i = 0; i < 3; i++) {
                blo[i] = fmin(blo[i], g.spheres[k].c[i] - g.spheres[k].r);
                bhi[i] = fmax(bhi[i], g.spheres[k].c[i] + g.spheres[k].r);
            }
        for (int k = 0; k < g.n_patches; k++) {
            const hm_patch *pt = &g.patches[k];
            for (int a = 0; a <= 200; a++) {
                double sy = pt->ylo + (pt->yhi - pt->ylo) * a / 200.0;
                double rr = sqrt(fmax(0.0, 1 - sy * sy));
                for (int b = 0; b < 200; b++) {
                    double th = 2 * PI * b / 200;
                    double sv[3] = {rr * cos(th), sy, rr * sin(th)}, x[3];
                    patch_point(pt, sv, x);
                    for (int i = 0; i < 3; i++) {
                        blo[i] = fmin(blo[i], x[i]);
                        bhi[i] = fmax(bhi[i], x[i]);
                    }
                }
            }
        }
        double kp[21][3];
        kp_of(&s, &p, kp);
        for (int i = 0; i < 3; i++) {
            assert_true(lo[i] <= blo[i] + 1e-9 && hi[i] >= bhi[i] - 1e-9);
            /* tight: no more than the sampling error (< 0.1 mm) over */
            assert_true(blo[i] - lo[i] < 0.1 && hi[i] - bhi[i] < 0.1);
            for (int k = 0; k < 21; k++)
                assert_true(kp[k][i] >= lo[i] && kp[k][i] <= hi[i]);
        }
    }
}

/* hm_geometry_near() from a pose that differs in some fingers (or in the
 * palm) gives hm_geometry_of()'s geometry byte for byte, in place or not;
 * hm_fingers_apart() counts the fingers that differ. */
static void test_geometry_near_equals_the_whole_computation(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    s.scale = 1.07;
    uint64_t rs = 23;
    int fingers_seen[HT_NUM_FINGERS] = {0};
    for (int n = 0; n < 400; n++) {
        ht_pose a, b;
        for (int i = 0; i < HT_POSE_DOF; i++)
            a.p[i] = i < 3 ? urand(&rs, -100, 100) + (i == 2 ? 600 : 0) : urand(&rs, -1.5, 1.5);
        b = a;
        /* one to five fingers moved, one angle each or all four; every
         * 8th pair the palm too (one parameter) */
        int moved[HT_NUM_FINGERS] = {0}, n_moved = 0;
        const int k = 1 + (int)urand(&rs, 0, 4.999);
        for (int j = 0; j < k; j++) {
            const int f = (int)urand(&rs, 0, 4.999), q = (int)urand(&rs, 0, 4.999);
            for (int i = 0; i < 4; i++)
                if (q == 4 || i == q)
                    b.p[HT_FINGER_PARAM(f) + i] += urand(&rs, 0.01, 0.3);
            n_moved += !moved[f];
            moved[f] = 1;
        }
        const int palm = n % 8 == 7;
        if (palm)
            b.p[(int)urand(&rs, 0, 5.999)] += 0.5;
        assert_int_equal(palm ? -1 : n_moved, hm_fingers_apart(&b, &a));
        assert_int_equal(palm ? -1 : n_moved, hm_fingers_apart(&a, &b));
        assert_int_equal(0, hm_fingers_apart(&a, &a));
        for (int f = 0; f < HT_NUM_FINGERS; f++)
            fingers_seen[f] += moved[f];
        hm_geometry ga, gb, want, in_place;
        memset(&gb, 0x5a, sizeof gb); /* no byte left from before */
        assert_int_equal(HT_OK, hm_geometry_of(&s, &a, &ga));
        assert_int_equal(HT_OK, hm_geometry_of(&s, &b, &want));
        assert_int_equal(HT_OK, hm_geometry_near(&s, &b, &a, &ga, &gb));
        assert_memory_equal(&want, &gb, sizeof want);
        in_place = ga;
        assert_int_equal(HT_OK, hm_geometry_near(&s, &b, &a, &in_place, &in_place));
        assert_memory_equal(&want, &in_place, sizeof want);
    }
    for (int f = 0; f < HT_NUM_FINGERS; f++)
        assert_true(fingers_seen[f] > 20);
    /* a bad pose is refused as by hm_geometry_of() */
    ht_pose a, bad;
    ht_pose_default(&a);
    bad = a;
    bad.p[HT_FINGER_PARAM(2)] = NAN;
    hm_geometry ga, gb;
    assert_int_equal(HT_OK, hm_geometry_of(&s, &a, &ga));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_geometry_near(&s, &bad, &a, &ga, &gb));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_geometry_near(&s, NULL, &a, &ga, &gb));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_geometry_near(NULL, &a, &a, &ga, &gb));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_geometry_near(&s, &a, &a, &ga, NULL));
    /* no near pose: the whole computation */
    assert_int_equal(HT_OK, hm_geometry_near(&s, &a, NULL, NULL, &gb));
    assert_memory_equal(&ga, &gb, sizeof ga);
}

static void test_limits_are_ordered_and_hold_the_default_pose(void **state)
{
    (void)state;
    ht_pose lo, hi, d;
    ht_pose_limits(&lo, &hi);
    ht_pose_default(&d);
    for (int i = 0; i < HT_POSE_DOF; i++) {
        assert_true(lo.p[i] < hi.p[i]);
        assert_true(d.p[i] >= lo.p[i] && d.p[i] <= hi.p[i]);
    }
    for (int i = 0; i < 3; i++) {
        assert_true(lo.p[HT_PALM_TX + i] == -HUGE_VAL && hi.p[HT_PALM_TX + i] == HUGE_VAL);
        assert_near(-PI, lo.p[HT_PALM_RX + i], 1e-15);
        assert_near(PI, hi.p[HT_PALM_RX + i], 1e-15);
    }
    /* the figures of the brief */
    assert_near(-0.35, lo.p[HT_MIDDLE_MCP_FLEX], 0);
    assert_near(1.6, hi.p[HT_MIDDLE_MCP_FLEX], 0);
    assert_near(0.0, lo.p[HT_RING_PIP_FLEX], 0);
    assert_near(1.9, hi.p[HT_RING_PIP_FLEX], 0);
    assert_near(-0.1, lo.p[HT_INDEX_DIP_FLEX], 0);
    assert_near(1.4, hi.p[HT_INDEX_DIP_FLEX], 0);
    assert_near(-0.5, lo.p[HT_THUMB_CMC_FLEX], 0);
    assert_near(1.2, hi.p[HT_THUMB_CMC_ABD], 0);
    /* the index spreads further towards +x, the little one towards -x */
    assert_true(hi.p[HT_INDEX_MCP_ABD] > hi.p[HT_MIDDLE_MCP_ABD]);
    assert_true(lo.p[HT_LITTLE_MCP_ABD] < lo.p[HT_MIDDLE_MCP_ABD]);
    /* either pointer may be NULL */
    ht_pose lo2, hi2;
    ht_pose_limits(&lo2, NULL);
    ht_pose_limits(NULL, &hi2);
    ht_pose_limits(NULL, NULL);
    assert_memory_equal(&lo, &lo2, sizeof lo);
    assert_memory_equal(&hi, &hi2, sizeof hi);
}

static void test_joint_names_are_h_anim(void **state)
{
    (void)state;
    assert_string_equal("r_carpometacarpal_1", hm_joint_name(0, 0));
    assert_string_equal("r_metacarpophalangeal_1", hm_joint_name(0, 1));
    assert_string_equal("r_carpal_interphalangeal_1", hm_joint_name(0, 2));
    assert_string_equal("r_carpal_distal_phalanx_1_tip", hm_joint_name(0, 3));
    char want[64];
    for (int f = 1; f < 5; f++) {
        snprintf(want, sizeof want, "r_metacarpophalangeal_%d", f + 1);
        assert_string_equal(want, hm_joint_name(f, 0));
        snprintf(want, sizeof want, "r_carpal_proximal_interphalangeal_%d", f + 1);
        assert_string_equal(want, hm_joint_name(f, 1));
        snprintf(want, sizeof want, "r_carpal_distal_interphalangeal_%d", f + 1);
        assert_string_equal(want, hm_joint_name(f, 2));
        snprintf(want, sizeof want, "r_carpal_distal_phalanx_%d_tip", f + 1);
        assert_string_equal(want, hm_joint_name(f, 3));
        snprintf(want, sizeof want, "r_carpal_middle_phalanx_%d", f + 1);
        assert_string_equal(want, hm_segment_name(f, 1));
    }
    assert_string_equal("r_metacarpal_1", hm_segment_name(0, 0));
    assert_null(hm_joint_name(-1, 0));
    assert_null(hm_joint_name(5, 0));
    assert_null(hm_joint_name(0, 4));
    assert_null(hm_segment_name(0, 3));
    assert_null(hm_segment_name(5, 0));
}

static void test_rotvec_matches_rodrigues(void **state)
{
    (void)state;
    double r[3][3];
    const double rz[3] = {0, 0, PI / 2};
    hm_rotvec_to_matrix(rz, r);
    const double want[3][3] = {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}};
    for (int i = 0; i < 3; i++)
        assert_vec_near(want[i], r[i], 1e-15);
    /* tiny vectors: R = I + [v]x to first order */
    const double v[3] = {1e-9, -2e-9, 3e-9};
    hm_rotvec_to_matrix(v, r);
    const double w2[3][3] = {{1, -3e-9, -2e-9}, {3e-9, 1, -1e-9}, {2e-9, 1e-9, 1}};
    for (int i = 0; i < 3; i++)
        assert_vec_near(w2[i], r[i], 1e-17);
    /* against the axis-angle form cos I + sin [u]x + (1 - cos) u u^T over
     * angles from 1e-8 to 3 rad, across any small-angle switch */
    const double u[3] = {2.0 / 7, -3.0 / 7, 6.0 / 7};
    for (double th = 1e-8; th < 3.0; th *= 1.7) {
        const double rv[3] = {th * u[0], th * u[1], th * u[2]};
        hm_rotvec_to_matrix(rv, r);
        double c = cos(th), sn = sin(th);
        const double ux[3][3] = {{0, -u[2], u[1]}, {u[2], 0, -u[0]}, {-u[1], u[0], 0}};
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                assert_near((i == j ? c : 0.0) + sn * ux[i][j] + (1 - c) * u[i] * u[j],
                            r[i][j], 1e-14);
    }
    /* random: orthonormal, keeps its axis, turns a perpendicular by the angle */
    uint64_t rs = 3;
    for (int n = 0; n < 200; n++) {
        double rv[3] = {urand(&rs, -3, 3), urand(&rs, -3, 3), urand(&rs, -3, 3)};
        double th = sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]);
        hm_rotvec_to_matrix(rv, r);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double d = r[0][i] * r[0][j] + r[1][i] * r[1][j] + r[2][i] * r[2][j];
                assert_near(i == j ? 1.0 : 0.0, d, 1e-12);
            }
        for (int i = 0; i < 3; i++)
            assert_near(rv[i], r[i][0] * rv[0] + r[i][1] * rv[1] + r[i][2] * rv[2],
                        1e-12);
        double tr = r[0][0] + r[1][1] + r[2][2];
        assert_near(cos(th), (tr - 1) / 2, 1e-12);
    }
}

/* ---------------------------------------------------------------------- */
/* JSON                                                                    */
/* ---------------------------------------------------------------------- */

static char tmpdir[256];

static int json_setup(void **state)
{
    (void)state;
    snprintf(tmpdir, sizeof tmpdir, "/tmp/ht_test_hand_model_XXXXXX");
    return mkdtemp(tmpdir) ? 0 : -1;
}

static int json_teardown(void **state)
{
    (void)state;
    /* files a failed test may have left */
    static const char *const left[] = {"bad.json", "partial.json", "written.json"};
    char path[512];
    for (int i = 0; i < 3; i++) {
        snprintf(path, sizeof path, "%s/%s", tmpdir, left[i]);
        unlink(path);
    }
    return rmdir(tmpdir);
}

/* Writes text to tmpdir/name; fills path. */
static void write_file(const char *name, const char *text, char *path, size_t n)
{
    snprintf(path, n, "%s/%s", tmpdir, name);
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    fputs(text, fp);
    assert_int_equal(0, fclose(fp));
}

/* The shipped shapes, shapes/ beside tests/ (this source file's folder). */
static void shape_file(const char *name, char *path, size_t n)
{
    const char *file = __FILE__;
    const char *slash = strrchr(file, '/');
    int dir_len = slash ? (int)(slash - file) : 1;
    snprintf(path, n, "%.*s/../shapes/%s", dir_len, slash ? file : ".", name);
}

/* A valid hand that differs from the default in every field, to read a
 * file into: what the file does not set shows. */
static void other_hand(ht_hand_shape *s)
{
    ht_hand_shape_default(s);
    s->scale = 2;
    s->palm_width_mm = s->palm_length_mm = s->palm_thickness_mm = 33;
    for (int f = 0; f < 5; f++) {
        for (int i = 0; i < 3; i++) {
            s->finger_base_mm[f][i] = 1;
            s->finger_length_mm[f][i] = 2;
        }
        for (int i = 0; i < 4; i++)
            s->finger_radius_mm[f][i] = 3;
    }
}

static void test_json_full_file_round_trips_the_default(void **state)
{
    (void)state;
    char path[512], err[256] = "";
    shape_file("default.json", path, sizeof path);
    ht_hand_shape s, d;
    ht_hand_shape_default(&d);
    /* start from a different (valid) hand: every value must come from the file */
    other_hand(&s);
    ht_status st = ht_hand_shape_read_json(path, &s, err, sizeof err);
    if (st != HT_OK)
        fail_msg("%s: %s", path, err);
    assert_memory_equal(&d, &s, sizeof s);
}

/* reference.md: httrack calibrate (ht_hand_shape_write_json()) writes every
 * key, numbers that read back bit for bit: read into a hand that differs in
 * every field, the file gives back the written hand exactly. */
static void test_json_writer_writes_every_key(void **state)
{
    (void)state;
    char path[512], err[256] = "";
    snprintf(path, sizeof path, "%s/written.json", tmpdir);
    ht_hand_shape w, s;
    ht_hand_shape_default(&w);
    w.scale = 1.0 / 3.0; /* all 17 digits matter */
    w.finger_length_mm[HT_RING][1] = 27.123456789012345;
    assert_int_equal(HT_OK, ht_hand_shape_write_json(path, &w, err, sizeof err));
    other_hand(&s);
    const ht_status st = ht_hand_shape_read_json(path, &s, err, sizeof err);
    if (st != HT_OK)
        fail_msg("%s: %s", path, err);
    assert_memory_equal(&w, &s, sizeof s);
    unlink(path);
}

static void test_json_partial_file_changes_only_its_keys(void **state)
{
    (void)state;
    char path[512], err[256] = "";
    write_file("partial.json",
               "{\"palm\": {\"width_mm\": 90}, \"fingers\": {\"ring\": "
               "{\"radii_mm\": [11, 10, 9, 8]}}}",
               path, sizeof path);
    ht_hand_shape s, d;
    ht_hand_shape_default(&s);
    ht_hand_shape_default(&d);
    assert_int_equal(HT_OK, ht_hand_shape_read_json(path, &s, err, sizeof err));
    d.palm_width_mm = 90;
    d.finger_radius_mm[HT_RING][0] = 11;
    d.finger_radius_mm[HT_RING][1] = 10;
    d.finger_radius_mm[HT_RING][2] = 9;
    d.finger_radius_mm[HT_RING][3] = 8;
    assert_memory_equal(&d, &s, sizeof s);
    unlink(path);

    /* the "different hand" example: 5% larger, longer middle and little */
    shape_file("large.json", path, sizeof path);
    ht_hand_shape_default(&s);
    ht_hand_shape_default(&d);
    ht_status st = ht_hand_shape_read_json(path, &s, err, sizeof err);
    if (st != HT_OK)
        fail_msg("%s: %s", path, err);
    d.scale = 1.05;
    d.finger_length_mm[HT_MIDDLE][0] = 47;
    d.finger_length_mm[HT_MIDDLE][1] = 29;
    d.finger_length_mm[HT_MIDDLE][2] = 20;
    d.finger_length_mm[HT_LITTLE][0] = 35;
    d.finger_length_mm[HT_LITTLE][1] = 21;
    assert_memory_equal(&d, &s, sizeof s);
}

/* Reads text as a shape file: the status, err holding the message, and the
 * shape untouched on failure. */
static ht_status read_text(const char *text, char *err, size_t n)
{
    char path[512];
    write_file("bad.json", text, path, sizeof path);
    ht_hand_shape s, d;
    ht_hand_shape_default(&s);
    d = s;
    err[0] = '\0';
    ht_status st = ht_hand_shape_read_json(path, &s, err, n);
    if (st != HT_OK)
        assert_memory_equal(&d, &s, sizeof s);
    unlink(path);
    return st;
}

static void assert_contains(const char *hay, const char *needle)
{
    if (!strstr(hay, needle))
        fail_msg("message \"%s\" does not contain \"%s\"", hay, needle);
}

static void test_json_bad_files_give_exact_status(void **state)
{
    (void)state;
    char err[256], path[512];
    ht_hand_shape s;
    ht_hand_shape_default(&s);

    snprintf(path, sizeof path, "%s/no_such_file.json", tmpdir);
    assert_int_equal(HT_ERR_IO, ht_hand_shape_read_json(path, &s, err, sizeof err));
    assert_contains(err, "no_such_file.json");
    assert_contains(err, strerror(ENOENT));

    /* a folder opens but does not read */
    assert_int_equal(HT_ERR_IO, ht_hand_shape_read_json(tmpdir, &s, err, sizeof err));
    assert_contains(err, strerror(EISDIR));

    assert_int_equal(HT_ERR_FORMAT, read_text("", err, sizeof err));
    assert_int_equal(HT_ERR_FORMAT, read_text("{\"scale\": 1.0,", err, sizeof err));
    assert_contains(err, "not valid JSON");
    assert_int_equal(HT_ERR_FORMAT, read_text("{\"scale\": 1} trailing", err, sizeof err));
    assert_int_equal(HT_ERR_FORMAT, read_text("[1, 2]", err, sizeof err));
    assert_contains(err, "object");

    assert_int_equal(HT_ERR_FORMAT, read_text("{\"sclae\": 1}", err, sizeof err));
    assert_contains(err, "\"sclae\"");
    assert_int_equal(HT_ERR_FORMAT,
                     read_text("{\"fingers\": {\"index\": {\"nail_mm\": 3}}}", err,
                               sizeof err));
    assert_contains(err, "\"fingers.index.nail_mm\"");
    assert_int_equal(HT_ERR_FORMAT,
                     read_text("{\"fingers\": {\"pinky\": {}}}", err, sizeof err));
    assert_contains(err, "\"fingers.pinky\"");
    assert_int_equal(HT_ERR_FORMAT, read_text("{\"scale\": 1, \"scale\": 2}", err,
                                              sizeof err));
    assert_contains(err, "twice");

    assert_int_equal(HT_ERR_FORMAT,
                     read_text("{\"palm\": {\"width_mm\": \"85\"}}", err, sizeof err));
    assert_contains(err, "palm.width_mm must be a number");
    assert_int_equal(HT_ERR_FORMAT, read_text("{\"scale\": true}", err, sizeof err));
    assert_contains(err, "scale");
    assert_int_equal(HT_ERR_FORMAT, read_text("{\"palm\": 3}", err, sizeof err));
    assert_contains(err, "palm must be an object");
    assert_int_equal(HT_ERR_FORMAT,
                     read_text("{\"fingers\": {\"ring\": {\"lengths_mm\": [1, 2]}}}", err,
                               sizeof err));
    assert_contains(err, "fingers.ring.lengths_mm has 2 values");
    assert_int_equal(HT_ERR_FORMAT,
                     read_text("{\"fingers\": {\"ring\": {\"base_mm\": [1, null, 2]}}}",
                               err, sizeof err));
    assert_contains(err, "fingers.ring.base_mm[1] must be a number");

    /* JSON has no NaN: a NaN literal is not JSON */
    assert_int_equal(HT_ERR_FORMAT, read_text("{\"scale\": NaN}", err, sizeof err));
    /* well-formed values that fail ht_hand_shape_check() get its status */
    assert_int_equal(HT_ERR_INVALID_ARG,
                     read_text("{\"fingers\": {\"index\": {\"lengths_mm\": [40, -24, 18]}}}",
                               err, sizeof err));
    assert_contains(err, "fingers.index.lengths_mm[1]");
    assert_int_equal(HT_ERR_INVALID_ARG, read_text("{\"scale\": 1e999}", err, sizeof err));
    assert_contains(err, "scale");
    assert_int_equal(HT_ERR_INVALID_ARG, read_text("{\"scale\": 0}", err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG,
                     read_text("{\"palm\": {\"thickness_mm\": 0}}", err, sizeof err));
    assert_contains(err, "palm.thickness_mm");
    assert_int_equal(HT_ERR_INVALID_ARG, read_text("{\"scale\": 1000}", err, sizeof err));

    /* and a good file still reads after all that */
    assert_int_equal(HT_OK, read_text("{}", err, sizeof err));

    /* NULL arguments; err may be NULL */
    assert_int_equal(HT_ERR_INVALID_ARG, ht_hand_shape_read_json(NULL, &s, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_hand_shape_read_json(path, NULL, NULL, 0));
    assert_int_equal(HT_ERR_IO, ht_hand_shape_read_json(path, &s, NULL, 0));
}

static void test_shape_check_rejects_bad_values(void **state)
{
    (void)state;
    ht_hand_shape s, d;
    ht_hand_shape_default(&d);
    char err[256];
    assert_int_equal(HT_ERR_INVALID_ARG, ht_hand_shape_check(NULL, err, sizeof err));
    s = d;
    s.scale = -1;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_hand_shape_check(&s, err, sizeof err));
    assert_contains(err, "scale");
    s = d;
    s.finger_radius_mm[HT_LITTLE][3] = NAN;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_hand_shape_check(&s, err, sizeof err));
    assert_contains(err, "fingers.little.radii_mm[3]");
    s = d;
    s.finger_base_mm[HT_THUMB][2] = INFINITY;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_hand_shape_check(&s, err, sizeof err));
    assert_contains(err, "fingers.thumb.base_mm[2]");
    s = d;
    s.palm_length_mm = 0;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_hand_shape_check(&s, NULL, 0));
    s = d;
    s.finger_base_mm[HT_INDEX][0] = -5; /* negative coordinates are fine */
    assert_int_equal(HT_OK, ht_hand_shape_check(&s, err, sizeof err));
}

static void test_misuse_gives_invalid_arg(void **state)
{
    (void)state;
    ht_hand_shape s;
    ht_hand_shape_default(&s);
    ht_pose p;
    ht_pose_default(&p);
    double kp[21][3], flat[63];
    hm_geometry g;
    assert_int_equal(HT_ERR_INVALID_ARG, hm_keypoints(NULL, &p, kp));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_keypoints(&s, NULL, kp));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_keypoints(&s, &p, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_geometry_of(NULL, &p, &g));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_geometry_of(&s, NULL, &g));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_geometry_of(&s, &p, NULL));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_pose_keypoints(&s, NULL, flat));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_pose_keypoints(&s, &p, NULL));
    const double bad[3] = {NAN, INFINITY, -INFINITY};
    for (int b = 0; b < 3; b++)
        for (int i = 0; i < HT_POSE_DOF; i++) {
            ht_pose q = p;
            q.p[i] = bad[b];
            assert_int_equal(HT_ERR_INVALID_ARG, hm_keypoints(&s, &q, kp));
            assert_int_equal(HT_ERR_INVALID_ARG, hm_geometry_of(&s, &q, &g));
            assert_int_equal(HT_ERR_INVALID_ARG, ht_pose_keypoints(NULL, &q, flat));
        }
    /* an invalid shape */
    s.scale = 0;
    assert_int_equal(HT_ERR_INVALID_ARG, hm_keypoints(&s, &p, kp));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_pose_keypoints(&s, &p, flat));
    assert_int_equal(HT_ERR_INVALID_ARG, hm_geometry_of(&s, &p, &g));
    /* the NULL-tolerant initializers */
    ht_pose_default(NULL);
    ht_hand_shape_default(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_shape_is_the_documented_hand),
        cmocka_unit_test(test_rest_pose_keypoints_match_hand_computation),
        cmocka_unit_test(test_palm_translation_shifts_every_keypoint),
        cmocka_unit_test(test_palm_rotation_maps_rest_keypoints),
        cmocka_unit_test(test_mcp_flexion_90_points_finger_towards_palm_side),
        cmocka_unit_test(test_pip_flexion_90_bends_middle_and_distal_phalanges),
        cmocka_unit_test(test_abduction_turns_about_palm_normal_towards_thumb),
        cmocka_unit_test(test_thumb_flexion_moves_across_the_palm),
        cmocka_unit_test(test_keypoints_keep_bone_lengths),
        cmocka_unit_test(test_keypoints_scale_with_shape_scale),
        cmocka_unit_test(test_geometry_spheres_and_cones_follow_the_chains),
        cmocka_unit_test(test_palm_caps_close_the_truncated_ellipsoid),
        cmocka_unit_test(test_mcp_joints_sit_on_the_palm_edge),
        cmocka_unit_test(test_bounds_contain_all_geometry_tightly),
        cmocka_unit_test(test_geometry_near_equals_the_whole_computation),
        cmocka_unit_test(test_limits_are_ordered_and_hold_the_default_pose),
        cmocka_unit_test(test_joint_names_are_h_anim),
        cmocka_unit_test(test_rotvec_matches_rodrigues),
        cmocka_unit_test_setup_teardown(test_json_full_file_round_trips_the_default,
                                        json_setup, json_teardown),
        cmocka_unit_test_setup_teardown(test_json_writer_writes_every_key, json_setup,
                                        json_teardown),
        cmocka_unit_test_setup_teardown(test_json_partial_file_changes_only_its_keys,
                                        json_setup, json_teardown),
        cmocka_unit_test_setup_teardown(test_json_bad_files_give_exact_status,
                                        json_setup, json_teardown),
        cmocka_unit_test(test_shape_check_rejects_bad_values),
        cmocka_unit_test(test_misuse_gives_invalid_arg),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
