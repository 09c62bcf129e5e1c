/* The tracker object: owns the camera, the hand shape, the renderer and,
 * opened on first need, the OpenCL context and the distance volume. The
 * public entry points that need such state live here. */
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clctx.h"
#include "cost.h"
#include "hand_model.h"
#include "handtrack.h"
#include "pointcloud.h"
#include "render.h"
#include "tracker.h"
#include "util.h"
#include "volume.h"

/* The renderer's framebuffer: fixed per context (see render.h). 2048^2 holds
 * 48 full 320x240 frames or 64 tiles of a 256x256 region of interest. */
enum { FB_SIDE = 2048 };

/* What a search needs of its own to run beside the tracker's first one on
 * another thread: a ray caster in the tracker's OpenCL context (its own
 * kernel object and arena), the per-pose sums, the batch's poses and
 * geometry, the optimizer's workspace and an error buffer. The tracker's
 * own search uses the tracker's fields for these. */
typedef struct tk_lane {
    clx_ctx cl;         /* the tracker's, but for a command queue of its own */
    rd_renderer *rd;
    cost_sums sums;
    hm_geometry *geoms;
    ht_pose *batch_poses;
    void *mds_work;
    char err[1024];
} tk_lane;

struct ht_tracker {
    ht_camera cam;
    ht_hand_shape shape;
    ht_options opt;
    char device_sel[256]; /* copy of opt.opencl_device */
    char err[4096];

    rd_renderer *rd;
    float *tiles;       /* 128-byte aligned render output */
    size_t tiles_cap;   /* floats */

    int compute_ready;  /* 1 once cl/vol were set up (or the C fallback chosen) */
    clx_ctx *cl;        /* NULL: plain-C backend */
    vol_ctx *vol;
    cost_ctx *cost;
    char device_text[640];
    /* why HT_RENDERER_AUTO did not get the ray caster ("" when it did, or
     * when another renderer was asked for); ht_tracker_renderer_note() */
    char renderer_note[1024];

    /* per-frame scratch, grown on demand and kept */
    uint16_t *mask;     /* segmented depth, camera size */
    uint16_t *hand;     /* opt.segment_frame: the frame's hand, camera size */
    float *points;      /* observed cloud A, xyz */
    size_t points_cap;  /* points */
    hm_geometry *geoms; /* opt.max_batch */
    ht_pose *batch_poses;
    void *mds_work;
    size_t mds_work_size;
    /* the second search lane (search_threads 2), made on first need */
    tk_lane *lane;
    int lane_tried;     /* 1 once lane was made or could not be */

    /* the last two poses ht_track_frame() returned, for the prediction */
    int history;        /* how many of them are valid: 0, 1 or 2 */
    ht_pose last_out, prev_out;
};

void ht_options_default(ht_options *opt)
{
    if (!opt)
        return;
    memset(opt, 0, sizeof *opt);
    opt->backend = HT_BACKEND_AUTO;
    opt->opencl_device = NULL;
    opt->cost = HT_COST_FD;
    opt->voxel_mm = 2.0;
    opt->margin_mm = 30.0;
    opt->max_voxels = (size_t)64 << 20;
    opt->depth_min_mm = 100.0;
    opt->depth_max_mm = 2000.0;
    opt->max_batch = 64;
    opt->segment_margin_mm = 40.0;
    opt->roi_margin_mm = 30.0;
    opt->alternations = 6;
    opt->alternation_tol = 0.01;
    opt->step_shrink = 0.5;
    opt->both_orders = 1;
    opt->palm_step_mm = 8.0;
    opt->palm_step_rad = 0.08;
    opt->finger_step_rad = 0.25;
    opt->size_tol = 1.0 / 64.0;
    opt->size_tol_max = 1.0 / 64.0;
    opt->score_pixels = 2500;
    opt->search_threads = 2;
    opt->contraction = 0.5;
    opt->reuse_points = 1;
    opt->palm_step_motion = 0.0;
    opt->max_evals_palm = 400;
    opt->max_evals_fingers = 1200;
    opt->speculative = 0;
    opt->restarts = 0;
    opt->predict = 1;
    opt->fd_weight = 1.0;
    opt->fd_tau_mm = 25.0;
    opt->coverage_mm = 10.0;
    opt->reinit_below = 0.75;
    opt->renderer = HT_RENDERER_AUTO;
}

ht_status ht_options_check(const ht_options *o, char *err, size_t len)
{
    if (!o)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "options is NULL");
    if (o->backend < HT_BACKEND_AUTO || o->backend > HT_BACKEND_C)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "options.backend %d is not a ht_backend",
                       (int)o->backend);
    if (o->cost < HT_COST_F_TRILINEAR || o->cost > HT_COST_LAST)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "options.cost %d is not a ht_cost",
                       (int)o->cost);
    if (!isfinite(o->voxel_mm) || !(o->voxel_mm > 0))
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.voxel_mm %g must be finite and positive", o->voxel_mm);
    if (!isfinite(o->margin_mm) || o->margin_mm < 0)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.margin_mm %g must be finite and >= 0", o->margin_mm);
    if (o->max_voxels == 0)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "options.max_voxels must be > 0");
    if (!isfinite(o->depth_min_mm) || !isfinite(o->depth_max_mm) || o->depth_min_mm < 0 ||
        (o->depth_max_mm > 0 && o->depth_max_mm < o->depth_min_mm))
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options depth range [%g, %g] mm is not a range", o->depth_min_mm,
                       o->depth_max_mm);
    if (o->max_batch < 1 || o->max_batch > 1024)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.max_batch %d is not within 1..1024", o->max_batch);
    if (!isfinite(o->segment_margin_mm) || !isfinite(o->roi_margin_mm) || o->roi_margin_mm < 0)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.segment_margin_mm %g / roi_margin_mm %g must be finite, "
                       "roi_margin_mm >= 0", o->segment_margin_mm, o->roi_margin_mm);
    if (o->alternations < 1 || o->alternations > 100)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.alternations %d is not within 1..100", o->alternations);
    if (!isfinite(o->palm_step_mm) || !(o->palm_step_mm > 0) || !isfinite(o->palm_step_rad) ||
        !(o->palm_step_rad > 0) || !isfinite(o->finger_step_rad) || !(o->finger_step_rad > 0))
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options simplex steps (palm_step_mm %g, palm_step_rad %g, "
                       "finger_step_rad %g) must be finite and positive",
                       o->palm_step_mm, o->palm_step_rad, o->finger_step_rad);
    if (!isfinite(o->size_tol) || !(o->size_tol > 0) || o->size_tol >= 1)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.size_tol %g is not within (0, 1)", o->size_tol);
    if (!isfinite(o->size_tol_max) || !(o->size_tol_max > 0) || o->size_tol_max >= 1)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.size_tol_max %g is not within (0, 1)", o->size_tol_max);
    if (o->score_pixels < 0 || o->score_pixels > 10000000)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.score_pixels %d is not within 0..10000000", o->score_pixels);
    if (!isfinite(o->contraction) || !(o->contraction > 0) || o->contraction >= 1)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.contraction %g is not within (0, 1)", o->contraction);
    if (o->reuse_points != 0 && o->reuse_points != 1)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "options.reuse_points %d is not 0 or 1",
                       o->reuse_points);
    if (!isfinite(o->palm_step_motion) || o->palm_step_motion < 0)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.palm_step_motion %g is not a finite number >= 0",
                       o->palm_step_motion);
    if (o->search_threads != 1 && o->search_threads != 2)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "options.search_threads %d is not 1 or 2",
                       o->search_threads);
    if (o->max_evals_palm < 7 || o->max_evals_fingers < 21)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.max_evals_palm %d / max_evals_fingers %d must be at least "
                       "7 / 21 (one start simplex)", o->max_evals_palm, o->max_evals_fingers);
    if (!isfinite(o->alternation_tol) || o->alternation_tol < 0 || o->alternation_tol >= 1)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.alternation_tol %g is not within [0, 1)", o->alternation_tol);
    if (!isfinite(o->step_shrink) || !(o->step_shrink > 0) || o->step_shrink > 1)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.step_shrink %g is not within (0, 1]", o->step_shrink);
    if (o->restarts < 0 || o->restarts > 100)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.restarts %d is not within 0..100", o->restarts);
    if (!isfinite(o->fd_weight) || o->fd_weight < 0 || !isfinite(o->fd_tau_mm) ||
        !(o->fd_tau_mm > 0))
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.fd_weight %g must be finite and >= 0, options.fd_tau_mm %g "
                       "finite and > 0", o->fd_weight, o->fd_tau_mm);
    if (!isfinite(o->coverage_mm) || !(o->coverage_mm > 0) || !isfinite(o->reinit_below) ||
        o->reinit_below < 0 || o->reinit_below > 1)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.coverage_mm %g must be finite and > 0, options.reinit_below "
                       "%g within [0, 1]", o->coverage_mm, o->reinit_below);
    if (o->renderer != HT_RENDERER_OSMESA && o->renderer != HT_RENDERER_OPENCL &&
        o->renderer != HT_RENDERER_AUTO && o->renderer != HT_RENDERER_EGL)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "options.renderer %d is not a renderer",
                       (int)o->renderer);
    if (o->segment_frame != 0 && o->segment_frame != 1)
        return ht_fail(err, len, HT_ERR_INVALID_ARG, "options.segment_frame %d is not 0 or 1",
                       o->segment_frame);
    if (o->opencl_device && strlen(o->opencl_device) >= 256)
        return ht_fail(err, len, HT_ERR_INVALID_ARG,
                       "options.opencl_device is longer than 255 characters");
    return HT_OK;
}

