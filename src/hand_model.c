/* Hand model: the H-Anim joint table with its limits, forward kinematics and
 * the quadric geometry of a pose.
 *
 * Frames and signs (see also hand_model.h and handtrack.h)
 * - Palm frame: origin at the palm centre; at the rest orientation its axes
 *   are the camera's: fingers towards -y, thumb towards +x, palm facing the
 *   camera (palm normal -z, back of the hand +z). The wrist keypoint is the
 *   palm's +y end on the mid-plane, (0, +palm_length / 2, 0).
 * - camera point = t + R(rv) * palm point, with t = pose[HT_PALM_TX..TZ] and
 *   R(rv) Rodrigues' matrix of rv = pose[HT_PALM_RX..RZ].
 * - Every finger chain has local frames whose -y axis runs along the bone.
 *   Rx(a) = [1 0 0; 0 c -s; 0 s c] and Rz(a) = [c -s 0; s c 0; 0 0 1] are the
 *   usual right-handed rotations. With a bone along (0, -1, 0):
 *     Rx(+a) turns it to (0, -cos a, -sin a): towards -z, the palm side
 *            (flexion);
 *     Rz(+a) turns it to (sin a, -cos a, 0): towards +x, the thumb side
 *            (abduction).
 * - Chain of finger f with rest frame B_f (identity for index..little, the
 *   thumb's below), base joint position b_f (shape.finger_base_mm) and
 *   phalanx lengths l1, l2, l3:
 *     R1 = R(rv) B_f Rz(base_abd) Rx(base_flex)    p0 = t + R(rv) b_f
 *     R2 = R1 Rx(middle_flex)                      p1 = p0 + R1 (0, -l1, 0)
 *     R3 = R2 Rx(distal_flex)                      p2 = p1 + R2 (0, -l2, 0)
 *                                                  p3 = p2 + R3 (0, -l3, 0)
 *   So abduction turns about the (rest) palm normal, flexion about the
 *   abducted bone's x axis, and bone lengths are kept exactly by
 *   construction.
 * - Thumb rest frame: B_thumb = Rz(35 deg) Rx(20 deg) Ry(60 deg). Its -y axis,
 *   the relaxed thumb's direction, is (sin35 cos20, -cos35 cos20, -sin20)
 *   = (0.539, -0.770, -0.342): out between -y and +x and somewhat towards the
 *   camera. The Ry(60 deg) turns the thumb about its own axis (the thumb nail
 *   faces sideways, not backwards like the other fingers), so that thumb
 *   flexion (local -z) moves the tip across the front of the palm, towards
 *   (-0.807, -0.357, -0.470), and CMC abduction (local +x) moves it away from
 *   the palm, towards (0.240, 0.530, -0.814) (palmar abduction).
 *
 * Geometry, all in the palm frame before R(rv) and t:
 * - Palm: the ellipsoid with semi-axes (a, b, c) = (width / 2, b,
 *   thickness / 2) cut at |s_y| <= HM_PALM_T, closed by two half-ellipsoids
 *   with semi-axes (a k, h, c k), k = sqrt(1 - T^2), centred at y = +-b T,
 *   whose flat faces are exactly the cut ellipses. h = HM_PALM_CAP * length
 *   and b T + h = length / 2, so the palm spans y in [-length/2, +length/2].
 * - Spheres: one per joint and tip, index finger * 4 + k, with the radius
 *   finger_radius_mm[finger][k]. Cones: index finger * 3 + k, from joint k to
 *   joint k + 1 with the radii of the two spheres. Patches: 0 the truncated
 *   ellipsoid, 1 the wrist cap (+y), 2 the knuckle cap (-y).
 * shape.scale multiplies every length, radius and base position. */
#include "hand_model.h"

#include <math.h>
#include <string.h>

#include "util.h"

#define HM_PI 3.14159265358979323846
#define DEG(x) ((x) * (HM_PI / 180.0))

