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
 *   thread at any time, with one exception: the JSON readers
 *   (ht_camera_read_json(), ht_hand_shape_read_json()) parse with cJSON
 *   1.7.15, whose cJSON_ParseWithLengthOpts() writes a process-wide
 *   error-position global on every call (reset on entry, set on failure).
 *   handtrack never reads it, so the results are right, but two such reads
 *   at the same time are a data race on that global in the C11 sense (and
 *   race with a host that calls cJSON itself). Serialise them, or read the
 *   files on one thread, where that matters (e.g. under ThreadSanitizer).
 * - One ht_tracker must not be used by two threads at once, including the
 *   const ht_tracker_last_error() while another call runs on it. Separate
 *   trackers share nothing mutable: each has its own renderer (OSMesa or
 *   EGL) context and its own OpenCL context and queue, and they may run in
 *   parallel on separate threads; tests/test_threads.c checks that two
 *   trackers tracking on two threads give the same bits as one after the
 *   other.
 * - A tracker may be created on one thread and used on another, one thread
 *   at a time. Calls that render make the tracker's OSMesa or EGL context
 *   current on the calling thread and leave no context current when they
 *   return: a host that keeps its own OSMesa or EGL (OpenGL API) context
 *   current on that thread must make it current again. The EGL renderer
 *   puts the thread's eglBindAPI() choice back, and initialises its EGL
 *   display (surfaceless, else device platform) without ever terminating
 *   it: a host must not eglTerminate() that display while a tracker lives.
 * - Determinism: the same inputs and options give the same output bits on
 *   every run (one process or several, any number of trackers); the plain-C
 *   and OpenCL backends are not promised to agree in the last bits.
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
    X(HT_ERR_STATE, -13, "object in the wrong state for this call")            \
    X(HT_ERR_UNSUPPORTED, -14, "not built into this library")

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
 * curls the finger towards the palm side (-z at rest); positive abduction
 * turns the finger about the palm normal towards the thumb side (+x at rest),
 * for every finger (so for the ring and little fingers it closes the spread).
 * Joint axes and the thumb's rest frame are documented in src/hand_model.c. */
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
 * format is described in docs/reference.md ("Hand shape"). */
HT_API ht_status ht_hand_shape_read_json(const char *path, ht_hand_shape *shape,
                                         char *err, size_t err_len);
HT_API ht_status ht_hand_shape_check(const ht_hand_shape *shape, char *err,
                                     size_t err_len);
/* Writes every field of the shape in the reader's format (numbers that read
 * back bit for bit), to a temporary name and renamed. */
HT_API ht_status ht_hand_shape_write_json(const char *path, const ht_hand_shape *shape,
                                          char *err, size_t err_len);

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

/* Depth as sensors and datasets store it. Every reader below returns whole
 * millimetres (uint16, 0 = no data), so that the tracker never sees units.
 * camera.json may say how its sequence stores depth, in optional keys:
 *   "depth_scale_mm": mm per stored unit (default 1; 0.125 for RealSense
 *                     SR300/SR305 raw frames, 1000 for .npy in metres),
 *   "depth_min_mm", "depth_max_mm": the sensor's range (0 = not given),
 *   "depth_format": "gray16" (default: 16-bit grayscale PNG, or .npy) or
 *                   "nyu_rgb" (8-bit RGB PNG, value = 256 G + B, as the NYU
 *                   hand dataset stores it). */
typedef enum ht_depth_encoding {
    HT_DEPTH_GRAY16 = 0,
    HT_DEPTH_NYU_RGB = 1
} ht_depth_encoding;

typedef struct ht_depth_format {
    ht_depth_encoding encoding;
    double scale_mm;        /* mm per stored unit, default 1            */
    double min_mm, max_mm;  /* the sensor's range; 0 = not given        */
} ht_depth_format;

HT_API void ht_depth_format_default(ht_depth_format *fmt);
HT_API ht_status ht_depth_format_check(const ht_depth_format *fmt, char *err, size_t err_len);
/* The depth keys of a camera.json over *fmt (keys not in the file keep
 * their values; the camera keys are ht_camera_read_json()'s). */
HT_API ht_status ht_depth_format_read_json(const char *path, ht_depth_format *fmt, char *err,
                                           size_t err_len);
/* "gray16", "nyu_rgb" ("unknown" out of range) and back (HT_ERR_INVALID_ARG
 * for another name). */
HT_API const char *ht_depth_encoding_name(ht_depth_encoding e);
HT_API ht_status ht_depth_encoding_from_name(const char *name, ht_depth_encoding *e);

/* A depth frame as stored, in mm: a .npy file (a 2-D C-order array of
 * little-endian uint16, float32 or float64, in stored units) or else a PNG
 * of fmt's encoding; each value v becomes round(v * scale_mm) mm, and 0,
 * negative, NaN and infinite values, and those under 0.5 mm, become 0 (no
 * data); values over 65535 mm saturate at 65535. The size must match
 * (HT_ERR_SIZE); fmt NULL means the defaults. ht_depth_size() reads the
 * header only. */
HT_API ht_status ht_depth_read(const char *path, const ht_depth_format *fmt,
                               uint16_t *depth_mm, int width, int height, char *err,
                               size_t err_len);
HT_API ht_status ht_depth_size(const char *path, const ht_depth_format *fmt, int *width,
                               int *height, char *err, size_t err_len);

/* Intrinsics and depth format of a common sensor, so that nobody types
 * them in: "kinect1" (the NYU hand dataset's Kinect v1), "sr300", "sr305"
 * (Intel RealSense, raw units of 0.125 mm), "qvga" (htrack's QVGA mode),
 * "paper" (ht_camera_default()). The sources are in src/depth_format.c.
 * cam or fmt may be NULL. ht_camera_preset_name(i) lists the names, NULL
 * after the last. */