static ht_status set_error(ht_tracker *t, ht_status s, const char *fmt, ...) HT_PRINTF(3, 4);
static ht_status set_error(ht_tracker *t, ht_status s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    ht_vfail(t->err, sizeof t->err, s, fmt, ap);
    va_end(ap);
    return s;
}

ht_status ht_tracker_create(const ht_camera *cam, const ht_hand_shape *shape,
                            const ht_options *opt, ht_tracker **out)
{
    char err[1024] = "";
    ht_status s;
    if (!out)
        return HT_ERR_INVALID_ARG;
    *out = NULL;
    if ((s = ht_camera_check(cam, err, sizeof err)) != HT_OK)
        return s;
    ht_tracker *t = calloc(1, sizeof *t);
    if (!t)
        return HT_ERR_NO_MEMORY;
    t->cam = *cam;
    if (shape)
        t->shape = *shape;
    else
        ht_hand_shape_default(&t->shape);
    if (opt)
        t->opt = *opt;
    else
        ht_options_default(&t->opt);
    if ((s = ht_hand_shape_check(&t->shape, err, sizeof err)) != HT_OK ||
        (s = ht_options_check(&t->opt, err, sizeof err)) != HT_OK) {
        free(t);
        return s;
    }
    if (t->opt.opencl_device)
        snprintf(t->device_sel, sizeof t->device_sel, "%s", t->opt.opencl_device);
    t->opt.opencl_device = t->device_sel;
    *out = t;
    return HT_OK;
}

static void lane_destroy(tk_lane *l)
{
    if (!l)
        return;
    rd_destroy(l->rd);
    if (l->cl.queue)
        clReleaseCommandQueue(l->cl.queue);
    free(l->sums.sums);
    free(l->sums.counts);
    free(l->sums.data_sums);
    free(l->geoms);
    free(l->batch_poses);
    free(l->mds_work);
    free(l);
}

void ht_tracker_destroy(ht_tracker *t)
{
    if (!t)
        return;
    lane_destroy(t->lane); /* its renderer and queue are in t->cl's context */
    rd_destroy(t->rd); /* it may borrow t->cl */
    cost_destroy(t->cost);
    vol_destroy(t->vol);
    clx_destroy(t->cl);
    ht_aligned_free(t->tiles);
    free(t->mask);
    free(t->hand);
    free(t->points);
    free(t->geoms);
    free(t->batch_poses);
    free(t->mds_work);
    free(t);
}

ht_status tk_fail(ht_tracker *t, ht_status s, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    ht_vfail(t->err, sizeof t->err, s, fmt, ap);
    va_end(ap);
    return s;
}

ht_status ht_tracker_get_shape(const ht_tracker *t, ht_hand_shape *shape)
{
    if (!t || !shape)
        return HT_ERR_INVALID_ARG;
    *shape = t->shape;
    return HT_OK;
}

ht_status ht_tracker_set_shape(ht_tracker *t, const ht_hand_shape *shape)
{
    if (!t)
        return HT_ERR_INVALID_ARG;
    ht_status s = ht_hand_shape_check(shape, t->err, sizeof t->err);
    if (s != HT_OK)
        return s;
    t->shape = *shape;
    t->history = 0;
    return HT_OK;
}

const char *ht_tracker_last_error(const ht_tracker *t)
{
    return t ? t->err : "tracker is NULL";
}

/* Opens the compute backend on first need: OpenCL as the options say, or the
 * plain-C fallback (automatic under HT_BACKEND_AUTO, with the reason kept in
 * the device text). */
static ht_status ensure_compute(ht_tracker *t)
{
    char err[2048] = "";
    ht_status s;
    if (t->compute_ready)
        return HT_OK;
    if (t->opt.backend != HT_BACKEND_C) {
        s = clx_create(t->device_sel, &t->cl, err, sizeof err);
        if (s == HT_OK)
            s = vol_create(t->cl, &t->vol, err, sizeof err);
        if (s == HT_OK)
            s = cost_create(t->cl, (size_t)t->opt.max_batch, (size_t)FB_SIDE * FB_SIDE,
                            &t->cost, err, sizeof err);
        if (s == HT_OK) {
            snprintf(t->device_text, sizeof t->device_text, "OpenCL: %s / %s",
                     t->cl->platform_name, t->cl->device_name);
            t->compute_ready = 1;
            return HT_OK;
        }
        cost_destroy(t->cost);
        vol_destroy(t->vol);
        clx_destroy(t->cl);
        t->cost = NULL;
        t->vol = NULL;
        t->cl = NULL;
        if (t->opt.backend == HT_BACKEND_OPENCL)
            return set_error(t, s, "%s", err);
        snprintf(t->device_text, sizeof t->device_text, "C (no OpenCL: %.560s)", err);
    } else {
        snprintf(t->device_text, sizeof t->device_text, "C (backend chosen by options)");
    }
    if ((s = vol_create(NULL, &t->vol, err, sizeof err)) != HT_OK ||
        (s = cost_create(NULL, (size_t)t->opt.max_batch, (size_t)FB_SIDE * FB_SIDE, &t->cost,
                         err, sizeof err)) != HT_OK) {
        vol_destroy(t->vol);
        t->vol = NULL;
        return set_error(t, s, "%s", err);
    }
    t->compute_ready = 1;
    return HT_OK;
}

const char *ht_tracker_device(ht_tracker *t)
{
    if (!t)
        return "tracker is NULL";
    if (ensure_compute(t) != HT_OK)
        return t->err;
    return t->device_text;
}

static const char *renderer_backend(ht_renderer r)
{
    switch (r) {
    case HT_RENDERER_OSMESA: return "osmesa";
    case HT_RENDERER_EGL: return "egl";
    case HT_RENDERER_OPENCL: return "opencl";
    default: return rd_default_gl_backend(); /* AUTO's fallback */
    }
}

int ht_renderer_built(ht_renderer r)
{
    if (r != HT_RENDERER_OSMESA && r != HT_RENDERER_OPENCL && r != HT_RENDERER_AUTO &&
        r != HT_RENDERER_EGL)
        return 0;
    return rd_backend_built(renderer_backend(r));
}

/* The renderer is made on first need, so that its errors reach last_error.
 * HT_RENDERER_AUTO: the OpenCL ray caster on the compute backend's device
 * when that is OpenCL, else (or when the ray caster does not open there)
 * OSMesa, else (built without OSMesa) EGL. */
static ht_status ensure_renderer(ht_tracker *t)
{
    if (t->rd)
        return HT_OK;
    if (t->opt.renderer == HT_RENDERER_AUTO) {
        ht_status s = ensure_compute(t);
        if (s != HT_OK)
            return s;
        if (!t->cl) {
            snprintf(t->renderer_note, sizeof t->renderer_note,
                     "the OpenCL ray caster needs an OpenCL compute backend, and it is %s",
                     t->device_text);
        } else if (rd_create_in("opencl", t->cl, FB_SIDE, FB_SIDE, &t->rd, t->err,
                                sizeof t->err) == HT_OK) {
            t->renderer_note[0] = '\0';
            return HT_OK;
        } else {
            snprintf(t->renderer_note, sizeof t->renderer_note,
                     "the OpenCL ray caster did not open: %.900s", t->err);
        }
        t->err[0] = '\0';
    }
    if (t->opt.renderer == HT_RENDERER_OPENCL) {
        /* in the compute backend's context when it has one, so that the ray
         * caster can score against its volume */
        ht_status s = ensure_compute(t);
        if (s != HT_OK)
            return s;
        if (t->cl)
            return rd_create_in("opencl", t->cl, FB_SIDE, FB_SIDE, &t->rd, t->err,
                                sizeof t->err);
    }
    return rd_create_on(renderer_backend(t->opt.renderer), t->device_sel, FB_SIDE, FB_SIDE,
                        &t->rd, t->err, sizeof t->err);
}