/* Palm truncation |s_y| <= HM_PALM_T, cap height as a fraction of length. */
#define HM_PALM_T 0.5
#define HM_PALM_CAP 0.15

/* Thumb rest frame angles (see the top of the file). */
#define HM_THUMB_REST_Z DEG(35.0)
#define HM_THUMB_REST_X DEG(20.0)
#define HM_THUMB_REST_Y DEG(60.0)

/* One joint of a chain: its H-Anim name, the pose parameters that drive it
 * (-1: none) and their limits in radians. The tip is an H-Anim site.
 *
 * Limits: approximate figures in line with the active ranges of motion of
 * the finger joints given in anatomy and hand-surgery texts (Kapandji, "The Physiology of the Joints",
 * vol. 1; Hume et al. 1990, J. Hand Surg. 15A, "Functional range of motion
 * of the joints of the hand") and from the constraint tables common in
 * model-based hand tracking (Lee & Kunii 1995; Lin, Wu & Huang 2000). Fingers:
 * MCP flexion about -20..92 deg, MCP ab/adduction about +-20 deg (the index
 * and little fingers spread further away from the middle finger: towards +x
 * for the index, -x for the little one), PIP 0..109 deg, DIP -6..80 deg.
 * Thumb: CMC flexion -29..57 deg, CMC abduction -17..69 deg, MCP -11..57 deg,
 * IP -17..80 deg. They are approximations; the tracker uses them as box
 * bounds. */
typedef struct hm_joint {
    const char *name;
    int flex, abd;
    double flex_lo, flex_hi, abd_lo, abd_hi;
} hm_joint;

static const hm_joint joints[HT_NUM_FINGERS][HM_JOINTS_PER_FINGER] = {
    {
        {"r_carpometacarpal_1", HT_THUMB_CMC_FLEX, HT_THUMB_CMC_ABD, -0.5, 1.0, -0.3, 1.2},
        {"r_metacarpophalangeal_1", HT_THUMB_MCP_FLEX, -1, -0.2, 1.0, 0, 0},
        {"r_carpal_interphalangeal_1", HT_THUMB_IP_FLEX, -1, -0.3, 1.4, 0, 0},
        {"r_carpal_distal_phalanx_1_tip", -1, -1, 0, 0, 0, 0},
    },
    {
        {"r_metacarpophalangeal_2", HT_INDEX_MCP_FLEX, HT_INDEX_MCP_ABD, -0.35, 1.6, -0.3, 0.45},
        {"r_carpal_proximal_interphalangeal_2", HT_INDEX_PIP_FLEX, -1, 0.0, 1.9, 0, 0},
        {"r_carpal_distal_interphalangeal_2", HT_INDEX_DIP_FLEX, -1, -0.1, 1.4, 0, 0},
        {"r_carpal_distal_phalanx_2_tip", -1, -1, 0, 0, 0, 0},
    },
    {
        {"r_metacarpophalangeal_3", HT_MIDDLE_MCP_FLEX, HT_MIDDLE_MCP_ABD, -0.35, 1.6, -0.3, 0.3},
        {"r_carpal_proximal_interphalangeal_3", HT_MIDDLE_PIP_FLEX, -1, 0.0, 1.9, 0, 0},
        {"r_carpal_distal_interphalangeal_3", HT_MIDDLE_DIP_FLEX, -1, -0.1, 1.4, 0, 0},
        {"r_carpal_distal_phalanx_3_tip", -1, -1, 0, 0, 0, 0},
    },
    {
        {"r_metacarpophalangeal_4", HT_RING_MCP_FLEX, HT_RING_MCP_ABD, -0.35, 1.6, -0.35, 0.3},
        {"r_carpal_proximal_interphalangeal_4", HT_RING_PIP_FLEX, -1, 0.0, 1.9, 0, 0},
        {"r_carpal_distal_interphalangeal_4", HT_RING_DIP_FLEX, -1, -0.1, 1.4, 0, 0},
        {"r_carpal_distal_phalanx_4_tip", -1, -1, 0, 0, 0, 0},
    },
    {
        {"r_metacarpophalangeal_5", HT_LITTLE_MCP_FLEX, HT_LITTLE_MCP_ABD, -0.35, 1.6, -0.5, 0.3},
        {"r_carpal_proximal_interphalangeal_5", HT_LITTLE_PIP_FLEX, -1, 0.0, 1.9, 0, 0},
        {"r_carpal_distal_interphalangeal_5", HT_LITTLE_DIP_FLEX, -1, -0.1, 1.4, 0, 0},
        {"r_carpal_distal_phalanx_5_tip", -1, -1, 0, 0, 0, 0},
    },
};