HT_API ht_status ht_camera_preset(const char *name, ht_camera *cam, ht_depth_format *fmt,
                                  char *err, size_t err_len);
HT_API const char *ht_camera_preset_name(int i);

/* ------------------------------------------------------------------------ */
/* Hand segmentation in a whole scene                                       */
/* ------------------------------------------------------------------------ */
/* ht_segment_hand() finds the hand in a frame that also shows the arm, the
 * body and other objects, without a prior pose:
 *   1. blobs: 4-connected pixels in the depth range whose neighbours'
 *      depths differ by less than step_mm;
 *   2. the hand's blob: the nearest (10th percentile of depth) blob of at
 *      least min_area_mm2 of surface; one larger than max_area_mm2 or
 *      longer than max_extent_mm (the arm joins the body) is cut to its
 *      piece within near_mm of its nearest points;
 *   3. pieces of the hand that a depth step cut off (a finger crossing in
 *      front of the others): smaller blobs beside it within merge_mm;
 *   4. the forearm cut: along the blob's principal axis, the hand's end is
 *      the one that does not touch the image border when the other does
 *      (the arm leaves the image), else the nearer one (when the ends
 *      differ by more than 30 mm), else the one farther from the border;
 *      from the tip, the blob's width in
 *      10 mm slices; the wrist is the first slice past 100 mm as narrow as
 *      1.25 times the forearm (the median width from 230 mm on), and
 *      forearm_keep_mm of forearm beyond it is kept (htrack's wristband
 *      masks keep about that much).
 * The defaults were chosen on the hadjust_user1 and sr305_ondris frames
 * (docs/benchmarks.md, "Real cameras: hand segmentation"). */
typedef struct ht_segment_options {
    double depth_min_mm, depth_max_mm; /* default 100 and 2000; max 0: none   */
    double step_mm;          /* depth step that still connects, default 20   */
    double min_area_mm2;     /* smallest hand blob, default 3000             */
    double max_area_mm2;     /* larger: cut to its nearest part, 60000       */
    double max_extent_mm;    /* longer: the same, default 500                */
    double near_mm;          /* that part's depth span, default 150          */
    double merge_mm;         /* pieces beside the hand, default 30           */
    double forearm_keep_mm;  /* forearm kept beyond the wrist, default 45    */
} ht_segment_options;

typedef struct ht_segment_info {
    size_t pixels;           /* hand pixels kept                             */
    double centroid_mm[3];   /* their centroid                               */
    double axis[3];          /* the kept hand's principal axis, from the
                                wrist to the tip                            */
    double normal[3];        /* its smallest axis (sign arbitrary)           */
    double length_mm;        /* from the tip to the farthest pixel kept      */
    double wrist_mm;         /* from the tip to the wrist; NaN: not found    */
    double tip_mm[3];        /* the axis's point level with the tip; length
                                and wrist are measured along the whole
                                blob's axis, where the forearm was cut      */
    size_t forearm_pixels;   /* the blob's pixels cut off past the wrist: 0
                                when it ends at the hand (no forearm seen) */
} ht_segment_info;

HT_API void ht_segment_options_default(ht_segment_options *opt);
/* hand_mm (camera size) receives depth_mm where the hand is, 0 elsewhere;
 * opt NULL: defaults; info may be NULL. HT_ERR_NO_HAND when no blob is
 * large enough. */
HT_API ht_status ht_segment_hand(const ht_camera *cam, const uint16_t *depth_mm,
                                 const ht_segment_options *opt, uint16_t *hand_mm,
                                 ht_segment_info *info, char *err, size_t err_len);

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

/* poses.csv: a header "frame,palm_tx,...", then one row per frame, the
 * frames 0, 1, 2, ... in order. Reads at most `capacity` rows; *count
 * receives the number of rows in the file, so capacity 0 counts them. */
HT_API ht_status ht_poses_csv_read(const char *path, ht_pose *poses, size_t capacity,
                                   size_t *count, char *err, size_t err_len);
/* The same for a file whose frames are consecutive from any first frame
 * (`httrack track --frames A:B` writes frames A..B-1), which goes to
 * *first_frame; row i is frame *first_frame + i. ht_poses_csv_read()
 * refuses such a file (HT_ERR_FORMAT, naming its first frame). */
HT_API ht_status ht_poses_csv_read_frames(const char *path, ht_pose *poses, size_t capacity,
                                          size_t *count, size_t *first_frame, char *err,
                                          size_t err_len);
HT_API ht_status ht_poses_csv_write(const char *path, const ht_pose *poses,
                                    size_t count, char *err, size_t err_len);
/* keypoints.csv: a header "frame,wrist_x,wrist_y,wrist_z,...", then one row
 * per frame of 63 values in mm. Same counting rule as poses.csv. */
HT_API ht_status ht_keypoints_csv_read(const char *path, double *keypoints_mm,
                                       size_t capacity, size_t *count, char *err,
                                       size_t err_len);
HT_API ht_status ht_keypoints_csv_read_frames(const char *path, double *keypoints_mm,
                                              size_t capacity, size_t *count,
                                              size_t *first_frame, char *err, size_t err_len);
HT_API ht_status ht_keypoints_csv_write(const char *path, const double *keypoints_mm,
                                        size_t count, char *err, size_t err_len);

/* ------------------------------------------------------------------------ */
/* Tracker                                                                  */
/* ------------------------------------------------------------------------ */

typedef struct ht_tracker ht_tracker;

