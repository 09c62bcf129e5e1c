/*
 * handtrack: model-based tracking of a 26-DOF articulated hand in depth images.
 *
 * This header is the whole public API. It compiles as C11 and as C++.
 *
 * Conventions
 * - Camera frame everywhere: x right, y down, z forward, millimetres.
 *   Pixel (u, v) back-projects to X = (u - cx) Z / fx, Y = (v - cy) Z / fy.
 * - Angles are radians. Depth images are uint16 millimetres, 0 = no data,
 *   row-major, width * height values.
 * - Every fallible call returns an ht_status: HT_OK (0) or a negative code.
 *   Objects keep the text of their last error (ht_tracker_last_error());
 *   free functions write it into an optional caller buffer (err, err_len).
 * - The library never prints and never exits.
 *
 * Thread safety
 * - Free functions without a handle are reentrant and may be called from any
 *   thread at any time.
 * - One ht_tracker must not be used by two threads at once; separate trackers
 *   share nothing mutable and may run in parallel on separate threads.
 */
#ifndef HANDTRACK_H
#define HANDTRACK_H

#include <stddef.h>
#include <stdint.h>

#include "handtrack_version.h"

#if defined(_WIN32) && defined(HT_BUILDING_LIBRARY)
#define HT_API __declspec(dllexport)
#elif defined(__GNUC__) || defined(__clang__)
#define HT_API __attribute__((visibility("default")))
#else
#define HT_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------------ */
/* Status codes                                                             */
/* ------------------------------------------------------------------------ */

/* X(name, value, description). Values are never renumbered once released. */
#define HT_STATUS_MAP(X)                                                       \
    X(HT_OK, 0, "success")                                                     \
    X(HT_ERR_INVALID_ARG, -1, "invalid argument")                              \
    X(HT_ERR_NO_MEMORY, -2, "out of memory")                                   \
    X(HT_ERR_IO, -3, "file input/output error")                                \
    X(HT_ERR_FORMAT, -4, "malformed file or data")                             \
    X(HT_ERR_SIZE, -5, "size mismatch or size over a limit")                   \
    X(HT_ERR_NO_PLATFORM, -6, "no OpenCL platform or device")                  \
    X(HT_ERR_OPENCL, -7, "OpenCL error")                                       \
    X(HT_ERR_RENDER, -8, "renderer error")                                     \
    X(HT_ERR_EMPTY, -9, "empty input")                                         \
    X(HT_ERR_NO_HAND, -10, "no hand pixels in the frame")                      \
    X(HT_ERR_INFEASIBLE, -11, "start point outside the bounds")                \
    X(HT_ERR_CALLBACK, -12, "user callback reported an error")                 \
    X(HT_ERR_STATE, -13, "object in the wrong state for this call")

typedef enum ht_status {
#define HT_STATUS_ENUM_(name, value, text) name = value,
    HT_STATUS_MAP(HT_STATUS_ENUM_)
#undef HT_STATUS_ENUM_
} ht_status;

/* Description of a status code ("invalid argument"); never NULL. */
HT_API const char *ht_status_string(ht_status s);
/* Symbolic name of a status code ("HT_ERR_INVALID_ARG"); never NULL. */
HT_API const char *ht_status_name(ht_status s);

/* Run-time version, e.g. "0.1.0", and HT_VERSION_NUMBER of the library. */
HT_API const char *ht_version_string(void);
HT_API unsigned ht_version_number(void);

/* ------------------------------------------------------------------------ */
/* Camera                                                                   */
/* ------------------------------------------------------------------------ */

/* Pinhole intrinsics in pixels, no distortion. */
typedef struct ht_camera {
    int width, height;
    double fx, fy, cx, cy;
} ht_camera;

/* The paper's benchmark camera: 320x240, fx = fy = 285, cx = 160, cy = 120. */
HT_API void ht_camera_default(ht_camera *cam);
/* HT_OK when sizes are positive (at most HT_MAX_IMAGE_SIDE) and the
 * intrinsics finite with fx, fy > 0. */
HT_API ht_status ht_camera_check(const ht_camera *cam, char *err, size_t err_len);

/* Largest accepted image side in pixels. */
#define HT_MAX_IMAGE_SIDE 8192

/* ------------------------------------------------------------------------ */
/* Pose: 26 parameters                                                      */
/* ------------------------------------------------------------------------ */