/* H-Anim segments: the bone from joint k to joint k + 1. */
static const char *const segments[HT_NUM_FINGERS][3] = {
    {"r_metacarpal_1", "r_carpal_proximal_phalanx_1", "r_carpal_distal_phalanx_1"},
    {"r_carpal_proximal_phalanx_2", "r_carpal_middle_phalanx_2", "r_carpal_distal_phalanx_2"},
    {"r_carpal_proximal_phalanx_3", "r_carpal_middle_phalanx_3", "r_carpal_distal_phalanx_3"},
    {"r_carpal_proximal_phalanx_4", "r_carpal_middle_phalanx_4", "r_carpal_distal_phalanx_4"},
    {"r_carpal_proximal_phalanx_5", "r_carpal_middle_phalanx_5", "r_carpal_distal_phalanx_5"},
};

const char *hm_joint_name(int finger, int k)
{
    if (finger < 0 || finger >= HT_NUM_FINGERS || k < 0 || k >= HM_JOINTS_PER_FINGER)
        return NULL;
    return joints[finger][k].name;
}

const char *hm_segment_name(int finger, int k)
{
    if (finger < 0 || finger >= HT_NUM_FINGERS || k < 0 || k >= 3)
        return NULL;
    return segments[finger][k];
}

void ht_pose_limits(ht_pose *lower, ht_pose *upper)
{
    ht_pose lo, hi;
    for (int i = 0; i < 3; i++) {
        lo.p[HT_PALM_TX + i] = -HUGE_VAL;
        hi.p[HT_PALM_TX + i] = HUGE_VAL;
        lo.p[HT_PALM_RX + i] = -HM_PI;
        hi.p[HT_PALM_RX + i] = HM_PI;
    }
    for (int f = 0; f < HT_NUM_FINGERS; f++) {
        for (int k = 0; k < HM_JOINTS_PER_FINGER; k++) {
            const hm_joint *j = &joints[f][k];
            if (j->flex >= 0) {
                lo.p[j->flex] = j->flex_lo;
                hi.p[j->flex] = j->flex_hi;
            }
            if (j->abd >= 0) {
                lo.p[j->abd] = j->abd_lo;
                hi.p[j->abd] = j->abd_hi;
            }
        }
    }
    if (lower)
        *lower = lo;
    if (upper)
        *upper = hi;
}

/* Palm at 450 mm straight ahead, rest orientation, every joint angle 0: the
 * fingers straight and the thumb in its relaxed rest frame (B_thumb above
 * already is the relaxed thumb, so it needs no angles of its own). 0 lies
 * inside every joint range. */
void ht_pose_default(ht_pose *pose)
{
    if (!pose)
        return;
    memset(pose, 0, sizeof *pose);
    pose->p[HT_PALM_TZ] = 450.0;
}

/* ---------------------------------------------------------------------- */
/* 3x3 algebra, row-major                                                  */
/* ---------------------------------------------------------------------- */