/* The cost of a pose against a frame. A is the observed (segmented) cloud,
 * B the model's rendered points (the pixels where the model shows), all in
 * camera mm. "model to data" means a mean or max over B of the distance to
 * A; "data to model" over A of the distance to B, the direction of the
 * paper's eq. 1 and 2. A model-to-data cost alone is lowest for a model
 * tucked inside the data (two model fingers on one real finger, a real
 * finger bare); a data-to-model term penalises what the model leaves
 * unexplained. The values are those of the released enum; the old names
 * HT_COST_D1 and HT_COST_D2 (model to data) are now HT_COST_D1_MODEL and
 * HT_COST_D2_MODEL, so that code written for them does not change meaning
 * silently. */
typedef enum ht_cost {
    HT_COST_F_TRILINEAR = 0, /* the paper's F (eq. 3), trilinear lookups      */
    HT_COST_F_NEAREST = 1,   /* the paper's F, nearest voxel CV[bx][by][bz]   */
    HT_COST_D1_MODEL = 2,    /* exact mean distance, model to data            */
    HT_COST_D2_MODEL = 3,    /* exact directed Hausdorff, model to data       */
    HT_COST_SILHOUETTE = 4,  /* silhouette disagreement over union            */
    /* Two-sided, the default: F (trilinear) + fd_weight * D, with D the mean
     * over the observed hand pixels o of min(|z_obs(o) - z_model(o)|,
     * fd_tau_mm), fd_tau_mm where the model does not render (observed
     * pixels outside the rendered region included), in the same kernel
     * pass as F. mm. */
    HT_COST_FD = 5,
    HT_COST_D1_DATA = 6,     /* the paper's d1 (eq. 1): mean over A of the
                              * exact distance to B, data to model          */
    HT_COST_D2_DATA = 7      /* the paper's d2 (eq. 2): directed Hausdorff
                              * max over A of the distance to B             */
} ht_cost;
#define HT_COST_LAST HT_COST_D2_DATA

typedef enum ht_backend {
    HT_BACKEND_AUTO = 0, /* OpenCL when a device can be had, else plain C */
    HT_BACKEND_OPENCL,   /* OpenCL or fail                                */
    HT_BACKEND_C         /* plain C, no OpenCL                            */
} ht_backend;

/* The depth renderer of the candidate poses. All ray-cast the same
 * quadrics exactly, on the same float parameters; the OpenCL ray caster
 * agrees with the GL shaders to within 0.001 mm on interior pixels, and
 * OSMesa and EGL run the same shaders on the same Mesa, so they give the
 * same bits there (tests/test_render.c). Which of OSMesa and EGL a build
 * has depends on what was installed (meson options osmesa, egl);
 * ht_renderer_built() says. */