const char *ht_tracker_renderer(ht_tracker *t)
{
    if (!t || ensure_renderer(t) != HT_OK)
        return NULL;
    return rd_backend_name(t->rd);
}

const char *ht_tracker_renderer_note(ht_tracker *t)
{
    if (!t)
        return "tracker is NULL";
    if (ensure_renderer(t) != HT_OK)
        return t->err;
    return t->renderer_note;
}

static ht_status reserve_tiles(ht_tracker *t, size_t floats)
{
    if (floats <= t->tiles_cap)
        return HT_OK;
    float *p = ht_aligned_alloc(128, floats * sizeof(float));
    if (!p)
        return set_error(t, HT_ERR_NO_MEMORY, "cannot allocate %zu floats of depth tiles",
                         floats);
    ht_aligned_free(t->tiles);
    t->tiles = p;
    t->tiles_cap = floats;
    return HT_OK;
}

/* The most of n tiles of roi size that the framebuffer holds, at least 1
 * (rd_layout_for() then says why not even one fits). */
static size_t tiles_that_fit(const rd_renderer *rd, const rd_roi *roi, size_t n)
{
    const size_t fit = rd_max_tiles(rd, roi);
    return fit >= n ? n : fit > 0 ? fit : 1;
}

ht_status ht_render_depth(ht_tracker *t, const ht_pose *poses, size_t count,
                          uint16_t *depth_mm)
{
    if (!t)
        return HT_ERR_INVALID_ARG;
    if (!poses || !depth_mm)
        return set_error(t, HT_ERR_INVALID_ARG, "ht_render_depth: %s is NULL",
                         poses ? "depth_mm" : "poses");
    if (count == 0)
        return set_error(t, HT_ERR_INVALID_ARG, "ht_render_depth: count is 0");

    const int w = t->cam.width, h = t->cam.height;
    rd_layout lay;
    ht_status s;
    if ((s = ensure_renderer(t)) != HT_OK)
        return s;
    /* The image in blocks that the framebuffer holds (one block, the whole
     * image, for cameras up to its size): each block is an ROI with the
     * camera's own intrinsics, so the blocks' pixels are the image's. */
    int fb_w = 0, fb_h = 0;
    rd_framebuffer_size(t->rd, &fb_w, &fb_h);
    const rd_roi full = {0, 0, w < fb_w ? w : fb_w, h < fb_h ? h : fb_h};
    /* The largest batch of full blocks that the framebuffer holds. */
    size_t per_pass = count < (size_t)t->opt.max_batch ? count : (size_t)t->opt.max_batch;
    per_pass = tiles_that_fit(t->rd, &full, per_pass);
    if ((s = rd_layout_for(t->rd, &full, per_pass, &lay, t->err, sizeof t->err)) != HT_OK)
        return s;
    hm_geometry *geoms = malloc(per_pass * sizeof *geoms);
    if (!geoms)
        return set_error(t, HT_ERR_NO_MEMORY, "cannot allocate %zu geometries", per_pass);
    /* an edge block's grid may differ from a full block's: room for the
     * whole framebuffer then */
    const size_t need = w > fb_w || h > fb_h ? (size_t)fb_w * (size_t)fb_h : lay.floats;
    if ((s = reserve_tiles(t, need)) != HT_OK)
        goto done;

    for (size_t first = 0; first < count; first += per_pass) {
        size_t n = count - first < per_pass ? count - first : per_pass;
        for (size_t k = 0; k < n; k++) {
            s = hm_geometry_of(&t->shape, &poses[first + k], &geoms[k]);
            if (s != HT_OK) {
                set_error(t, s, "ht_render_depth: pose %zu is not finite", first + k);
                goto done;
            }
        }
        for (int v0 = 0; v0 < h; v0 += full.h)
            for (int u0 = 0; u0 < w; u0 += full.w) {
                const rd_roi roi = {u0, v0, w - u0 < full.w ? w - u0 : full.w,
                                    h - v0 < full.h ? h - v0 : full.h};
                if ((s = rd_layout_for(t->rd, &roi, n, &lay, t->err, sizeof t->err)) != HT_OK ||
                    (s = rd_render(t->rd, &t->cam, &roi, geoms, n, t->tiles, t->err,
                                   sizeof t->err)) != HT_OK)
                    goto done;
                for (size_t k = 0; k < n; k++) {
                    const int col = (int)(k % (size_t)lay.cols), row = (int)(k / (size_t)lay.cols);
                    uint16_t *dst = depth_mm + (first + k) * (size_t)w * (size_t)h;
                    for (int y = 0; y < roi.h; y++) {
                        const float *src = t->tiles + ((size_t)row * roi.h + y) * lay.pitch +
                                           (size_t)col * roi.w;
                        uint16_t *drow = dst + (size_t)(v0 + y) * (size_t)w + (size_t)u0;
                        for (int x = 0; x < roi.w; x++) {
                            float z = src[x];
                            /* Round to the nearest mm; a visible surface
                             * never becomes "no data" (0) and depth
                             * saturates at 65535. */
                            drow[x] = z <= 0.0f       ? 0
                                      : z >= 65534.5f ? 65535
                                      : z < 1.0f      ? 1
                                                      : (uint16_t)lrintf(z);
                        }
                    }
                }
            }
    }
    s = HT_OK;
done:
    free(geoms);
    return s;
}

ht_status ht_distance_volume(ht_tracker *t, const float *points_xyz, size_t count,
                             ht_volume_info *info, float *dist_mm, size_t capacity)
{
    ht_status s;
    if (!t)
        return HT_ERR_INVALID_ARG;
    if (!info)
        return set_error(t, HT_ERR_INVALID_ARG, "ht_distance_volume: info is NULL");
    if (!points_xyz && count > 0)
        return set_error(t, HT_ERR_INVALID_ARG, "ht_distance_volume: points_xyz is NULL");
    if ((s = ensure_compute(t)) != HT_OK)
        return s;
    const vol_params p = {t->opt.voxel_mm, t->opt.margin_mm, t->opt.max_voxels};
    vol_grid g;
    if ((s = vol_build(t->vol, points_xyz, count, &p, &g, t->err, sizeof t->err)) != HT_OK)
        return s;
    info->nx = g.nx;
    info->ny = g.ny;
    info->nz = g.nz;
    memcpy(info->origin_mm, g.origin_mm, sizeof info->origin_mm);
    info->voxel_mm = g.voxel_mm;
    if (!dist_mm)
        return HT_OK;
    const size_t need = (size_t)g.nx * g.ny * g.nz;
    if (capacity < need)
        return set_error(t, HT_ERR_SIZE,
                         "ht_distance_volume: dist_mm holds %zu floats, the volume has %zu",
                         capacity, need);
    return vol_read(t->vol, dist_mm, t->err, sizeof t->err);
}

/* ------------------------------------------------------------------------ */
/* ht_track_frame                                                           */
/* ------------------------------------------------------------------------ */

/* Keeps the pixels of depth (camera c's size, at most the tracker's) within
 * the depth range and, when the margin is positive, inside the previous
 * pose's box grown by it; writes the mask image and the observed cloud. */
static size_t segment(ht_tracker *t, const ht_camera *c, const uint16_t *depth,
                      const double lo[3], const double hi[3], double m)
{
    const double dmin = t->opt.depth_min_mm, dmax = t->opt.depth_max_mm;
    size_t n = 0;
    for (int v = 0; v < c->height; v++)
        for (int u = 0; u < c->width; u++) {
            const size_t i = (size_t)v * c->width + u;
            const double z = depth[i];
            t->mask[i] = 0;
            if (z <= 0 || z < dmin || (dmax > 0 && z > dmax))
                continue;
            double q[3];
            pc_back_project(c, u, v, z, q);
            if (m > 0 && (q[0] < lo[0] - m || q[0] > hi[0] + m || q[1] < lo[1] - m ||
                          q[1] > hi[1] + m || z < lo[2] - m || z > hi[2] + m))
                continue;
            t->mask[i] = depth[i];
            t->points[3 * n + 0] = (float)q[0];
            t->points[3 * n + 1] = (float)q[1];
            t->points[3 * n + 2] = (float)z;
            n++;
        }
    return n;
}

/* The image region that candidate poses may cover: the box's corners grown by
 * the margin, projected, clipped to the image. */