static void mat_mul(double a[3][3], double b[3][3], double out[3][3])
{
    double r[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
    memcpy(out, r, sizeof r);
}

static void mat_vec(double a[3][3], const double v[3], double out[3])
{
    double r[3];
    for (int i = 0; i < 3; i++)
        r[i] = a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2];
    memcpy(out, r, sizeof r);
}

static void rot_x(double a, double r[3][3])
{
    double c = cos(a), s = sin(a);
    double m[3][3] = {{1, 0, 0}, {0, c, -s}, {0, s, c}};
    memcpy(r, m, sizeof m);
}

static void rot_y(double a, double r[3][3])
{
    double c = cos(a), s = sin(a);
    double m[3][3] = {{c, 0, s}, {0, 1, 0}, {-s, 0, c}};
    memcpy(r, m, sizeof m);
}

static void rot_z(double a, double r[3][3])
{
    double c = cos(a), s = sin(a);
    double m[3][3] = {{c, -s, 0}, {s, c, 0}, {0, 0, 1}};
    memcpy(r, m, sizeof m);
}

void hm_rotvec_to_matrix(const double rv[3], double r[3][3])
{
    double th2 = rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2];
    double th = sqrt(th2);
    double a, b; /* sin(th) / th and (1 - cos(th)) / th^2 */
    if (th < 1e-6) {
        /* Taylor series; the next terms are below 1e-26. */
        a = 1.0 - th2 / 6.0;
        b = 0.5 - th2 / 24.0;
    } else {
        a = sin(th) / th;
        b = (1.0 - cos(th)) / th2;
    }
    double x = rv[0], y = rv[1], z = rv[2];
    /* R = I + a [v]x + b [v]x^2, [v]x^2 = v v^T - |v|^2 I */
    r[0][0] = 1.0 + b * (x * x - th2);
    r[0][1] = -a * z + b * x * y;
    r[0][2] = a * y + b * x * z;
    r[1][0] = a * z + b * x * y;
    r[1][1] = 1.0 + b * (y * y - th2);
    r[1][2] = -a * x + b * y * z;
    r[2][0] = -a * y + b * x * z;
    r[2][1] = a * x + b * y * z;
    r[2][2] = 1.0 + b * (z * z - th2);
}

/* ---------------------------------------------------------------------- */
/* Forward kinematics                                                      */
/* ---------------------------------------------------------------------- */

static ht_status check_args(const ht_hand_shape *shape, const ht_pose *pose)
{
    if (!shape || !pose)
        return HT_ERR_INVALID_ARG;
    for (int i = 0; i < HT_POSE_DOF; i++)
        if (!isfinite(pose->p[i]))
            return HT_ERR_INVALID_ARG;
    return ht_hand_shape_check(shape, NULL, 0) == HT_OK ? HT_OK : HT_ERR_INVALID_ARG;
}

/* The thumb's rest frame in the palm frame (constant angles). */
static void thumb_rest_of(double thumb_rest[3][3])
{
    double m[3][3];
    rot_z(HM_THUMB_REST_Z, thumb_rest);
    rot_x(HM_THUMB_REST_X, m);
    mat_mul(thumb_rest, m, thumb_rest);
    rot_y(HM_THUMB_REST_Y, m);
    mat_mul(thumb_rest, m, thumb_rest);
}

/* Joint positions (camera mm) of finger f's chain, given the palm rotation
 * and the thumb's rest frame. */