typedef enum ht_renderer {
    HT_RENDERER_OSMESA = 0, /* OSMesa (llvmpipe) fragment shaders           */
    HT_RENDERER_OPENCL,     /* the OpenCL ray caster (kernels/render.cl), on
                             * the tracker's OpenCL device, in its context:
                             * F, FD and the silhouette are then scored in
                             * the ray-cast kernel, with no depth tiles     */
    HT_RENDERER_AUTO,       /* default: OpenCL when the tracker's compute
                             * backend is OpenCL and the ray caster opens
                             * there, else OSMesa, else (a build without
                             * OSMesa) EGL (ht_tracker_renderer())           */
    HT_RENDERER_EGL = 3     /* OSMesa's shaders on a headless EGL context
                             * (EGL_MESA_platform_surfaceless, else
                             * EGL_EXT_platform_device): for Mesa >= 25.1,
                             * which has no OSMesa                          */
} ht_renderer;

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

    /* Tracking (ht_track_frame()). */
    /* Segmentation: observed pixels are kept when they lie inside the box of
     * the previous pose's model grown by this margin (<= 0: no box, only the
     * depth range). Default 40 mm. */
    double segment_margin_mm;
    /* The silhouette cost's rendered region of interest is the previous
     * pose's box grown by this margin, projected to the image. Default
     * 30 mm. F, d1 and d2 need no margin: each batch is rendered over the
     * region that holds every pixel its candidate poses can cover. */
    double roi_margin_mm;
    /* At most this many rounds of palm step + finger step (default 6); a
     * round after the first is the last when it lowered the cost by less
     * than alternation_tol (relative, default 0.01). Each round starts its
     * simplices with the previous round's steps times step_shrink (default
     * 0.5), coarse to fine. */
    int alternations;
    double alternation_tol;
    double step_shrink;
    /* 1 (default): the first round also runs finger step then palm step from
     * the same start, and keeps whichever order ends with the lower cost;
     * 0: palm step first only, as the paper does. */
    int both_orders;
    double palm_step_mm;     /* start simplex steps: palm translation, 8 */
    double palm_step_rad;    /* palm rotation, default 0.08 */
    double finger_step_rad;  /* finger angles, default 0.25 */
    /* Each step stops when the simplex has shrunk to size_tol of its start
     * size, or after max_evals evaluations. Defaults 1/64 and 400 (palm),
     * 1200 (fingers). A later round may stop sooner: see size_tol_max at
     * the end of this struct. */
    double size_tol;
    int max_evals_palm;
    int max_evals_fingers;
    int speculative;         /* 1: Torczon's speculative 3n batches; default 0 */
    /* Torczon restarts from the best point with the start steps when a step
     * would stop on its size (ht_mds_options.max_restarts); default 0. */
    int restarts;
    /* 1 (default): when the pose passed in is the one the last frame
     * returned, start from it plus the last frame-to-frame change (a
     * constant-velocity prediction, clamped to the joint limits); 0: start
     * from the pose passed in, as the paper does. */
    int predict;
    /* The two-sided cost (HT_COST_FD): C = F + fd_weight * D, the data term
     * D truncated at fd_tau_mm per observed pixel. Defaults 1 and 25 mm;
     * fd_weight 0 gives F's bits. */
    double fd_weight;
    double fd_tau_mm;
    /* Loss detection (ht_track_frame()): the frame's coverage (see
     * ht_frame_stats) is measured within coverage_mm (default 10); when
     * the lesser of its two shares is under reinit_below (default 0.75:
     * no frame of the paper table's sequences falls under 0.87; 0: never),
     * or no observed pixel is near the previous pose, the tracker
     * re-initialises from the frame alone (ht_initialize()) and keeps the
     * pose that covers the frame better. */
    double coverage_mm;
    double reinit_below;
    /* The renderer of the candidate poses (default HT_RENDERER_AUTO). */
    ht_renderer renderer;
    /* 1: ht_track_frame() finds the hand in each whole frame first
     * (ht_segment_hand() within depth_min_mm..depth_max_mm: the arm, the
     * body and other objects left out) and tracks that, while its
     * re-initialisation sees the whole frame, so that a forearm cut off
     * tells it the fingers' end (ht_initialize()); a frame with no
     * hand-sized blob is a frame without hand. 0 (default): the frame as
     * given, segmented by the previous pose's box alone. */
    int segment_frame;
    /* Round a (0 the first) of a frame's palm and finger steps starts its
     * steps step_shrink^a as large as the first round's, and stops at the
     * first round's final simplex size, size_tol / step_shrink^a of its
     * own start, but at most at size_tol_max of it and never before
     * size_tol. Default 1/64, size_tol's default: every round stops at
     * size_tol of its own start (as any size_tol_max <= size_tol does).
     * 1/16: each round runs at least 4 contractions (log2 of 16) of its
     * own; measured, about a quarter fewer evaluations a frame and less
     * precise finger angles (docs/benchmarks.md, the evals tables).
     * Within (0, 1). */
    double size_tol_max;
    /* The tracker scores a frame's poses on every s-th pixel of every
     * s-th row (a camera of 1/s the focal length and principal point,
     * whose pixel (u, v) is the frame's (s u, s v)), s the largest step
     * that leaves the segmented hand at least score_pixels pixels: the
     * frame's observed points / s^2 >= score_pixels (s at most 8). Default
     * 2500, about the paper's own hand (320x240, fx 285, 600 mm: 2500 to
     * 3400 pixels), which keeps it at s = 1; the same hand at 640x480 is
     * scored at s = 2. The distance volume, the coverage and the
     * re-initialisation still see every pixel. 0: every pixel always.
     * At most 10^7. */
    int score_pixels;
    /* 2 (default): the first round's two orders of palm and finger steps
     * (both_orders) run on two threads at once when the renderer is the
     * OpenCL ray caster scoring in the tracker's context, each with its own
     * renderer state: the same poses, bit for bit, as one after the other,
     * in less time where the device leaves a core idle between launches (a
     * CPU device such as PoCL). The frame's stats count both orders'
     * evaluations, iterations and batches, and the times of the calling
     * thread only. 1: one thread. 1 or 2. */
    int search_threads;
    /* Torczon's contraction factor (ht_mds_options.theta) in the palm and
     * finger steps of ht_track_frame(): a step that finds no better point
     * shrinks its simplex to this fraction. Default 0.5, as the paper's
     * search; ht_initialize() and ht_calibrate_shape() keep 0.5 for their
     * fits whatever this is. 0.25 reaches size_tol in half the
     * contractions: measured, a quarter fewer evaluations a frame; the
     * 320x240 sequences tracked as well or better, the 640x480 ones
     * (scored on every other pixel) less precisely, and a start with two
     * fingers swapped was not undone (docs/benchmarks.md, the contraction
     * table). Within (0, 1). */
    double contraction;
    /* 1 (default): the tracker's searches (the frames' palm and finger
     * steps, ht_initialize()'s and ht_calibrate_shape()'s fits) do not
     * score again a candidate equal, bit for bit, to one of the last
     * 4 (n + 1) that the same search scored (ht_mds_options.reuse): about
     * 5% of a frame's candidate poses on the paper's sequence. 0: every
     * candidate is scored, as in the paper's search. The budgets count
     * the reused candidates, so with the C backend the poses are the same
     * bit for bit either way; the ray caster's score of a pose can differ
     * between two batches by float rounding, and so, rarely, can the
     * poses (1 of 31 measured sequences, docs/benchmarks.md). 0 or 1. */
    int reuse_points;
    /* The palm step's start simplex follows the palm's motion: when a frame
     * starts from the pose the last frame returned (history of two frames),
     * its palm steps start at f times palm_step_mm and palm_step_rad, f =
     * palm_step_motion * m clamped to [0.25, 1], m the largest of the six
     * palm parameters' last frame-to-frame changes, each in its own start
     * step; each palm step still stops at the same simplex size (size_tol
     * of the unscaled start, at most half of the scaled one). A still palm
     * starts at a quarter and skips the two contractions that would get
     * there; at 4, a palm that moved a quarter step or more starts at full
     * size. Default 0: the start steps always. Measured at 4 over 31
     * sequences: 6% fewer evaluations a frame on the paper's (0.88x its
     * time), as many on the moving palm, 2% fewer at 640x480, the means as
     * accurate, but worst frames of 5.1 mm against 4.8 at most, and at 16
     * 6.7 mm on the paper table's own sequence: not the default
     * (docs/benchmarks.md, "The palm steps' start from the palm's motion").
     * >= 0, finite. */
    double palm_step_motion;
} ht_options;