static rd_roi roi_of_box(const ht_camera *c, const double lo[3], const double hi[3],
                         double margin)
{
    const double glo[3] = {lo[0] - margin, lo[1] - margin, lo[2] - margin};
    const double ghi[3] = {hi[0] + margin, hi[1] + margin, hi[2] + margin};
    double range[4];
    rd_box_image_range(c, glo, ghi, range);
    const double umin = range[0], umax = range[1], vmin = range[2], vmax = range[3];
    rd_roi r;
    const double u0 = fmax(0.0, floor(umin)), v0 = fmax(0.0, floor(vmin));
    const double u1 = fmin((double)c->width, ceil(umax) + 1), v1 = fmin((double)c->height, ceil(vmax) + 1);
    r.u0 = (int)fmin(u0, c->width - 1);
    r.v0 = (int)fmin(v0, c->height - 1);
    r.w = (int)fmax(1.0, u1 - r.u0);
    r.h = (int)fmax(1.0, v1 - r.v0);
    return r;
}

static ht_status reserve_frame(ht_tracker *t)
{
    const size_t npix = (size_t)t->cam.width * t->cam.height;
    if (!t->mask) {
        t->mask = malloc(npix * sizeof *t->mask);
        t->hand = malloc(npix * sizeof *t->hand);
        t->points = malloc(npix * 3 * sizeof *t->points);
        t->geoms = malloc((size_t)t->opt.max_batch * sizeof *t->geoms);
        t->batch_poses = malloc((size_t)t->opt.max_batch * sizeof *t->batch_poses);
        t->points_cap = npix;
        if (!t->mask || !t->hand || !t->points || !t->geoms || !t->batch_poses)
            return set_error(t, HT_ERR_NO_MEMORY, "cannot allocate the frame buffers");
    }
    if (!t->mds_work) {
        ht_mds_options mo;
        ht_mds_options_default(&mo);
        mo.mode = t->opt.speculative ? HT_MDS_SPECULATIVE : HT_MDS_SEQUENTIAL;
        size_t a = ht_mds_workspace_size(6, &mo), b = ht_mds_workspace_size(20, &mo);
        t->mds_work_size = a > b ? a : b;
        t->mds_work = malloc(t->mds_work_size);
        if (!t->mds_work)
            return set_error(t, HT_ERR_NO_MEMORY, "cannot allocate the optimizer workspace");
    }
    return HT_OK;
}

/* The observation of one frame, as the costs read it, under one cost kind.
 * ht_track_frame() makes one on its stack that borrows the tracker's mask
 * and volume; the calibration keeps several at once (tk_frame_make()), each
 * with its own copies. */
struct tk_frame {
    ht_cost kind;
    ht_camera cam;       /* the tracker's, or a subsampled one (tk_frame_make_coarse()) */
    double lo[3], hi[3]; /* the model box the segmentation grew by its margin */
    uint16_t *own_mask;  /* kept frames: a copy of the segmented depth */
    vol_kept kept;       /* kept frames: a copy of the volume */
    cost_volume cv;
    cost_cloud *cloud;   /* d1, d2 only */
    cost_depth depth;    /* the two-sided cost only */
    cost_observation obs;
};
typedef struct tk_frame frame_obs;

static void frame_obs_release(frame_obs *fo)
{
    cost_cloud_destroy(fo->cloud);
    fo->cloud = NULL;
    cost_depth_release(&fo->depth);
    vol_kept_release(&fo->kept);
    free(fo->own_mask);
    fo->own_mask = NULL;
}

static int cost_reads_volume(ht_cost c)
{
    return c == HT_COST_F_TRILINEAR || c == HT_COST_F_NEAREST || c == HT_COST_FD;
}

/* Segments the frame (depth range, and the box lo..hi grown by margin when
 * margin > 0), then builds what cost `kind` needs: the distance volume for
 * F and FD, the observed depth for FD, the exact index for d1 and d2, the
 * mask for the silhouette. cam: the frame's camera (the tracker's, or one
 * no larger); the poses are rendered with it. keep: copy the mask and the
 * volume, so that the observation outlives the next one. */
static ht_status observe(ht_tracker *t, const ht_camera *cam, ht_cost kind,
                         const uint16_t *depth, const double lo[3], const double hi[3],
                         double margin, int keep, frame_obs *fo, ht_frame_stats *st)
{
    ht_status s;
    const double t0 = ht_now_s();
    memset(fo, 0, sizeof *fo);
    fo->kind = kind;
    fo->cam = *cam;
    for (int i = 0; i < 3; i++) {
        fo->lo[i] = lo[i];
        fo->hi[i] = hi[i];
    }
    const size_t na = segment(t, cam, depth, lo, hi, margin);
    st->observed_points = na;
    const double t1 = ht_now_s();
    st->time_segment_s = t1 - t0;
    if (na == 0) {
        if (margin > 0)
            return set_error(t, HT_ERR_NO_HAND,
                             "no observed pixel within %g..%g mm and %g mm of the previous pose",
                             t->opt.depth_min_mm, t->opt.depth_max_mm, margin);
        return set_error(t, HT_ERR_NO_HAND, "no observed pixel within %g..%g mm",
                         t->opt.depth_min_mm, t->opt.depth_max_mm);
    }
    const uint16_t *mask = t->mask;
    if (keep) {
        const size_t npix = (size_t)cam->width * cam->height;
        if (!(fo->own_mask = malloc(npix * sizeof *fo->own_mask)))
            return set_error(t, HT_ERR_NO_MEMORY, "cannot allocate a frame's mask");
        memcpy(fo->own_mask, t->mask, npix * sizeof *fo->own_mask);
        mask = fo->own_mask;
    }
    fo->obs.mask_depth_mm = mask;
    if (cost_reads_volume(kind)) {
        const vol_params vp = {t->opt.voxel_mm, t->opt.margin_mm, t->opt.max_voxels};
        vol_grid grid;
        /* waited for, so that the EDT's time is the volume's in the stats
         * and not the first cost launch's, which would wait for it */
        if ((s = vol_build(t->vol, t->points, na, &vp, &grid, t->err, sizeof t->err)) != HT_OK ||
            (s = vol_finish(t->vol, t->err, sizeof t->err)) != HT_OK)
            goto fail;
        if (keep) {
            if ((s = vol_keep_last(t->vol, &fo->kept, t->err, sizeof t->err)) != HT_OK)
                goto fail;
            fo->cv = (cost_volume){fo->kept.grid, fo->kept.device, fo->kept.host};
        } else {
            cost_volume_from(t->vol, &fo->cv);
        }
        fo->obs.volume = &fo->cv;
        if (kind == HT_COST_FD) {
            /* the segmented depth goes to the device once per frame */
            if ((s = cost_depth_make(t->cost, cam, mask, &fo->depth, t->err,
                                     sizeof t->err)) != HT_OK)
                goto fail;
            fo->obs.depth = &fo->depth;
        }
    } else if (kind == HT_COST_SILHOUETTE) {
        /* its count, and its device copy for a renderer that scores */
        if ((s = cost_depth_make(t->cost, cam, mask, &fo->depth, t->err, sizeof t->err)) !=
            HT_OK)
            goto fail;
        fo->obs.depth = &fo->depth;
    } else {
        if ((s = cost_cloud_create(t->points, na, &fo->cloud, t->err, sizeof t->err)) != HT_OK)
            goto fail;
        fo->obs.cloud = fo->cloud;
    }
    st->time_volume_s = ht_now_s() - t1;
    return HT_OK;
fail:
    frame_obs_release(fo);
    return s;
}

/* Frame full (the tracker's camera) on every step-th pixel in both
 * directions, into *f: its own mask and observed depth, full's volume and
 * cloud borrowed. Release it with frame_obs_release() before full. */
static ht_status coarse_frame(ht_tracker *t, const frame_obs *full, int step, frame_obs *f)
{
    memset(f, 0, sizeof *f);
    /* pixel (u, v) of the coarse camera is pixel (step u, step v) of the
     * tracker's: its centre projects to u = fx / step X / Z + cx / step */
    ht_camera c = t->cam;
    c.width = (t->cam.width + step - 1) / step;
    c.height = (t->cam.height + step - 1) / step;
    c.fx /= step;
    c.fy /= step;
    c.cx /= step;
    c.cy /= step;
    uint16_t *sub = malloc((size_t)c.width * c.height * sizeof *sub);
    if (!sub)
        return set_error(t, HT_ERR_NO_MEMORY, "cannot allocate a coarse frame");
    const uint16_t *mask = full->obs.mask_depth_mm;
    for (int v = 0; v < c.height; v++)
        for (int u = 0; u < c.width; u++)
            sub[(size_t)v * c.width + u] =
                mask[(size_t)(step * v) * t->cam.width + (size_t)(step * u)];
    f->kind = full->kind;
    f->cam = c;
    memcpy(f->lo, full->lo, sizeof f->lo);
    memcpy(f->hi, full->hi, sizeof f->hi);
    f->own_mask = sub;
    f->cv = full->cv;
    f->obs = full->obs;
    f->obs.volume = full->obs.volume ? &f->cv : NULL;
    f->obs.mask_depth_mm = sub;
    /* FD's and the silhouette's observed depth, at the coarse camera */
    if (full->obs.depth) {
        ht_status s = cost_depth_make(t->cost, &c, sub, &f->depth, t->err, sizeof t->err);
        if (s != HT_OK) {
            frame_obs_release(f);
            return s;
        }
        f->obs.depth = &f->depth;
    }
    return HT_OK;
}

