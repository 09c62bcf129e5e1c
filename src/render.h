/* Depth renderer interface. A backend draws the quadric geometry of a batch
 * of poses as tiles of one framebuffer and reads back metric depth.
 *
 * Every tile shows the same region of interest (ROI) of the camera image:
 * pixels u0 <= u < u0 + w, v0 <= v < v0 + h, with the camera's exact
 * intrinsics. The output is float depth in mm (camera z, 0 = no hand), in
 * the framebuffer's tile grid: tile k sits at grid column k % cols and row
 * k / cols, so pixel (x, y) of tile k is at
 *     out[(row * h + y) * pitch + col * w + x],  pitch = cols * w.
 * The grid is chosen by the renderer (rd_layout()) and depends only on the
 * ROI size and the batch size. */
#ifndef HT_RENDER_H
#define HT_RENDER_H

#include <stddef.h>

#include "clctx.h"
#include "hand_model.h"
#include "handtrack.h"

typedef struct rd_renderer rd_renderer;

typedef struct rd_roi {
    int u0, v0, w, h;
} rd_roi;

typedef struct rd_layout {
    int cols, rows;   /* tile grid                                 */
    int pitch;        /* floats per framebuffer row = cols * roi.w */
    size_t floats;    /* floats in the whole output = pitch * rows * roi.h */
} rd_layout;

/* Creates a renderer whose framebuffer is fixed at fb_w x fb_h pixels (the
 * largest tile grid it can draw). backend: "osmesa", "egl" (the same
 * shaders on a headless EGL context, render_egl.c), NULL for
 * rd_default_gl_backend(), or "opencl" (the ray caster of
 * kernels/render.cl, on the device that HT_OPENCL_DEVICE names, else the
 * first). A known backend that this build lacks (meson -Dosmesa=disabled,
 * -Degl=disabled, or its library missing at configure time):
 * HT_ERR_UNSUPPORTED, "... built without OSMesa". */
ht_status rd_create(const char *backend, int fb_w, int fb_h, rd_renderer **out,
                    char *err, size_t err_len);
/* The same, on an OpenCL device for the "opencl" backend (the selector of
 * clx_create(): NULL or "" for HT_OPENCL_DEVICE, then the first). */
ht_status rd_create_on(const char *backend, const char *device, int fb_w, int fb_h,
                       rd_renderer **out, char *err, size_t err_len);
/* The same in an OpenCL context that the caller owns (borrowed: it must
 * outlive the renderer), for a backend that can use one ("opencl"); the
 * renderer can then score batches against buffers of that context
 * (rd_score()). Other backends, or cl NULL: rd_create_on(backend, NULL). */
ht_status rd_create_in(const char *backend, clx_ctx *cl, int fb_w, int fb_h,
                       rd_renderer **out, char *err, size_t err_len);
void rd_destroy(rd_renderer *r);

/* 1 when the backend of that name ("osmesa", "egl", "opencl") is built in,
 * else 0 (also for unknown names). */
int rd_backend_built(const char *name);
/* The GL backend that NULL asks for: "osmesa" when built, else "egl" (a
 * build has at least one of them). */
const char *rd_default_gl_backend(void);

/* Name of the renderer's backend ("osmesa", "egl", "opencl"); the framebuffer size it was
 * created with. */
const char *rd_backend_name(const rd_renderer *r);
void rd_framebuffer_size(const rd_renderer *r, int *fb_w, int *fb_h);

/* Threads: one renderer must not be used by two threads at once; separate
 * renderers (each has its own GL context) may render in parallel. Every call
 * makes the renderer's context current and releases it before returning, so
 * a renderer may move between threads from one call to the next.
 *
 * rd_render() returns HT_ERR_INVALID_ARG for NULL pointers, n == 0, a bad
 * camera, an ROI not inside the camera image, geometry counts over HM_MAX_*
 * or non-finite / negative values; HT_ERR_SIZE when the tiles do not fit.
 * Degenerate primitives (zero radius or length, flat patch map, empty y
 * range) draw nothing. Depth is exact to float precision: each primitive is
 * ray-cast through the pixel centre. */

/* How many tiles of roi size the framebuffer holds (0: not one, or a bad
 * ROI). */
size_t rd_max_tiles(const rd_renderer *r, const rd_roi *roi);

/* Grid for n tiles of roi size. HT_ERR_SIZE when they do not fit. */
ht_status rd_layout_for(const rd_renderer *r, const rd_roi *roi, size_t n,
                        rd_layout *layout, char *err, size_t err_len);

/* The image range {umin, umax, vmin, vmax} (continuous pixel coordinates,
 * pixel u's centre at u) of the 8 corners of the box lo..hi (camera mm);
 * a corner nearer than 1 mm is taken at Z = 1 mm. */
void rd_box_image_range(const ht_camera *cam, const double lo[3], const double hi[3],
                        double range[4]);

/* The smallest ROI inside the camera image that holds every pixel that one
 * of the n geometries can cover. A pixel is covered when the ray through its
 * centre meets a primitive; every primitive lies in the union of the
 * geometries' boxes (hm_geometry_bounds()), and the image of a box in front
 * of the camera lies in the hull of its 8 corners' images, so the ROI is
 * the corners' pixel range grown by 1 pixel for rounding. A box reaching
 * within 1 mm of the camera plane gives the whole image; a box that misses
 * the image (or lies behind the camera) gives a 1x1 ROI at the image's
 * nearest corner, where nothing renders. cam must be valid, n >= 1. */