HT_API void ht_options_default(ht_options *opt);
HT_API ht_status ht_options_check(const ht_options *opt, char *err, size_t err_len);

/* shape may be NULL (default hand); opt may be NULL (defaults). Fails only
 * on invalid arguments (ht_camera_check(), ht_hand_shape_check() and
 * ht_options_check() give the text) or lack of memory: the renderer and the
 * OpenCL device are opened on first need, and their errors go to
 * ht_tracker_last_error(). */
HT_API ht_status ht_tracker_create(const ht_camera *cam, const ht_hand_shape *shape,
                                   const ht_options *opt, ht_tracker **out);
/* Accepts NULL. */
HT_API void ht_tracker_destroy(ht_tracker *t);
/* Text of the last error on this tracker ("" when none); valid until the next
 * call on it. With NULL it returns "tracker is NULL". */
HT_API const char *ht_tracker_last_error(const ht_tracker *t);

/* The tracker's hand shape: a copy out, or a new one in (checked with
 * ht_hand_shape_check(); the prediction's history is cleared, so the next
 * ht_track_frame() starts from the pose passed in). */
HT_API ht_status ht_tracker_get_shape(const ht_tracker *t, ht_hand_shape *shape);
HT_API ht_status ht_tracker_set_shape(ht_tracker *t, const ht_hand_shape *shape);

/* What computes the distance volume and the costs: "OpenCL: <platform> /
 * <device>", or "C (...)" with the reason when the plain-C fallback is in
 * use. The OpenCL device is opened on first need, so this call opens it.
 * Never NULL. */
HT_API const char *ht_tracker_device(ht_tracker *t);

/* The renderer of the candidate poses: "opencl", "osmesa" or "egl" (what
 * HT_RENDERER_AUTO chose). It is opened on first need, so this call opens
 * it; NULL when it cannot be opened (ht_tracker_last_error() says why). */
HT_API const char *ht_tracker_renderer(ht_tracker *t);
/* Why the renderer is not the OpenCL ray caster under HT_RENDERER_AUTO:
 * "" when it is, or when options.renderer named a renderer; else the
 * reason AUTO fell back to a GL renderer (no OpenCL compute backend, or
 * the ray caster's error on the tracker's device), which renders and
 * scores each evaluation several times slower (docs/benchmarks.md).
 * Opens the renderer, as ht_tracker_renderer() does; when that fails,
 * the error (ht_tracker_last_error()). Never NULL; "tracker is NULL" for
 * NULL. */
HT_API const char *ht_tracker_renderer_note(ht_tracker *t);

/* 1 when this library was built with that renderer, else 0 (also for a
 * value that is not a renderer). HT_RENDERER_OPENCL and HT_RENDERER_AUTO
 * are always built (whether an OpenCL device opens is a run-time matter);
 * asking a tracker for a renderer that is not built fails with
 * HT_ERR_UNSUPPORTED. */
HT_API int ht_renderer_built(ht_renderer r);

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
/* Derivative-free minimisation of f: R^n -> R by the multi-directional
 * search of Dennis and Torczon ("Direct search methods on parallel machines",
 * SIAM J. Optim. 1:448-474, 1991) and Torczon ("On the convergence of the
 * multidirectional search algorithm", SIAM J. Optim. 1:123-145, 1991).
 *
 * Each iteration, with v0 the best vertex of the simplex v0..vn:
 *   reflect   r_i = 2 v0 - v_i;
 *   if min f(r_i) < f(v0): expand e_i = v0 - mu (v_i - v0), and keep the
 *     expanded simplex if min f(e_i) < min f(r_i), else the reflected one;
 *   otherwise contract c_i = v0 + theta (v_i - v0);
 *   then the best vertex of the new simplex becomes v0 (v0 stays on ties).
 * With mu = 2 and theta = 1/2 (the paper's values) every point lies on a
 * lattice spanned by the start edges scaled by 2^-k, which is what the
 * convergence proof rests on; the simplex size relative to the start is
 * exactly mu^expansions * theta^contractions.
 *
 * The objective is a batch callback: one call evaluates all the points of a
 * step, so a caller that renders poses can render them as one batch.
 * The search never allocates: it runs in a workspace of
 * ht_mds_workspace_size() bytes that the caller provides (or, with a NULL
 * workspace, that the call allocates once before its loop and frees after).
 * It keeps no state between calls and is reentrant: separate calls may run
 * in parallel on separate threads with separate workspaces. */

/* Evaluates k points x (row-major, k x n) into f (k values). Returns 0, or
 * non-zero to abort the search (ht_mds_minimize() then returns
 * HT_ERR_CALLBACK). A value that is not finite (NaN, +-inf) counts as an
 * infeasible point: worse than any finite value. x is valid only during the
 * call. */
typedef int (*ht_mds_batch_fn)(void *user, const double *x, size_t k, size_t n,
                               double *f);

typedef enum ht_mds_mode {
    /* Reflection as one batch of n points, then expansion or contraction as a
     * second batch of n: at most 2n evaluations in two calls per iteration. */
    HT_MDS_SEQUENTIAL = 0,
    /* Reflection, expansion and contraction as one batch of 3n points; the
     * decisions, hence the simplices, are those of HT_MDS_SEQUENTIAL, and the
     * n points that sequential mode would not evaluate can only improve the
     * best point. Pays off when a batch of 3n costs about one of n. */
    HT_MDS_SPECULATIVE = 1
} ht_mds_mode;