int tk_pixel_step(size_t hand_pixels, int score_pixels)
{
    if (score_pixels <= 0)
        return 1;
    int s = 1;
    while (s < TK_MAX_PIXEL_STEP &&
           hand_pixels / (size_t)((s + 1) * (s + 1)) >= (size_t)score_pixels)
        s++;
    return s;
}

/* Everything a frame needs, made on first use: renderer, compute backend,
 * scratch buffers. */
static ht_status ensure_frame(ht_tracker *t)
{
    ht_status s;
    if ((s = ensure_renderer(t)) != HT_OK || (s = ensure_compute(t)) != HT_OK ||
        (s = reserve_frame(t)) != HT_OK)
        return s;
    if (cost_set_data_term(t->cost, t->opt.fd_weight, t->opt.fd_tau_mm) != HT_OK)
        return set_error(t, HT_ERR_INVALID_ARG, "bad two-sided cost weight or tau");
    return HT_OK;
}

/* What the Torczon callback needs: the pose it varies, which parameters, the
 * frame's observation and where to put the time it spends. */
typedef struct eval_ctx {
    ht_tracker *t;
    ht_pose base;          /* the fixed parameters */
    int first;             /* varied parameters: first .. first + n - 1 */
    const frame_obs *fo;
    rd_roi roi;            /* the silhouette cost's region (see score_chunk) */
    size_t max_tiles;      /* the most tiles per render: max_batch, the cost stage's */
    ht_frame_stats *st;
    double time_in_callback_s;
    ht_status status;      /* first error inside the callback */
    tk_lane *lane;         /* the second search lane's, or NULL: the tracker's own */
    double contraction;    /* Torczon's contraction factor of the steps */
    double palm_scale;     /* the palm steps' start, times the options' (palm_scale_of()) */
} eval_ctx;

/* The callback's context for one frame's observation: the silhouette's
 * region of interest is the box lo..hi grown by margin, projected. */
static void eval_init(eval_ctx *e, ht_tracker *t, const frame_obs *fo, ht_frame_stats *st,
                      const double lo[3], const double hi[3], double margin)
{
    memset(e, 0, sizeof *e);
    e->t = t;
    e->fo = fo;
    e->st = st;
    e->roi = roi_of_box(&fo->cam, lo, hi, margin);
    e->max_tiles = (size_t)t->opt.max_batch;
    if (e->max_tiles > cost_max_batch(t->cost))
        e->max_tiles = cost_max_batch(t->cost);
    ht_mds_options mo;
    ht_mds_options_default(&mo);
    /* 0.5, the optimizer's default, for the start pose's search and the
     * calibration's refits; ht_track_frame() gives its own frame's steps
     * options.contraction */
    e->contraction = mo.theta;
    e->palm_scale = 1;
}

/* Renders the first *m geometries (at most e->max_tiles) as one tiled batch
 * and scores them into f; *m is lowered when the framebuffer holds fewer
 * tiles of the batch's region. t0 is when the caller started making the
 * geometries (their time counts as the render's). */
static ht_status score_chunk(eval_ctx *e, const hm_geometry *geoms, size_t *m, double *f,
                             double t0)
{
    ht_tracker *t = e->t;
    /* F, FD, d1 and d2 read only the model's pixels: render just the region
     * that holds every pixel of these poses (FD counts the observed pixels
     * outside it exactly). The silhouette cost also counts the
     * observation's pixels, so it keeps the frame's region. */
    rd_roi roi = e->roi;
    if (e->fo->kind != HT_COST_SILHOUETTE)
        rd_roi_covering(&e->fo->cam, geoms, *m, &roi);
    /* the region still covers the first m */
    *m = tiles_that_fit(e->lane ? e->lane->rd : t->rd, &roi, *m);
    const double tr = ht_now_s();
    double render_s = 0;
    ht_status s;
    if (e->lane) {
        s = cost_score_poses(t->cost, &e->lane->cl, e->lane->rd, e->fo->kind, &e->fo->obs,
                             &e->fo->cam, &roi, geoms, *m, &e->lane->sums, f, e->lane->err,
                             sizeof e->lane->err);
        render_s = ht_now_s() - tr;
    } else {
        s = cost_eval_poses(t->cost, t->rd, e->fo->kind, &e->fo->obs, &e->fo->cam, &roi, geoms,
                            *m, f, &render_s, NULL, t->err, sizeof t->err);
    }
    if (s != HT_OK)
        return s;
    const double te = ht_now_s();
    e->st->time_render_s += tr - t0 + render_s;
    e->st->time_cost_s += te - tr - render_s;
    e->st->batches++;
    return HT_OK;
}

static int eval_batch(void *user, const double *x, size_t k, size_t n, double *f)
{
    eval_ctx *e = user;
    ht_tracker *t = e->t;
    const double t0 = ht_now_s();
    size_t m = 0;
    ht_pose *poses = e->lane ? e->lane->batch_poses : t->batch_poses;
    hm_geometry *geoms = e->lane ? e->lane->geoms : t->geoms;
    for (size_t first = 0; first < k; first += m) {
        m = k - first < e->max_tiles ? k - first : e->max_tiles;
        const double tr = ht_now_s();
        for (size_t j = 0; j < m; j++) {
            ht_pose *p = &poses[j];
            *p = e->base;
            memcpy(&p->p[e->first], x + (first + j) * n, n * sizeof(double));
            /* a finger step's poses differ in a finger or two: from the
             * batch's first pose or the one before, whichever is nearer */
            size_t near = j;
            if (j > 0) {
                const int a0 = hm_fingers_apart(p, &poses[0]);
                const int a1 = hm_fingers_apart(p, &poses[j - 1]);
                near = a1 >= 0 && (a0 < 0 || a1 <= a0) ? j - 1 : a0 >= 0 ? 0 : j;
            }
            if (near == j)
                hm_geometry_of(&t->shape, p, &geoms[j]);
            else
                hm_geometry_near(&t->shape, p, &poses[near], &geoms[near], &geoms[j]);
        }
        if ((e->status = score_chunk(e, geoms, &m, f + first, tr)) != HT_OK)
            return 1;
    }
    e->time_in_callback_s += ht_now_s() - t0;
    return 0;
}

/* One Torczon step over parameters first .. first + n - 1 of *pose, until
 * the simplex has shrunk to size_tol of its start (or the budget). */
static ht_status minimize_step(ht_tracker *t, eval_ctx *e, ht_pose *pose, int first, int n,
                               const double *steps, double size_tol, int max_evals,
                               const ht_pose *lo, const ht_pose *hi, double *f_out,
                               size_t *evals, size_t *iters)
{
    ht_mds_options mo;
    ht_mds_options_default(&mo);
    mo.mode = t->opt.speculative ? HT_MDS_SPECULATIVE : HT_MDS_SEQUENTIAL;
    mo.size_tol = size_tol;
    mo.theta = e->contraction;
    mo.reuse = t->opt.reuse_points;
    mo.max_evaluations = (size_t)max_evals;
    mo.max_restarts = (size_t)t->opt.restarts;
    double x0[HT_POSE_DOF], xb[HT_POSE_DOF];
    for (int i = 0; i < n; i++) /* start inside the joint limits */
        x0[i] = fmin(fmax(pose->p[first + i], lo->p[first + i]), hi->p[first + i]);
    e->base = *pose;
    e->first = first;
    const ht_mds_problem prob = {(size_t)n, eval_batch, e, &lo->p[first], &hi->p[first]};
    ht_mds_result res;
    char err[512];
    const double t0 = ht_now_s();
    e->time_in_callback_s = 0;
    e->status = HT_OK;
    ht_status s = ht_mds_minimize(&prob, x0, steps, &mo,
                                  e->lane ? e->lane->mds_work : t->mds_work, t->mds_work_size,
                                  xb, &res, err, sizeof err);
    e->st->time_optimizer_s += ht_now_s() - t0 - e->time_in_callback_s;
    if (s == HT_ERR_CALLBACK)
        return e->status;
    if (s != HT_OK && e->lane) {
        snprintf(e->lane->err, sizeof e->lane->err, "optimizer: %s", err);
        return s;
    }
    if (s != HT_OK)
        return set_error(t, s, "optimizer: %s", err);
    memcpy(&pose->p[first], xb, (size_t)n * sizeof(double));
    *f_out = res.f_best;
    *evals += res.evaluations;
    *iters += res.iterations;
    return HT_OK;
}