static void forward_finger(const ht_hand_shape *shape, const ht_pose *pose, int f,
                           double palm_r[3][3], double thumb_rest[3][3],
                           double jp[HM_JOINTS_PER_FINGER][3])
{
    const double *q = pose->p;
    const double s = shape->scale;
    const double *a = q + HT_FINGER_PARAM(f);
    double r[3][3], m[3][3], base[3], p[3];
    if (f == HT_THUMB)
        mat_mul(palm_r, thumb_rest, r);
    else
        memcpy(r, palm_r, sizeof r);
    rot_z(a[1], m);
    mat_mul(r, m, r);
    rot_x(a[0], m);
    mat_mul(r, m, r);

    for (int i = 0; i < 3; i++)
        base[i] = s * shape->finger_base_mm[f][i];
    mat_vec(palm_r, base, p);
    for (int i = 0; i < 3; i++)
        jp[0][i] = q[HT_PALM_TX + i] + p[i];

    for (int k = 0; k < 3; k++) {
        if (k > 0) {
            rot_x(a[1 + k], m);
            mat_mul(r, m, r);
        }
        /* bone along the frame's -y: p_{k+1} = p_k - l * (column 1 of r) */
        double l = s * shape->finger_length_mm[f][k];
        for (int i = 0; i < 3; i++)
            jp[k + 1][i] = jp[k][i] - l * r[i][1];
    }
}

/* Joint positions (camera mm) of every chain and the palm rotation. */
static void forward(const ht_hand_shape *shape, const ht_pose *pose,
                    double jp[HT_NUM_FINGERS][HM_JOINTS_PER_FINGER][3],
                    double palm_r[3][3])
{
    hm_rotvec_to_matrix(pose->p + HT_PALM_RX, palm_r);
    double thumb_rest[3][3];
    thumb_rest_of(thumb_rest);
    for (int f = 0; f < HT_NUM_FINGERS; f++)
        forward_finger(shape, pose, f, palm_r, thumb_rest, jp[f]);
}

static void wrist_of(const ht_hand_shape *shape, const ht_pose *pose,
                     double palm_r[3][3], double w[3])
{
    double h = 0.5 * shape->scale * shape->palm_length_mm;
    for (int i = 0; i < 3; i++)
        w[i] = pose->p[HT_PALM_TX + i] + h * palm_r[i][1];
}

ht_status hm_keypoints(const ht_hand_shape *shape, const ht_pose *pose,
                       double kp[HT_NUM_KEYPOINTS][3])
{
    ht_status st = check_args(shape, pose);
    if (st != HT_OK)
        return st;
    if (!kp)
        return HT_ERR_INVALID_ARG;
    double jp[HT_NUM_FINGERS][HM_JOINTS_PER_FINGER][3], palm_r[3][3];
    forward(shape, pose, jp, palm_r);
    wrist_of(shape, pose, palm_r, kp[HT_KP_WRIST]);
    /* HT_KP_THUMB_CMC == 1, then 4 per finger in chain order */
    for (int f = 0; f < HT_NUM_FINGERS; f++)
        for (int k = 0; k < HM_JOINTS_PER_FINGER; k++)
            memcpy(kp[1 + f * HM_JOINTS_PER_FINGER + k], jp[f][k], sizeof jp[f][k]);
    return HT_OK;
}

ht_status ht_pose_keypoints(const ht_hand_shape *shape, const ht_pose *pose,
                            double keypoints_mm[HT_NUM_KEYPOINTS * 3])
{
    ht_hand_shape def;
    if (!shape) {
        ht_hand_shape_default(&def);
        shape = &def;
    }
    if (!keypoints_mm)
        return HT_ERR_INVALID_ARG;
    double kp[HT_NUM_KEYPOINTS][3];
    ht_status st = hm_keypoints(shape, pose, kp);
    if (st != HT_OK)
        return st;
    memcpy(keypoints_mm, kp, sizeof kp);
    return HT_OK;
}

/* ---------------------------------------------------------------------- */
/* Geometry                                                                */
/* ---------------------------------------------------------------------- */

/* Patch map m = [palm_r * diag(ax) | t + palm_r * centre]. */
static void set_patch(hm_patch *pt, double palm_r[3][3], const double t[3],
                      const double centre[3], const double ax[3], double ylo,
                      double yhi)
{
    double c[3];
    mat_vec(palm_r, centre, c);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            pt->m[i][j] = palm_r[i][j] * ax[j];
        pt->m[i][3] = t[i] + c[i];
    }
    pt->ylo = ylo;
    pt->yhi = yhi;
}