typedef enum ht_mds_bounds {
    /* Extreme barrier (default): a point outside the box is never passed to
     * the callback and counts as infeasible (+inf). The search stays on its
     * lattice. */
    HT_MDS_BARRIER = 0,
    /* Project each point onto the box, then evaluate it; the projected point
     * is the one kept. Projection leaves the lattice: the simplex can flatten
     * against a bound, so the convergence proof no longer applies and the
     * relative size counts only the scalings, not the flattening. */
    HT_MDS_PROJECT = 1
} ht_mds_bounds;

/* Which stopping test ended the search; tested in this order at the start of
 * every iteration. Size and f_spread end the search only when no restart
 * follows (see max_restarts). */
typedef enum ht_mds_stop {
    HT_MDS_STOP_NONE = 0,         /* not stopped (an error ended the call) */
    HT_MDS_STOP_TARGET,           /* best f <= f_target                    */
    HT_MDS_STOP_SIZE,             /* relative simplex size <= size_tol     */
    HT_MDS_STOP_F_SPREAD,         /* max f - min f over the simplex <= f_tol */
    HT_MDS_STOP_MAX_ITERATIONS,   /* iterations == max_iterations          */
    HT_MDS_STOP_MAX_EVALUATIONS   /* the next batch would pass max_evaluations */
} ht_mds_stop;

/* "target", "size", "f_spread", "max_iterations", "max_evaluations", "none";
 * never NULL ("unknown" when out of range). */
HT_API const char *ht_mds_stop_name(ht_mds_stop s);

typedef struct ht_mds_options {
    ht_mds_mode mode;       /* default HT_MDS_SEQUENTIAL                   */
    ht_mds_bounds bounds;   /* default HT_MDS_BARRIER                      */
    /* Stop when mu^expansions * theta^contractions <= size_tol, i.e. when the
     * simplex edges are size_tol times those of the start. Default 1e-8;
     * 0 leaves only the underflow of the size to 0. */
    double size_tol;
    /* Stop when max f - min f over the n+1 vertices <= f_tol; 0 (default)
     * turns the test off. */
    double f_tol;
    /* Stop when the best f <= f_target; default -HUGE_VAL (off). */
    double f_target;
    size_t max_iterations;  /* 0 (default): no limit                       */
    /* 0 (default): no limit. Otherwise at least n + 1 (the start simplex is
     * always evaluated); the search stops before a batch that would take the
     * count past it, so res->evaluations + res->reused <= max_evaluations
     * (the points that reuse takes from the memo count: the same search
     * with and without reuse). */
    size_t max_evaluations;
    /* When the size or f-spread test fires and the last (re)start improved
     * the best f, restart from the best point with the start simplex's
     * edges (flipped where they leave the box), at most this many times;
     * default 0, Torczon's algorithm as published. Restarts matter on
     * bounds: there the edges of the simplex, rotated by the changes of
     * best vertex, can all point out of the box or uphill, and the search
     * stalls short of the bound (e.g. at f = 2.25 instead of 2 on a
     * quadratic in [0,1]^3, see tests/test_mds.c); bound-constrained pattern
     * search needs the coordinate directions (Lewis and Torczon, SIAM J.
     * Optim. 9:1082-1099, 1999), which a restart brings back. */
    size_t max_restarts;
    double mu;              /* expansion factor, > 1; default 2            */
    double theta;           /* contraction factor, in (0, 1); default 1/2  */
    /* 1 (default): a point equal, bit for bit, to one of the last 4 (n + 1)
     * points that this call passed to the callback is not passed again; it
     * takes the value it got then (res->reused counts them). Torczon's
     * lattice brings such points back: once a reflection is kept, the next
     * reflection of the old best vertex is the expansion point just
     * evaluated. With an objective that gives a point the same value
     * whenever it is asked, the search is the same as with 0 (budget and
     * all: max_evaluations counts the reused points), in fewer
     * evaluations. 0: every feasible point goes to the callback. */
    int reuse;
} ht_mds_options;

HT_API void ht_mds_options_default(ht_mds_options *opt);

/* The function to minimise. lower and upper (n values each, entries may be
 * +-HUGE_VAL) bound the search, or are both NULL for no bounds. */
typedef struct ht_mds_problem {
    size_t n;
    ht_mds_batch_fn fn;
    void *user;
    const double *lower;
    const double *upper;
} ht_mds_problem;

typedef struct ht_mds_result {
    double f_best;          /* f at x_best: the best value ever evaluated  */
    size_t iterations;      /* completed iterations                        */
    size_t evaluations;     /* points passed to the callback               */
    size_t batches;         /* callback calls                              */
    size_t expansions;      /* iterations that kept the expanded simplex   */
    size_t contractions;    /* iterations that contracted                  */
    size_t restarts;        /* restarts done (see max_restarts)            */
    /* mu^e * theta^c with e, c the expansions and contractions since the
     * last (re)start: the size of the final simplex relative to the start */
    double size_rel;
    ht_mds_stop stop;
    /* feasible points that took a value from an earlier batch of this call
     * instead of the callback (opt->reuse); not in evaluations */
    size_t reused;
} ht_mds_result;

/* Bytes of workspace that ht_mds_minimize*() need for n parameters with
 * these options (NULL: defaults); 0 when n is 0 or the size overflows. */
HT_API size_t ht_mds_workspace_size(size_t n, const ht_mds_options *opt);