double tk_round_size_tol(const ht_options *opt, int round)
{
    double tol = opt->size_tol;
    for (int a = 1; a <= round; a++)
        tol = ht_max2(opt->size_tol, ht_min2(tol / opt->step_shrink, opt->size_tol_max));
    return tol;
}

/* The start simplex step of pose parameter k: palm translation (mm), palm
 * rotation or finger angle (rad), from the options. */
static double start_step(const ht_tracker *t, int k)
{
    return k < HT_PALM_RX ? t->opt.palm_step_mm
         : k < HT_THUMB_CMC_FLEX ? t->opt.palm_step_rad : t->opt.finger_step_rad;
}

/* The scale of a frame's palm steps' start (options.palm_step_motion):
 * palm_step_motion times the largest of the palm's last frame-to-frame
 * changes, each in its start step, within [TK_PALM_SCALE_MIN, 1]; 1 when
 * the frame does not go on from the last two (from_last 0), or the option
 * is 0. */
#define TK_PALM_SCALE_MIN 0.25
static double palm_scale_of(const ht_tracker *t, int from_last)
{
    if (!(t->opt.palm_step_motion > 0) || !from_last)
        return 1;
    double m = 0;
    for (int i = 0; i < 6; i++)
        m = ht_max2(m, fabs(t->last_out.p[HT_PALM_TX + i] - t->prev_out.p[HT_PALM_TX + i]) /
                           start_step(t, HT_PALM_TX + i));
    return ht_min2(ht_max2(t->opt.palm_step_motion * m, TK_PALM_SCALE_MIN), 1.0);
}

/* The second search lane, made once when options.search_threads is 2, the
 * first round runs both orders and the renderer is the ray caster scoring
 * in the tracker's OpenCL context; NULL otherwise, or when it cannot be
 * made (the first round then runs its orders one after the other, as it
 * does for a cost the ray caster does not score: d1, d2, or F without a
 * device volume). */
static tk_lane *ensure_lane(ht_tracker *t)
{
    if (t->lane_tried)
        return t->lane;
    t->lane_tried = 1;
    /* the caller has checked that the ray caster scores the frame's cost
     * (cost_scores_in_renderer()), so t->cl is there */
    if (t->opt.search_threads < 2 || !t->opt.both_orders || !t->cl)
        return NULL;
    tk_lane *l = calloc(1, sizeof *l);
    if (!l)
        return NULL;
    const size_t mb = (size_t)t->opt.max_batch;
    l->sums.sums = malloc(mb * sizeof *l->sums.sums);
    l->sums.counts = malloc(mb * sizeof *l->sums.counts);
    l->sums.data_sums = malloc(mb * sizeof *l->sums.data_sums);
    l->geoms = malloc(mb * sizeof *l->geoms);
    l->batch_poses = malloc(mb * sizeof *l->batch_poses);
    l->mds_work = malloc(t->mds_work_size);
    cl_int rc = CL_SUCCESS;
    l->cl = *t->cl;
    l->cl.queue = clCreateCommandQueue(t->cl->context, t->cl->device, 0, &rc);
    if (rc != CL_SUCCESS)
        l->cl.queue = NULL;
    if (!l->sums.sums || !l->sums.counts || !l->sums.data_sums || !l->geoms ||
        !l->batch_poses || !l->mds_work || !l->cl.queue ||
        rd_create_in("opencl", &l->cl, FB_SIDE, FB_SIDE, &l->rd, l->err, sizeof l->err) !=
            HT_OK) {
        lane_destroy(l);
        return NULL;
    }
    t->lane = l;
    return l;
}

int tk_search_lanes(const ht_tracker *t)
{
    return t && t->lane ? 2 : 1;
}

/* The first round's other order (finger step, then palm step), for a
 * thread of its own. */
typedef struct other_order {
    ht_tracker *t;
    eval_ctx e;
    ht_frame_stats st;
    ht_pose pose;
    const double *palm_steps, *finger_steps;
    double size_tol, palm_tol, f;
    const ht_pose *lo, *hi;
    ht_status s;
} other_order;

static ht_status run_other_order(other_order *o)
{
    ht_tracker *t = o->t;
    ht_status s;
    o->f = HUGE_VAL;
    if ((s = minimize_step(t, &o->e, &o->pose, HT_THUMB_CMC_FLEX, 20, o->finger_steps,
                           o->size_tol, t->opt.max_evals_fingers, o->lo, o->hi, &o->f,
                           &o->st.evaluations_fingers, &o->st.iterations_fingers)) != HT_OK)
        return s;
    return minimize_step(t, &o->e, &o->pose, HT_PALM_TX, 6, o->palm_steps, o->palm_tol,
                         t->opt.max_evals_palm, o->lo, o->hi, &o->f, &o->st.evaluations_palm,
                         &o->st.iterations_palm);
}

static void *other_order_thread(void *arg)
{
    other_order *o = arg;
    o->s = run_other_order(o);
    return NULL;
}

/* Steps 3-4 of a frame: the palm step and the finger step, alternated, from
 * *cur (the start pose, inside the joint limits or clamped there) against
 * the observation of e. *cur receives the pose, *f_out its cost. With a
 * second search lane (ensure_lane()), the first round's other order runs
 * on its own thread beside this one: the same two searches as one after
 * the other, so the same poses bit for bit; its evaluations, iterations
 * and batches count in e's stats, its times do not (they overlap this
 * thread's). */
static ht_status fit_pose(ht_tracker *t, eval_ctx *e, ht_pose *cur, double *f_out)
{
    ht_status s;
    ht_frame_stats *st = e->st;
    ht_pose lim_lo, lim_hi;
    ht_pose_limits(&lim_lo, &lim_hi);
    double palm_steps[6], finger_steps[20], f = HUGE_VAL;
    for (int i = 0; i < 6; i++)
        palm_steps[i] = start_step(t, HT_PALM_TX + i) * e->palm_scale;
    for (int i = 0; i < 20; i++)
        finger_steps[i] = start_step(t, HT_THUMB_CMC_FLEX + i);
    const double tol = t->opt.alternation_tol, shrink = t->opt.step_shrink;
    double f_round = HUGE_VAL;
    for (int a = 0; a < t->opt.alternations; a++) {
        /* later rounds stop where the first did (tk_round_size_tol()) */
        const double size_tol = tk_round_size_tol(&t->opt, a);
        /* a palm step from a scaled start stops at the same simplex size,
         * after one contraction at least (half its start) */
        const double palm_tol = e->palm_scale < 1
            ? ht_min2(size_tol / e->palm_scale, ht_max2(size_tol, 0.5)) : size_tol;
        /* The first round also tries the other order from the same start and
         * keeps the better: with the fingers fixed at the previous frame's
         * angles, the palm step drifts to explain moving fingers; with the
         * palm fixed, the finger step bends to explain a moving palm. */
        const int other = a == 0 && t->opt.both_orders;
        other_order oo;
        memset(&oo, 0, sizeof oo);
        oo.t = t;
        oo.e = *e;
        oo.e.st = &oo.st;
        oo.pose = *cur;
        oo.palm_steps = palm_steps;
        oo.finger_steps = finger_steps;
        oo.size_tol = size_tol;
        oo.palm_tol = palm_tol;
        oo.lo = &lim_lo;
        oo.hi = &lim_hi;
        pthread_t thread;
        int threaded = 0;
        /* the lane's queue reads what this one wrote (the volume, the
         * observed depth): all of it done first */
        if (other && cost_scores_in_renderer(t->cost, t->rd, e->fo->kind, &e->fo->obs) &&
            (oo.e.lane = ensure_lane(t)) != NULL && clFinish(t->cl->queue) == CL_SUCCESS)
            threaded = pthread_create(&thread, NULL, other_order_thread, &oo) == 0;
        /* palm step, then finger step */
        if ((s = minimize_step(t, e, cur, HT_PALM_TX, 6, palm_steps, palm_tol,
                               t->opt.max_evals_palm, &lim_lo, &lim_hi, &f,
                               &st->evaluations_palm, &st->iterations_palm)) == HT_OK)
            s = minimize_step(t, e, cur, HT_THUMB_CMC_FLEX, 20, finger_steps, size_tol,
                              t->opt.max_evals_fingers, &lim_lo, &lim_hi, &f,
                              &st->evaluations_fingers, &st->iterations_fingers);
        if (threaded)
            pthread_join(thread, NULL);
        else if (other && s == HT_OK) {
            oo.e.lane = NULL;
            oo.s = run_other_order(&oo);
        }
        if (s != HT_OK)
            return s;
        if (other) {
            st->evaluations_palm += oo.st.evaluations_palm;
            st->evaluations_fingers += oo.st.evaluations_fingers;
            st->iterations_palm += oo.st.iterations_palm;
            st->iterations_fingers += oo.st.iterations_fingers;
            st->batches += oo.st.batches;
            if (!threaded) { /* one after the other: its times are this thread's */
                st->time_render_s += oo.st.time_render_s;
                st->time_cost_s += oo.st.time_cost_s;
                st->time_optimizer_s += oo.st.time_optimizer_s;
            }
            if (oo.s != HT_OK) {
                if (threaded)
                    set_error(t, oo.s, "%s", oo.e.lane->err);
                return oo.s;
            }
            if (oo.f < f) {
                *cur = oo.pose;
                f = oo.f;
            }
        }
        /* another round only while the last one still paid */
        if (a > 0 && f > (1 - tol) * f_round)
            break;
        f_round = f;
        for (int i = 0; i < 6; i++)
            palm_steps[i] *= shrink;
        for (int i = 0; i < 20; i++)
            finger_steps[i] *= shrink;
    }
    *f_out = f;
    return HT_OK;
}