/* Finger f's primitives from its joints: spheres f * 4 .. f * 4 + 3 (the
 * joints, base to tip), cones f * 3 .. f * 3 + 2 (the bones). */
static void finger_prims(const ht_hand_shape *shape, int f,
                         double jp[HM_JOINTS_PER_FINGER][3], hm_geometry *g)
{
    const double s = shape->scale;
    for (int k = 0; k < HM_JOINTS_PER_FINGER; k++) {
        hm_sphere *sp = &g->spheres[f * HM_JOINTS_PER_FINGER + k];
        memcpy(sp->c, jp[k], sizeof sp->c);
        sp->r = s * shape->finger_radius_mm[f][k];
    }
    for (int k = 0; k < 3; k++) {
        hm_cone *cn = &g->cones[f * 3 + k];
        memcpy(cn->a, jp[k], sizeof cn->a);
        memcpy(cn->b, jp[k + 1], sizeof cn->b);
        cn->ra = s * shape->finger_radius_mm[f][k];
        cn->rb = s * shape->finger_radius_mm[f][k + 1];
    }
}

ht_status hm_geometry_of(const ht_hand_shape *shape, const ht_pose *pose,
                         hm_geometry *g)
{
    ht_status st = check_args(shape, pose);
    if (st != HT_OK)
        return st;
    if (!g)
        return HT_ERR_INVALID_ARG;
    double jp[HT_NUM_FINGERS][HM_JOINTS_PER_FINGER][3], palm_r[3][3];
    forward(shape, pose, jp, palm_r);
    const double s = shape->scale;

    memset(g, 0, sizeof *g);
    for (int f = 0; f < HT_NUM_FINGERS; f++)
        finger_prims(shape, f, jp[f], g);
    g->n_spheres = HT_NUM_FINGERS * HM_JOINTS_PER_FINGER;
    g->n_cones = HT_NUM_FINGERS * 3;

    const double *t = pose->p + HT_PALM_TX;
    const double len = s * shape->palm_length_mm;
    const double a = 0.5 * s * shape->palm_width_mm;
    const double c = 0.5 * s * shape->palm_thickness_mm;
    const double h = HM_PALM_CAP * len;
    const double cut_y = 0.5 * len - h; /* b * T */
    const double b = cut_y / HM_PALM_T;
    const double k = sqrt(1.0 - HM_PALM_T * HM_PALM_T);
    const double zero[3] = {0, 0, 0};
    const double mid_ax[3] = {a, b, c};
    const double cap_ax[3] = {a * k, h, c * k};
    const double wrist_c[3] = {0, cut_y, 0};
    const double knuckle_c[3] = {0, -cut_y, 0};
    set_patch(&g->patches[0], palm_r, t, zero, mid_ax, -HM_PALM_T, HM_PALM_T);
    set_patch(&g->patches[1], palm_r, t, wrist_c, cap_ax, 0.0, 1.0);
    set_patch(&g->patches[2], palm_r, t, knuckle_c, cap_ax, -1.0, 0.0);
    g->n_patches = 3;
    return HT_OK;
}

static int same_params(const ht_pose *a, const ht_pose *b, int first, int n)
{
    return memcmp(&a->p[first], &b->p[first], (size_t)n * sizeof(double)) == 0;
}

int hm_fingers_apart(const ht_pose *a, const ht_pose *b)
{
    if (!same_params(a, b, HT_PALM_TX, 6))
        return -1;
    int n = 0;
    for (int f = 0; f < HT_NUM_FINGERS; f++)
        n += !same_params(a, b, HT_FINGER_PARAM(f), 4);
    return n;
}

