/* Hand model: H-Anim kinematic tree, forward kinematics and the quadric
 * geometry of a pose. Input of the renderer; needs nothing but the pose and
 * the shape.
 *
 * Frames: the palm frame has its origin at the palm centre and, at the rest
 * orientation, the camera's axes (fingers towards -y, thumb towards +x, palm
 * facing -z). The pose's rotation vector turns the palm frame into the camera
 * frame; the translation places the palm centre in camera mm. */
#ifndef HT_HAND_MODEL_H
#define HT_HAND_MODEL_H

#include "handtrack.h"

/* Joints of one finger chain: base (CMC or MCP), middle two, tip. */
#define HM_JOINTS_PER_FINGER 4
#define HM_MAX_SPHERES 24
#define HM_MAX_CONES 16
#define HM_MAX_PATCHES 4

/* A sphere: centre in camera mm, radius in mm. */
typedef struct hm_sphere {
    double c[3];
    double r;
} hm_sphere;

/* A truncated cone from a (radius ra) to b (radius rb), camera mm, without
 * caps: the phalanx's hemispherical caps are spheres of their own. */
typedef struct hm_cone {
    double a[3], b[3];
    double ra, rb;
} hm_cone;

/* A patch of an ellipsoid: the points m * (s, 1) for s on the unit sphere
 * with ylo <= s_y <= yhi. m is a 3x4 affine map (row-major) to camera mm.
 * The palm is one truncated ellipsoid (|s_y| <= t) and two half-ellipsoid
 * caps (s_y in [0, 1] or [-1, 0]) with their own maps. */
typedef struct hm_patch {
    double m[3][4];
    double ylo, yhi;
} hm_patch;

/* Everything the renderer draws for one pose. */
typedef struct hm_geometry {
    int n_spheres, n_cones, n_patches;
    hm_sphere spheres[HM_MAX_SPHERES];
    hm_cone cones[HM_MAX_CONES];
    hm_patch patches[HM_MAX_PATCHES];
} hm_geometry;

/* H-Anim names of the 20 finger joints (thumb first, base to distal, then
 * the tip site), e.g. "r_metacarpophalangeal_3". Index: finger * 4 + k. */
const char *hm_joint_name(int finger, int k);
/* H-Anim name of the bone from joint k to joint k + 1 (k = 0..2), e.g.
 * "r_carpal_middle_phalanx_3"; NULL when out of range. */
const char *hm_segment_name(int finger, int k);

/* Forward kinematics: the 21 keypoints in camera mm (see HT_KP_*).
 * Returns HT_ERR_INVALID_ARG for NULL pointers or a non-finite pose. */
ht_status hm_keypoints(const ht_hand_shape *shape, const ht_pose *pose,
                       double kp[HT_NUM_KEYPOINTS][3]);

/* Geometry of a pose, camera mm. */
ht_status hm_geometry_of(const ht_hand_shape *shape, const ht_pose *pose,
                         hm_geometry *g);

/* How many fingers' four angles differ between poses a and b (bit for
 * bit), 0..5; -1 when their palm parameters differ. */
int hm_fingers_apart(const ht_pose *a, const ht_pose *b);

/* hm_geometry_of() of pose made from near_g, the geometry of pose near
 * (the same shape): when the palm's six parameters are near's bit for bit,
 * only the fingers whose angles differ are computed, the rest copied (the
 * doubles that hm_geometry_of() gives, bit for bit); otherwise the whole
 * pose. g may be near_g. */
ht_status hm_geometry_near(const ht_hand_shape *shape, const ht_pose *pose,
                           const ht_pose *near, const hm_geometry *near_g, hm_geometry *g);

/* Axis-aligned box (camera mm) containing all of the geometry. */
void hm_geometry_bounds(const hm_geometry *g, double lo[3], double hi[3]);

/* Rotation matrix (row-major) of a rotation vector, Rodrigues' formula. */
void hm_rotvec_to_matrix(const double rv[3], double r[3][3]);

#endif