static ht_status check_pose(ht_tracker *t, const char *fn, const ht_pose *pose)
{
    for (int i = 0; i < HT_POSE_DOF; i++)
        if (!isfinite(pose->p[i]))
            return set_error(t, HT_ERR_INVALID_ARG, "%s: pose parameter %s is not finite", fn,
                             ht_pose_param_name(i));
    return HT_OK;
}

/* The model's box at a pose (the segmentation's and the silhouette's). */
static ht_status pose_box(ht_tracker *t, const char *fn, const ht_pose *pose, double lo[3],
                          double hi[3])
{
    hm_geometry g;
    ht_status s = hm_geometry_of(&t->shape, pose, &g);
    if (s != HT_OK)
        return set_error(t, s, "%s: the pose has no geometry", fn);
    hm_geometry_bounds(&g, lo, hi);
    return HT_OK;
}

/* The pose's coverage of the segmented frame mask (camera size), pixel by
 * pixel (see ht_frame_stats): the model rendered once over the region that
 * covers it. */
static ht_status coverage_of(ht_tracker *t, const ht_pose *pose, const uint16_t *mask,
                             double *cov_data, double *cov_model)
{
    hm_geometry g;
    rd_roi roi;
    rd_layout lay;
    float *tiles = NULL;
    ht_status s;
    *cov_data = *cov_model = 0;
    if ((s = hm_geometry_of(&t->shape, pose, &g)) != HT_OK)
        return set_error(t, s, "ht_track_frame: the pose has no geometry");
    rd_roi_covering(&t->cam, &g, 1, &roi);
    if ((s = cost_tiles_acquire(t->cost, &tiles, t->err, sizeof t->err)) != HT_OK ||
        (s = rd_layout_for(t->rd, &roi, 1, &lay, t->err, sizeof t->err)) != HT_OK ||
        (s = rd_render(t->rd, &t->cam, &roi, &g, 1, tiles, t->err, sizeof t->err)) != HT_OK)
        return s;
    const double mm = t->opt.coverage_mm;
    size_t observed = 0, model = 0, both = 0;
    const size_t npix = (size_t)t->cam.width * t->cam.height;
    for (size_t i = 0; i < npix; i++)
        observed += mask[i] > 0;
    for (int y = 0; y < roi.h; y++)
        for (int x = 0; x < roi.w; x++) {
            const float z = tiles[(size_t)y * (size_t)lay.pitch + (size_t)x];
            if (!(z > 0.0f) || !isfinite(z))
                continue;
            model++;
            const uint16_t o = mask[(size_t)(roi.v0 + y) * t->cam.width + (size_t)(roi.u0 + x)];
            both += o > 0 && fabs((double)o - (double)z) <= mm;
        }
    *cov_data = observed ? (double)both / (double)observed : 0;
    *cov_model = model ? (double)both / (double)model : 0;
    return HT_OK;
}

/* Re-initialisation from the frame alone: ht_initialize(), whose
 * segmentation of the whole frame becomes the tracker's mask; the pose that
 * covers that mask better (the lesser of its two shares) is kept in *cur.
 * have_cur: *cur is a tracked pose to compare with. Returns 1 when the new
 * pose was taken. */
static int reinitialize(ht_tracker *t, const uint16_t *depth_mm, ht_pose *cur, int have_cur,
                        ht_frame_stats *st)
{
    ht_pose p;
    ht_init_stats is;
    char keep[sizeof t->err];
    memcpy(keep, t->err, sizeof keep);
    if (ht_initialize(t, depth_mm, &p, &is) != HT_OK) {
        memcpy(t->err, keep, sizeof keep); /* the tracker's own message stands */
        return 0;
    }
    double cd_new, cm_new, cd_old = 0, cm_old = 0;
    if (coverage_of(t, &p, t->mask, &cd_new, &cm_new) != HT_OK ||
        (have_cur && coverage_of(t, cur, t->mask, &cd_old, &cm_old) != HT_OK))
        return 0;
    if (have_cur && fmin(cd_new, cm_new) <= fmin(cd_old, cm_old))
        return 0;
    *cur = p;
    st->coverage_data = cd_new;
    st->coverage_model = cm_new;
    st->reinitialized = 1;
    st->cost = is.cost;
    return 1;
}

ht_status ht_track_frame(ht_tracker *t, const uint16_t *depth_mm, ht_pose *pose,
                         ht_frame_stats *stats)
{
    ht_frame_stats local;
    ht_frame_stats *st = stats ? stats : &local;
    ht_status s;
    if (!t)
        return HT_ERR_INVALID_ARG;
    memset(st, 0, sizeof *st);
    if (!depth_mm || !pose)
        return set_error(t, HT_ERR_INVALID_ARG, "ht_track_frame: %s is NULL",
                         depth_mm ? "pose" : "depth_mm");
    if ((s = check_pose(t, "ht_track_frame", pose)) != HT_OK)
        return s;
    const double t_start = ht_now_s();
    if ((s = ensure_frame(t)) != HT_OK)
        return s;

    /* 1. the hand in the whole frame (opt.segment_frame), then the pixels
     * around the previous pose */
    const uint16_t *frame = depth_mm;
    if (t->opt.segment_frame) {
        ht_segment_options so;
        tk_segment_options(t, &so);
        if (ht_segment_hand(&t->cam, depth_mm, &so, t->hand, NULL, NULL, 0) != HT_OK)
            memset(t->hand, 0, (size_t)t->cam.width * t->cam.height * sizeof *t->hand);
        frame = t->hand;
    }
    double lo[3], hi[3];
    if ((s = pose_box(t, "ht_track_frame", pose, lo, hi)) != HT_OK)
        return s;
    /* 2. the observation: distance volume (F, FD), observed depth (FD) or
     * exact index (d1, d2) */
    frame_obs fo;
    ht_pose cur = *pose;
    double f = HUGE_VAL;
    s = observe(t, &t->cam, t->opt.cost, frame, lo, hi, t->opt.segment_margin_mm, 0, &fo, st);
    if (s == HT_ERR_NO_HAND) {
        /* nothing near the previous pose: the hand may be elsewhere */
        if (!(t->opt.reinit_below > 0) || !reinitialize(t, depth_mm, &cur, 0, st))
            return s;
        goto done;
    }
    if (s != HT_OK)
        return s;

    /* 3.-4. palm step and finger step, alternated, from the prediction,
     * against the frame on every pixel_step-th pixel (a large hand) */
    st->pixel_step = tk_pixel_step(st->observed_points, t->opt.score_pixels);
    frame_obs coarse;
    memset(&coarse, 0, sizeof coarse);
    if (st->pixel_step > 1 && (s = coarse_frame(t, &fo, st->pixel_step, &coarse)) != HT_OK) {
        frame_obs_release(&fo);
        return s;
    }
    eval_ctx e;
    eval_init(&e, t, st->pixel_step > 1 ? &coarse : &fo, st, lo, hi, t->opt.roi_margin_mm);
    e.contraction = t->opt.contraction;
    ht_pose lim_lo, lim_hi;
    ht_pose_limits(&lim_lo, &lim_hi);
    /* the pose passed in is the last of two returned: the frame goes on
     * from their motion (the prediction, the palm steps' scale) */
    const int from_last = t->history == 2 && !memcmp(pose, &t->last_out, sizeof *pose);
    if (t->opt.predict && from_last)
        for (int i = 0; i < HT_POSE_DOF; i++)
            cur.p[i] = fmin(fmax(pose->p[i] + (t->last_out.p[i] - t->prev_out.p[i]),
                                 lim_lo.p[i]), lim_hi.p[i]);
    e.palm_scale = st->palm_step_scale = palm_scale_of(t, from_last);
    s = fit_pose(t, &e, &cur, &f);
    frame_obs_release(&coarse);
    if (s == HT_OK)
        s = coverage_of(t, &cur, t->mask, &st->coverage_data, &st->coverage_model);
    frame_obs_release(&fo);
    if (s != HT_OK)
        return s;
    st->cost = f;
    /* 5. loss detection: a frame the pose does not explain */
    if (t->opt.reinit_below > 0 &&
        fmin(st->coverage_data, st->coverage_model) < t->opt.reinit_below)
        reinitialize(t, depth_mm, &cur, 1, st);
done:
    if (!st->reinitialized && t->history > 0 && !memcmp(pose, &t->last_out, sizeof *pose)) {
        t->prev_out = t->last_out;
        t->history = 2;
    } else {
        t->history = 1; /* a re-initialised pose predicts nothing */
    }
    t->last_out = cur;
    *pose = cur;
    st->time_total_s = ht_now_s() - t_start;
    return HT_OK;
}