ht_status hm_geometry_near(const ht_hand_shape *shape, const ht_pose *pose,
                           const ht_pose *near, const hm_geometry *near_g, hm_geometry *g)
{
    if (!pose || !near || !near_g || hm_fingers_apart(pose, near) < 0)
        return hm_geometry_of(shape, pose, g);
    ht_status st = check_args(shape, pose);
    if (st != HT_OK)
        return st;
    if (!g)
        return HT_ERR_INVALID_ARG;
    if (g != near_g)
        *g = *near_g;
    double palm_r[3][3], thumb_rest[3][3];
    int have_palm = 0;
    for (int f = 0; f < HT_NUM_FINGERS; f++) {
        if (same_params(pose, near, HT_FINGER_PARAM(f), 4))
            continue;
        if (!have_palm) { /* as forward() makes them */
            hm_rotvec_to_matrix(pose->p + HT_PALM_RX, palm_r);
            thumb_rest_of(thumb_rest);
            have_palm = 1;
        }
        double jp[HM_JOINTS_PER_FINGER][3];
        forward_finger(shape, pose, f, palm_r, thumb_rest, jp);
        finger_prims(shape, f, jp, g);
    }
    return HT_OK;
}

/* Largest g . s over unit vectors s with ylo <= s_y <= yhi: the free maximum
 * g / |g| when it is inside the band, else on one of the band's circles
 * s_y = y0, where it is g_y y0 + sqrt(1 - y0^2) sqrt(g_x^2 + g_z^2). */
static double band_max(const double gv[3], double ylo, double yhi)
{
    double n = sqrt(gv[0] * gv[0] + gv[1] * gv[1] + gv[2] * gv[2]);
    if (n == 0.0)
        return 0.0;
    double sy = gv[1] / n;
    if (sy >= ylo && sy <= yhi)
        return n;
    double gxz = sqrt(gv[0] * gv[0] + gv[2] * gv[2]);
    double best = -HUGE_VAL;
    const double ys[2] = {ylo, yhi};
    for (int i = 0; i < 2; i++) {
        double y0 = ys[i] < -1.0 ? -1.0 : ys[i] > 1.0 ? 1.0 : ys[i];
        double v = gv[1] * y0 + sqrt(1.0 - y0 * y0) * gxz;
        if (v > best)
            best = v;
    }
    return best;
}

void hm_geometry_bounds(const hm_geometry *g, double lo[3], double hi[3])
{
    for (int i = 0; i < 3; i++) {
        lo[i] = HUGE_VAL;
        hi[i] = -HUGE_VAL;
    }
    for (int n = 0; n < g->n_spheres; n++) {
        const hm_sphere *sp = &g->spheres[n];
        for (int i = 0; i < 3; i++) {
            lo[i] = ht_min2(lo[i], sp->c[i] - sp->r);
            hi[i] = ht_max2(hi[i], sp->c[i] + sp->r);
        }
    }
    /* A cone lies inside the hull of its two end discs, each inside the box
     * of its centre +- its radius. */
    for (int n = 0; n < g->n_cones; n++) {
        const hm_cone *cn = &g->cones[n];
        for (int i = 0; i < 3; i++) {
            lo[i] = ht_min2(lo[i], ht_min2(cn->a[i] - cn->ra, cn->b[i] - cn->rb));
            hi[i] = ht_max2(hi[i], ht_max2(cn->a[i] + cn->ra, cn->b[i] + cn->rb));
        }
    }
    for (int n = 0; n < g->n_patches; n++) {
        const hm_patch *pt = &g->patches[n];
        for (int i = 0; i < 3; i++) {
            double row[3] = {pt->m[i][0], pt->m[i][1], pt->m[i][2]};
            double neg[3] = {-row[0], -row[1], -row[2]};
            hi[i] = ht_max2(hi[i], pt->m[i][3] + band_max(row, pt->ylo, pt->yhi));
            lo[i] = ht_min2(lo[i], pt->m[i][3] - band_max(neg, pt->ylo, pt->yhi));
        }
    }
}