void rd_roi_covering(const ht_camera *cam, const hm_geometry *geoms, size_t n, rd_roi *roi);

/* Renders n poses' geometry. `out` holds layout.floats floats (from
 * rd_layout_for()); it should be 128-byte aligned, so that it can back an
 * OpenCL buffer without a copy. */
ht_status rd_render(rd_renderer *r, const ht_camera *cam, const rd_roi *roi,
                    const hm_geometry *geoms, size_t n, float *out,
                    char *err, size_t err_len);

/* Scoring in the renderer: a backend that can (the OpenCL ray caster, made
 * with rd_create_in()) looks every model pixel it finds up in the distance
 * volume of the observed cloud, or compares it with the observed depth,
 * and reduces them per pose on the device, so that a batch's costs need no
 * depth tiles at all. What is reduced per pose (cost.h has the costs made
 * of them):
 *   RD_SCORE_F_NEAREST, RD_SCORE_F_TRILINEAR: sum = the lookups' sum over
 *       the model pixels (cost.h's lookups, the same float operations as
 *       the cost kernels), count = the model pixels, data = 0;
 *   RD_SCORE_FD: as trilinear, and data = the sum over the model pixels
 *       where the observed depth O > 0 of max(tau - |z_O - z_B|, 0);
 *   RD_SCORE_SILHOUETTE: count = the model pixels, data = those of them
 *       where O > 0; sum = 0.
 * The buffers belong to the context `cl` the renderer was made in. */
typedef enum rd_score_mode {
    RD_SCORE_F_NEAREST = 1,
    RD_SCORE_F_TRILINEAR = 2,
    RD_SCORE_FD = 3,
    RD_SCORE_SILHOUETTE = 4
} rd_score_mode;

typedef struct rd_score_args {
    rd_score_mode mode;
    const clx_ctx *cl;  /* the context of the buffers                     */
    cl_mem volume;      /* the distance volume, padded layout (F, FD)     */
    float lo[3], hi[3]; /* its box, as cost_vparams: origin, far corner   */
    float inv_voxel;
    int n[3], pitch;
    cl_mem observed;    /* the segmented depth, camera size, uint16 mm (FD, silhouette) */
    float tau_mm;       /* FD's truncation                                */
    /* 0: the backend may score a batch whose poses differ in a few
     * primitives as differences from a reference pose (the same per-pixel
     * values, added in another order); 1: every pose whole */
    int whole;
} rd_score_args;

/* 1 when r can score against buffers of context cl, else 0. */
int rd_can_score(const rd_renderer *r, const clx_ctx *cl);

/* Scores n poses' geometry over the ROI into sums, counts and data
 * (n values each, as above). The checks of
 * rd_render(); HT_ERR_UNSUPPORTED when rd_can_score(r, a->cl) is 0,
 * HT_ERR_INVALID_ARG for a mode without its buffer. n is not limited by
 * the framebuffer. */
ht_status rd_score(rd_renderer *r, const ht_camera *cam, const rd_roi *roi,
                   const hm_geometry *geoms, size_t n, const rd_score_args *a,
                   double *sums, long *counts, double *data, char *err, size_t err_len);

/* 1 when r's last rd_score() scored its batch as differences from a
 * reference pose, else 0. */
int rd_scored_as_differences(const rd_renderer *r);

/* How the ray caster scores a batch as differences: items > 0, that many
 * of its tiles a work-item of one block (kernels/render.cl's
 * score_deltas(), the reference cast once a block and work-item), -1 all
 * of them (a CPU device's default), 0 render_tiles()'s work-item a block
 * and tile (other devices'). The same sums bit for bit every way; for
 * tests and measurements. Other backends ignore it. */
void rd_set_delta_items(rd_renderer *r, int items);

/* The backend behind the interface; a new backend fills one of these. */
typedef struct rd_backend {
    const char *name;
    ht_status (*create)(const char *device, int fb_w, int fb_h, void **state, char *err,
                        size_t err_len);
    /* optional: the same in the caller's context */
    ht_status (*create_in)(clx_ctx *cl, int fb_w, int fb_h, void **state, char *err,
                           size_t err_len);
    void (*destroy)(void *state);
    ht_status (*render)(void *state, const ht_camera *cam, const rd_roi *roi,
                        const rd_layout *layout, const hm_geometry *geoms, size_t n,
                        float *out, char *err, size_t err_len);
    /* optional: scoring (rd_score()) */
    int (*scores_in)(const void *state, const clx_ctx *cl);
    ht_status (*score)(void *state, const ht_camera *cam, const rd_roi *roi,
                       const hm_geometry *geoms, size_t n, const rd_score_args *a,
                       double *sums, long *counts, double *data, char *err,
                       size_t err_len);
    int (*scored_as_differences)(const void *state); /* optional */
    void (*set_delta_items)(void *state, int items);  /* optional */
} rd_backend;

#ifdef HT_HAVE_OSMESA
extern const rd_backend rd_backend_osmesa; /* "osmesa": OSMesa (llvmpipe) shaders */
#endif
#ifdef HT_HAVE_EGL
extern const rd_backend rd_backend_egl;    /* "egl": the same shaders on EGL */
#endif
extern const rd_backend rd_backend_cl;     /* "opencl": kernels/render.cl */

#endif