/* Minimises from the right-angled simplex x0, x0 + steps[i] e_i (i < n).
 * steps are per parameter (mm and radians mix), finite and non-zero, and may
 * be negative; a vertex x0 + steps[i] e_i outside the box is replaced by
 * x0 - steps[i] e_i when that one is inside. x0 must be finite and inside
 * the box (else HT_ERR_INFEASIBLE). opt NULL: defaults. work: at least
 * ht_mds_workspace_size(n, opt) bytes aligned for double, or NULL
 * (work_size 0) to allocate it once for the call. On HT_OK, x_best (n
 * values, may be x0) receives the best point ever evaluated and *res the
 * counts and the stopping test; on HT_ERR_CALLBACK they hold the best point
 * found before the abort. HT_ERR_INFEASIBLE also when no vertex of the start
 * simplex has a finite value. res may be NULL. */
HT_API ht_status ht_mds_minimize(const ht_mds_problem *prob, const double *x0,
                                 const double *steps, const ht_mds_options *opt,
                                 void *work, size_t work_size, double *x_best,
                                 ht_mds_result *res, char *err, size_t err_len);

/* Same from a caller-supplied simplex: n + 1 vertices, row-major
 * (n + 1) x n, finite, inside the box, with linearly independent edges
 * v_i - v_0. x_best must not overlap simplex. */
HT_API ht_status ht_mds_minimize_simplex(const ht_mds_problem *prob,
                                         const double *simplex,
                                         const ht_mds_options *opt, void *work,
                                         size_t work_size, double *x_best,
                                         ht_mds_result *res, char *err,
                                         size_t err_len);

/* ------------------------------------------------------------------------ */
/* Tracking                                                                 */
/* ------------------------------------------------------------------------ */

/* What one frame cost. Times are wall-clock seconds. */
typedef struct ht_frame_stats {
    double cost;                 /* final cost of the returned pose (mm but for
                                  * the silhouette cost)                     */
    size_t observed_points;      /* |A| after segmentation                   */
    size_t evaluations_palm;     /* poses scored in the palm steps           */
    size_t evaluations_fingers;  /* poses scored in the finger steps         */
    size_t iterations_palm;      /* Torczon iterations, palm steps           */
    size_t iterations_fingers;   /* Torczon iterations, finger steps         */
    size_t batches;              /* render + cost launches                   */
    double time_segment_s;       /* segmentation and the observed cloud      */
    double time_volume_s;        /* voxelization + EDT (or the d1/d2 index)  */
    double time_render_s;        /* forward kinematics + rendering; with the
                                  * OpenCL ray caster scoring in its kernel
                                  * (F, FD, silhouette), the reduction too  */
    double time_cost_s;          /* cost reduction on the depth tiles (0
                                  * when the ray caster scores)             */
    double time_optimizer_s;     /* Torczon's own bookkeeping                */
    double time_total_s;
    /* How well the returned pose explains the frame, pixel by pixel: the
     * share of the observed hand pixels where the model renders within
     * options.coverage_mm of their depth, and the share of the model's
     * pixels where the frame holds depth within coverage_mm. 1 is all. */
    double coverage_data;
    double coverage_model;
    /* 1 when the pose came from ht_initialize() on this frame: the
     * coverage fell under options.reinit_below, or the hand was not near
     * the previous pose, and the frame alone explained it better. */
    int reinitialized;
    /* The poses were scored on every pixel_step-th pixel of every
     * pixel_step-th row (options.score_pixels); 1: every pixel. 0 when
     * the palm and finger steps did not run (no hand near the previous
     * pose: no pose, or the re-initialisation's alone). */
    int pixel_step;
    /* The palm steps started at this fraction of the start steps
     * (options.palm_step_motion: 1 the full steps, 0.25 the least); 0 when
     * the palm and finger steps did not run, as for pixel_step. */
    double palm_step_scale;
} ht_frame_stats;

/* Tracks one frame: depth_mm is the frame's depth image (camera size, mm,
 * 0 = no data); *pose holds the previous frame's pose (or the initial pose)
 * and receives the new one. Two Torczon steps, alternated
 * options.alternations times: the 6 palm parameters with the fingers fixed,
 * then the 20 finger angles within the joint limits with the palm fixed; the
 * simplex vertices of each iteration are rendered as one tiled batch and
 * scored by one cost launch.
 * HT_ERR_NO_HAND when segmentation keeps no pixel: *pose is left unchanged
 * and the next frame carries on from it. stats may be NULL. */
HT_API ht_status ht_track_frame(ht_tracker *t, const uint16_t *depth_mm, ht_pose *pose,
                                ht_frame_stats *stats);

/* The poses the tracker predicts from: ht_track_frame() remembers the last
 * two poses it returned (a re-initialised frame starts that over with one),
 * and when the pose passed in is the last of them it starts from it plus
 * their difference (options.predict). This sets them as if the last
 * `count` calls (0, 1 or 2) had returned poses[0..count-1], oldest first,
 * so that a run stopped after a frame continues bit for bit as if it had
 * not stopped (httrack track --resume). count 0 forgets them. */
HT_API ht_status ht_tracker_set_history(ht_tracker *t, const ht_pose *poses, size_t count);

/* Scores `count` poses against one observed depth image with the tracker's
 * cost (options.cost): costs[k] for poses[k]. The observation is segmented
 * by the depth range only. FD, F, d1 and d2 are in mm (see ht_cost); the
 * silhouette cost is |model xor observed| / |model or observed|. A pose
 * that renders no pixel costs +INFINITY. HT_ERR_NO_HAND when no observed
 * pixel is in range.
 * stats (may be NULL) receives the times and the observed point count. */
HT_API ht_status ht_evaluate_costs(ht_tracker *t, const uint16_t *observed_depth_mm,
                                   const ht_pose *poses, size_t count, double *costs,
                                   ht_frame_stats *stats);