ht_status ht_tracker_set_history(ht_tracker *t, const ht_pose *poses, size_t count)
{
    if (!t)
        return HT_ERR_INVALID_ARG;
    if (count > 2)
        return set_error(t, HT_ERR_INVALID_ARG, "ht_tracker_set_history: count is %zu, at most "
                         "2", count);
    if (count > 0 && !poses)
        return set_error(t, HT_ERR_INVALID_ARG, "ht_tracker_set_history: poses is NULL");
    for (size_t k = 0; k < count; k++) {
        ht_status s = check_pose(t, "ht_tracker_set_history", &poses[k]);
        if (s != HT_OK)
            return s;
    }
    t->history = (int)count;
    if (count == 2)
        t->prev_out = poses[0];
    if (count > 0)
        t->last_out = poses[count - 1];
    return HT_OK;
}

ht_status ht_evaluate_costs(ht_tracker *t, const uint16_t *observed_depth_mm,
                            const ht_pose *poses, size_t count, double *costs,
                            ht_frame_stats *stats)
{
    ht_frame_stats local;
    ht_frame_stats *st = stats ? stats : &local;
    ht_status s;
    if (!t)
        return HT_ERR_INVALID_ARG;
    memset(st, 0, sizeof *st);
    if (!observed_depth_mm || !poses || !costs)
        return set_error(t, HT_ERR_INVALID_ARG, "ht_evaluate_costs: %s is NULL",
                         !observed_depth_mm ? "observed_depth_mm"
                         : !poses           ? "poses"
                                            : "costs");
    if (count == 0)
        return set_error(t, HT_ERR_INVALID_ARG, "ht_evaluate_costs: count is 0");
    const double t_start = ht_now_s();
    if ((s = ensure_frame(t)) != HT_OK)
        return s;
    /* the region of interest covers every pose */
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (size_t k = 0; k < count; k++) {
        hm_geometry g;
        double a[3], b[3];
        if ((s = hm_geometry_of(&t->shape, &poses[k], &g)) != HT_OK)
            return set_error(t, s, "ht_evaluate_costs: pose %zu is not finite", k);
        hm_geometry_bounds(&g, a, b);
        for (int i = 0; i < 3; i++) {
            lo[i] = fmin(lo[i], a[i]);
            hi[i] = fmax(hi[i], b[i]);
        }
    }
    frame_obs fo;
    if ((s = observe(t, &t->cam, t->opt.cost, observed_depth_mm, lo, hi, 0.0, 0, &fo, st)) != HT_OK)
        return s;
    eval_ctx e;
    eval_init(&e, t, &fo, st, lo, hi, 0.0);
    /* an array of ht_pose is a row-major count x 26 matrix: all parameters
     * vary, in one batch */
    const int failed = eval_batch(&e, &poses[0].p[0], count, HT_POSE_DOF, costs);
    frame_obs_release(&fo);
    if (failed)
        return e.status;
    st->time_total_s = ht_now_s() - t_start;
    return HT_OK;
}

/* ------------------------------------------------------------------------ */
/* What the calibration drives (tracker.h)                                  */
/* ------------------------------------------------------------------------ */

void tk_camera(const ht_tracker *t, ht_camera *cam)
{
    *cam = t->cam;
}

void tk_options(const ht_tracker *t, ht_options *opt)
{
    *opt = t->opt;
}

void tk_segment_options(const ht_tracker *t, ht_segment_options *so)
{
    ht_segment_options_default(so);
    so->depth_min_mm = t->opt.depth_min_mm;
    so->depth_max_mm = t->opt.depth_max_mm;
}

ht_status tk_ready(ht_tracker *t)
{
    return ensure_frame(t);
}

ht_status tk_frame_make(ht_tracker *t, ht_cost kind, const uint16_t *depth,
                        const ht_pose *around, tk_frame **out)
{
    ht_status s;
    *out = NULL;
    if ((s = ensure_frame(t)) != HT_OK)
        return s;
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0}, margin = 0;
    if (around) {
        if ((s = check_pose(t, "tk_frame_make", around)) != HT_OK ||
            (s = pose_box(t, "tk_frame_make", around, lo, hi)) != HT_OK)
            return s;
        margin = t->opt.segment_margin_mm;
    }
    tk_frame *f = malloc(sizeof *f);
    if (!f)
        return set_error(t, HT_ERR_NO_MEMORY, "cannot allocate a frame");
    ht_frame_stats st;
    memset(&st, 0, sizeof st);
    if ((s = observe(t, &t->cam, kind, depth, lo, hi, margin, 1, f, &st)) != HT_OK) {
        free(f);
        return s;
    }
    *out = f;
    return HT_OK;
}

ht_status tk_frame_make_coarse(ht_tracker *t, const tk_frame *full, int step, tk_frame **out)
{
    *out = NULL;
    if (step < 1 || full->cam.width != t->cam.width || full->cam.height != t->cam.height)
        return set_error(t, HT_ERR_INVALID_ARG,
                         "tk_frame_make_coarse: step %d of a %dx%d frame (the tracker's: %dx%d)",
                         step, full->cam.width, full->cam.height, t->cam.width, t->cam.height);
    tk_frame *f = malloc(sizeof *f);
    if (!f)
        return set_error(t, HT_ERR_NO_MEMORY, "cannot allocate a coarse frame");
    ht_status s = coarse_frame(t, full, step, f);
    if (s != HT_OK) {
        free(f);
        return s;
    }
    *out = f;
    return HT_OK;
}

void tk_frame_camera(const tk_frame *f, ht_camera *cam)
{
    *cam = f->cam;
}

void tk_frame_destroy(tk_frame *f)
{
    if (!f)
        return;
    frame_obs_release(f);
    free(f);
}

ht_status tk_fit_pose(ht_tracker *t, const tk_frame *f, ht_pose *pose, double *cost)
{
    ht_frame_stats st;
    memset(&st, 0, sizeof st);
    eval_ctx e;
    eval_init(&e, t, f, &st, f->lo, f->hi, t->opt.roi_margin_mm);
    return fit_pose(t, &e, pose, cost);
}

ht_status tk_fit_params(ht_tracker *t, const tk_frame *f, ht_pose *pose, int first, int n,
                        double *cost)
{
    if (first < 0 || n < 1 || first + n > HT_POSE_DOF)
        return set_error(t, HT_ERR_INVALID_ARG, "tk_fit_params: parameters %d..%d", first,
                         first + n - 1);
    ht_frame_stats st;
    memset(&st, 0, sizeof st);
    eval_ctx e;
    eval_init(&e, t, f, &st, f->lo, f->hi, t->opt.roi_margin_mm);
    ht_pose lim_lo, lim_hi;
    ht_pose_limits(&lim_lo, &lim_hi);
    double steps[HT_POSE_DOF];
    for (int i = 0; i < n; i++)
        steps[i] = start_step(t, first + i);
    const int max_evals = first < HT_THUMB_CMC_FLEX ? t->opt.max_evals_palm
                                                    : t->opt.max_evals_fingers;
    *cost = HUGE_VAL;
    return minimize_step(t, &e, pose, first, n, steps, t->opt.size_tol, max_evals, &lim_lo,
                         &lim_hi, cost, &st.evaluations_palm, &st.iterations_palm);
}

ht_status tk_score(ht_tracker *t, const tk_frame *f, const hm_geometry *geoms, size_t n,
                   double *costs)
{
    ht_frame_stats st;
    memset(&st, 0, sizeof st);
    eval_ctx e;
    eval_init(&e, t, f, &st, f->lo, f->hi, t->opt.roi_margin_mm);
    size_t m = 0;
    for (size_t first = 0; first < n; first += m) {
        m = n - first < e.max_tiles ? n - first : e.max_tiles;
        ht_status s = score_chunk(&e, geoms + first, &m, costs + first, ht_now_s());
        if (s != HT_OK)
            return s;
    }
    return HT_OK;
}