#define HT_POSE_DOF 26
#define HT_NUM_FINGERS 5

/* Palm: position of the palm centre (the centre of the palm ellipsoid, the
 * root of the kinematic tree) in camera mm, and the palm orientation as a
 * rotation vector (axis * angle, radians) from the rest orientation.
 * Rest orientation: fingers point to -y (up in the image), the thumb is on the
 * +x side, the palm faces the camera (its normal is -z).
 * Fingers, in the order thumb, index, middle, ring, little: base flexion, base
 * abduction, middle flexion, distal flexion. For the thumb these are CMC
 * flexion, CMC abduction, MCP flexion and IP flexion; for the other fingers
 * MCP flexion, MCP abduction, PIP flexion and DIP flexion. Positive flexion
 * curls the finger towards the palm side; positive abduction spreads the
 * finger away from the middle finger's axis towards the thumb side (+x). */
enum {
    HT_PALM_TX = 0,
    HT_PALM_TY,
    HT_PALM_TZ,
    HT_PALM_RX,
    HT_PALM_RY,
    HT_PALM_RZ,
    HT_THUMB_CMC_FLEX,
    HT_THUMB_CMC_ABD,
    HT_THUMB_MCP_FLEX,
    HT_THUMB_IP_FLEX,
    HT_INDEX_MCP_FLEX,
    HT_INDEX_MCP_ABD,
    HT_INDEX_PIP_FLEX,
    HT_INDEX_DIP_FLEX,
    HT_MIDDLE_MCP_FLEX,
    HT_MIDDLE_MCP_ABD,
    HT_MIDDLE_PIP_FLEX,
    HT_MIDDLE_DIP_FLEX,
    HT_RING_MCP_FLEX,
    HT_RING_MCP_ABD,
    HT_RING_PIP_FLEX,
    HT_RING_DIP_FLEX,
    HT_LITTLE_MCP_FLEX,
    HT_LITTLE_MCP_ABD,
    HT_LITTLE_PIP_FLEX,
    HT_LITTLE_DIP_FLEX
};

enum { HT_THUMB = 0, HT_INDEX, HT_MIDDLE, HT_RING, HT_LITTLE };

/* First pose index of finger f (HT_THUMB..HT_LITTLE). */
#define HT_FINGER_PARAM(f) (6 + 4 * (f))

typedef struct ht_pose {
    double p[HT_POSE_DOF];
} ht_pose;

/* Pose with the palm at (0, 0, 450) mm, rest orientation, fingers straight. */
HT_API void ht_pose_default(ht_pose *pose);
/* Short parameter name, as used in CSV headers ("palm_tx",
 * "middle_pip_flex"); NULL when i is out of range. */
HT_API const char *ht_pose_param_name(int i);
/* Joint limits of a human hand. Palm translations are unbounded (+-HUGE_VAL),
 * palm rotations are bounded by +-pi. Either pointer may be NULL. */
HT_API void ht_pose_limits(ht_pose *lower, ht_pose *upper);

/* ------------------------------------------------------------------------ */
/* Hand shape and keypoints                                                 */
/* ------------------------------------------------------------------------ */

/* Dimensions of the quadric hand model, in mm, before `scale` is applied.
 * The palm is a truncated ellipsoid closed by two half-ellipsoids; each
 * phalanx is a truncated cone closed by hemispheres. */
typedef struct ht_hand_shape {
    double scale;              /* uniform factor applied to every length */
    double palm_width_mm;      /* across the knuckles (x)                */
    double palm_length_mm;     /* wrist to knuckles (y)                  */
    double palm_thickness_mm;  /* back to front (z)                      */
    /* Base joint (CMC for the thumb, MCP otherwise) in the palm frame, whose
     * origin is the palm centre and whose axes are the rest camera axes. */
    double finger_base_mm[HT_NUM_FINGERS][3];
    /* Phalanx lengths: proximal, middle, distal (for the thumb: metacarpal,
     * proximal, distal). */
    double finger_length_mm[HT_NUM_FINGERS][3];
    /* Radii at the base joint, the two middle joints and the tip. */
    double finger_radius_mm[HT_NUM_FINGERS][4];
} ht_hand_shape;