/* ------------------------------------------------------------------------ */
/* Hand-size calibration                                                    */
/* ------------------------------------------------------------------------ */
/* Real hands differ in size, and a model of the wrong size cannot explain
 * the data however it is posed. ht_calibrate_shape() fits the tracker's
 * hand shape to several frames with their poses, alternating:
 *   1. each frame's pose, re-fitted with the shape fixed (the palm and
 *      finger steps of ht_track_frame(), from the frame's current pose);
 *   2. the shape, with the poses fixed: Torczon's search over factors that
 *      multiply the start shape's dimensions (below), every candidate shape
 *      rendered at every frame's pose in one batch per frame, its cost the
 *      mean over the frames.
 * The cost is always the two-sided HT_COST_FD (with the tracker's
 * fd_weight and fd_tau_mm), whatever options.cost says: F alone is lowest
 * for a model that shrinks inside the data. Each frame is segmented once,
 * around its pose as passed in, as ht_track_frame() would.
 *
 * The factors, each within [min_factor, max_factor] of the start shape:
 *   HT_CALIB_SCALE    the global scale (shape.scale);
 *   HT_CALIB_PALM     palm width, length and thickness (the finger bases'
 *                     x, y and z move with them);
 *   HT_CALIB_LENGTHS  per finger, its three phalanx lengths;
 *   HT_CALIB_RADII    per finger, its four radii.
 * The scale is fitted first in each round, then the other factors. */
enum {
    HT_CALIB_SCALE = 1,
    HT_CALIB_PALM = 2,
    HT_CALIB_LENGTHS = 4,
    HT_CALIB_RADII = 8,
    HT_CALIB_ALL = 15
};

typedef struct ht_calibrate_options {
    unsigned params;     /* HT_CALIB_* bits; default HT_CALIB_ALL           */
    int rounds;          /* pose + shape alternations, default 3           */
    int max_evals;       /* evaluations per shape step, default 600        */
    double step;         /* start simplex step of each factor, default 0.06 */
    double min_factor;   /* bounds of every factor, default 0.6 and 1.6    */
    double max_factor;
} ht_calibrate_options;

typedef struct ht_calibrate_stats {
    double cost_start;   /* mean two-sided cost over the frames, before    */
    double cost_end;     /* and after (mm)                                 */
    size_t evaluations;  /* shape candidates scored (each at every frame)  */
    int rounds;          /* rounds done                                    */
    double time_s;
} ht_calibrate_stats;

HT_API void ht_calibrate_options_default(ht_calibrate_options *opt);

/* Fits the shape to `count` frames depth_mm[0..count-1] (camera size, mm)
 * whose poses[] are given (e.g. tracked with the current shape); poses[]
 * receive the poses re-fitted with the final shape, *shape (may be NULL)
 * the fitted shape, and the tracker uses it from then on
 * (ht_tracker_set_shape()). opt and stats may be NULL. HT_ERR_NO_HAND
 * when a frame keeps no pixel around its pose; the tracker's shape is
 * then unchanged. */
HT_API ht_status ht_calibrate_shape(ht_tracker *t, const uint16_t *const *depth_mm,
                                    size_t count, ht_pose *poses,
                                    const ht_calibrate_options *opt, ht_hand_shape *shape,
                                    ht_calibrate_stats *stats);

/* ------------------------------------------------------------------------ */
/* Initialisation from one frame                                            */
/* ------------------------------------------------------------------------ */
/* ht_initialize() finds the hand's pose in one frame with no prior pose:
 *   1. the hand is segmented in the whole frame (ht_segment_hand(), with the
 *      tracker's depth range);
 *   2. 1200 hypotheses are made from the hand's principal axes: the palm's
 *      y axis along the hand's axis (fingers to the tip, from either end of
 *      the segmented hand), the back of the hand either way along the
 *      blob's normal, turned by -0.6..0.6 rad (5 steps) about the axis and
 *      by -0.3, 0 or 0.3 rad about the palm's x axis, the palm's centre
 *      95..175 mm from the tip (5 steps), and four finger sets (straight,
 *      spread, relaxed, a fist); they are scored in batches by the
 *      two-sided cost;
 *      (600, from the tip's end alone, when the segmentation cut a forearm
 *      off the other);
 *   3. the eight best palms (six from one end; first the best of each end
 *      and side) each get a finger sweep (every finger in turn set to the
 *      best of a grid of its angles, 60 or 81 poses scored as one batch),
 *      and the palm step alone; the three cheapest of them then get a
 *      second sweep;
 *   4. the best of those is refined by ht_track_frame()'s palm and finger
 *      steps, swept once more and, if that lowered its cost by 3% or more,
 *      refined again;
 *   5. that pose is turned about its palm's normal by +-0.15 and +-0.3 rad;
 *      the best turn is swept, stepped and refined as in 3 and 4 against
 *      the frame on every other pixel (a quarter of the pixels a pose),
 *      refined once more against the frame itself, and kept if it costs
 *      less there.
 * The cost is always HT_COST_FD: a pose that renders almost nothing cannot
 * win it. HT_ERR_NO_HAND when no hand-sized blob is in range. */
typedef struct ht_init_stats {
    size_t hand_pixels;  /* the segmented hand's pixels                  */
    size_t hypotheses;   /* scored                                      */
    size_t refined;      /* palms swept and refined (step 3)            */
    double cost;         /* the returned pose's two-sided cost (mm)     */
    double time_s;
} ht_init_stats;

/* *pose receives the pose; stats may be NULL. The prediction's history is
 * left alone: pass the pose to ht_track_frame() for the next frame. */
HT_API ht_status ht_initialize(ht_tracker *t, const uint16_t *depth_mm, ht_pose *pose,
                               ht_init_stats *stats);

#ifdef __cplusplus
}
#endif

#endif /* HANDTRACK_H */