/* An adult right hand. */
HT_API void ht_hand_shape_default(ht_hand_shape *shape);
/* Reads a hand-shape JSON file over the values already in *shape (start from
 * ht_hand_shape_default()); keys not in the file keep their values. The
 * format is described in the README. */
HT_API ht_status ht_hand_shape_read_json(const char *path, ht_hand_shape *shape,
                                         char *err, size_t err_len);
HT_API ht_status ht_hand_shape_check(const ht_hand_shape *shape, char *err,
                                     size_t err_len);

#define HT_NUM_KEYPOINTS 21
/* Keypoints: wrist; thumb CMC, MCP, IP, tip; then for index, middle, ring and
 * little: MCP, PIP, DIP, tip. */
enum {
    HT_KP_WRIST = 0,
    HT_KP_THUMB_CMC,
    HT_KP_THUMB_MCP,
    HT_KP_THUMB_IP,
    HT_KP_THUMB_TIP,
    HT_KP_INDEX_MCP,
    HT_KP_INDEX_PIP,
    HT_KP_INDEX_DIP,
    HT_KP_INDEX_TIP,
    HT_KP_MIDDLE_MCP,
    HT_KP_MIDDLE_PIP,
    HT_KP_MIDDLE_DIP,
    HT_KP_MIDDLE_TIP,
    HT_KP_RING_MCP,
    HT_KP_RING_PIP,
    HT_KP_RING_DIP,
    HT_KP_RING_TIP,
    HT_KP_LITTLE_MCP,
    HT_KP_LITTLE_PIP,
    HT_KP_LITTLE_DIP,
    HT_KP_LITTLE_TIP
};

/* Name of keypoint i ("middle_pip"); NULL when out of range. */
HT_API const char *ht_keypoint_name(int i);
/* The 21 keypoints of a pose, camera mm, xyz interleaved (63 doubles).
 * shape may be NULL for the default hand. */
HT_API ht_status ht_pose_keypoints(const ht_hand_shape *shape, const ht_pose *pose,
                                   double keypoints_mm[HT_NUM_KEYPOINTS * 3]);

/* ------------------------------------------------------------------------ */
/* Depth images and sequences on disk                                       */
/* ------------------------------------------------------------------------ */

/* 16-bit grayscale PNG, values in mm. ht_depth_png_size() reads the header
 * only; ht_depth_png_read() requires the given size to match the file's. */
HT_API ht_status ht_depth_png_size(const char *path, int *width, int *height,
                                   char *err, size_t err_len);
HT_API ht_status ht_depth_png_read(const char *path, uint16_t *depth_mm,
                                   int width, int height, char *err, size_t err_len);
HT_API ht_status ht_depth_png_write(const char *path, const uint16_t *depth_mm,
                                    int width, int height, char *err, size_t err_len);

/* Back-projects the pixels with min_mm <= depth <= max_mm (max_mm <= 0: no
 * upper limit) to camera-frame points, xyz interleaved floats. Writes at most
 * `capacity` points; *count receives the number of valid pixels, so a call
 * with capacity 0 and points NULL counts them. */
HT_API ht_status ht_depth_to_points(const ht_camera *cam, const uint16_t *depth_mm,
                                    double min_mm, double max_mm, float *points_xyz,
                                    size_t capacity, size_t *count);

/* camera.json: {"width":320,"height":240,"fx":285,"fy":285,"cx":160,"cy":120} */
HT_API ht_status ht_camera_read_json(const char *path, ht_camera *cam, char *err,
                                     size_t err_len);
HT_API ht_status ht_camera_write_json(const char *path, const ht_camera *cam,
                                      char *err, size_t err_len);

/* poses.csv: a header "frame,palm_tx,...", then one row per frame.
 * Reads at most `capacity` rows; *count receives the number of rows in the
 * file, so capacity 0 counts them. */
HT_API ht_status ht_poses_csv_read(const char *path, ht_pose *poses, size_t capacity,
                                   size_t *count, char *err, size_t err_len);
HT_API ht_status ht_poses_csv_write(const char *path, const ht_pose *poses,
                                    size_t count, char *err, size_t err_len);
/* keypoints.csv: a header "frame,wrist_x,wrist_y,wrist_z,...", then one row
 * per frame of 63 values in mm. Same counting rule as poses.csv. */
HT_API ht_status ht_keypoints_csv_read(const char *path, double *keypoints_mm,
                                       size_t capacity, size_t *count, char *err,
                                       size_t err_len);
HT_API ht_status ht_keypoints_csv_write(const char *path, const double *keypoints_mm,
                                        size_t count, char *err, size_t err_len);

/* ------------------------------------------------------------------------ */
/* Tracker                                                                  */
/* ------------------------------------------------------------------------ */

typedef struct ht_tracker ht_tracker;

typedef enum ht_cost {
    HT_COST_F_TRILINEAR = 0, /* the paper's F with trilinear lookups (default) */
    HT_COST_F_NEAREST,       /* the paper's F, nearest voxel CV[bx][by][bz]   */
    HT_COST_D1,              /* exact mean distance, no voxels                 */
    HT_COST_D2,              /* exact directed Hausdorff distance              */
    HT_COST_SILHOUETTE       /* silhouette disagreement over union             */
} ht_cost;

typedef enum ht_backend {
    HT_BACKEND_AUTO = 0, /* OpenCL when a device can be had, else plain C */
    HT_BACKEND_OPENCL,   /* OpenCL or fail                                */
    HT_BACKEND_C         /* plain C, no OpenCL                            */
} ht_backend;

typedef struct ht_options {
    ht_backend backend;
    /* OpenCL device: "P:D" (platform and device index) or a substring of the
     * device name; NULL or "" means the HT_OPENCL_DEVICE environment variable,
     * then the first device of the first platform. */
    const char *opencl_device;
    ht_cost cost;
    double voxel_mm;         /* distance volume voxel side, default 2      */
    double margin_mm;        /* box margin around the cloud, default 30    */
    size_t max_voxels;       /* cap on the volume size, default 64 Mi      */
    double depth_min_mm;     /* hand segmentation depth range            */
    double depth_max_mm;
    int max_batch;           /* most poses rendered per batch, default 64 */
} ht_options;

HT_API void ht_options_default(ht_options *opt);

/* shape may be NULL (default hand); opt may be NULL (defaults). */
HT_API ht_status ht_tracker_create(const ht_camera *cam, const ht_hand_shape *shape,
                                   const ht_options *opt, ht_tracker **out);
/* Accepts NULL. */
HT_API void ht_tracker_destroy(ht_tracker *t);
/* Text of the last error on this tracker ("" when none); valid until the next
 * call on it. Accepts NULL. */
HT_API const char *ht_tracker_last_error(const ht_tracker *t);

/* Renders the depth of `count` poses as full camera images, in mm with
 * 0 = no hand: count * width * height values. */
HT_API ht_status ht_render_depth(ht_tracker *t, const ht_pose *poses, size_t count,
                                 uint16_t *depth_mm);

/* ------------------------------------------------------------------------ */
/* Distance volume                                                          */
/* ------------------------------------------------------------------------ */

/* Geometry of a distance volume: nx * ny * nz cubic voxels of voxel_mm;
 * voxel (x, y, z) has its centre at origin_mm + voxel_mm * (x + .5, y + .5,
 * z + .5). */
typedef struct ht_volume_info {
    int nx, ny, nz;
    double origin_mm[3];
    double voxel_mm;
} ht_volume_info;

/* The distance volume of a point cloud (xyz interleaved, camera mm) with the
 * tracker's voxel_mm, margin_mm, max_voxels and backend: each voxel holds the
 * Euclidean distance in mm from its centre to the nearest feature voxel (a
 * voxel that a point falls in). dist_mm receives nx * ny * nz floats indexed
 * [z][y][x]; pass dist_mm NULL (capacity 0) to get the info only. */
HT_API ht_status ht_distance_volume(ht_tracker *t, const float *points_xyz, size_t count,
                                    ht_volume_info *info, float *dist_mm,
                                    size_t capacity);

/* ------------------------------------------------------------------------ */
/* Multi-directional search (Torczon)                                       */
/* ------------------------------------------------------------------------ */
/* (section owned by the optimizer module: src/mds.c) */

/* ------------------------------------------------------------------------ */
/* Tracking                                                                 */
/* ------------------------------------------------------------------------ */
/* (ht_track_frame() and its statistics come with the tracker issue) */

#ifdef __cplusplus
}
#endif

#endif /* HANDTRACK_H */
