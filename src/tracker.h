/* The tracker's internals that a later stage drives: the hand-size
 * calibration (calibrate.c) keeps several frames' observations at once,
 * re-fits their poses and scores candidate shapes. The tracker object
 * itself (handtrack.h's ht_tracker) stays opaque everywhere else. */
#ifndef HT_TRACKER_H
#define HT_TRACKER_H

#include <stddef.h>
#include <stdint.h>

#include "hand_model.h"
#include "handtrack.h"
#include "util.h"

/* One frame's observation under one cost kind, with its own copies of the
 * segmented depth and the distance volume, so that several live at once. */
typedef struct tk_frame tk_frame;

/* Opens the renderer and the compute backend on first need. */
ht_status tk_ready(ht_tracker *t);

/* Segments depth (camera size) around the model's box at `around` grown by
 * options.segment_margin_mm, as ht_track_frame() does (around NULL: by the
 * depth range only), and builds what `kind` needs. HT_ERR_NO_HAND when no
 * pixel is kept. */
ht_status tk_frame_make(ht_tracker *t, ht_cost kind, const uint16_t *depth,
                        const ht_pose *around, tk_frame **out);
/* Frame `full` (from tk_frame_make(), the tracker's camera) on every
 * step-th pixel in both directions: the frame's camera is the tracker's
 * subsampled (its pixel (u, v) is the tracker's (step u, step v), the
 * intrinsics divided by step), and every pose scored or fitted against it
 * is rendered with that camera: about step^2 fewer pixels a pose. It
 * borrows full's distance volume (and cloud), so it must be destroyed
 * before full; nothing is segmented or built again. Costs against a coarse
 * frame compare only with costs against the same frame. */
ht_status tk_frame_make_coarse(ht_tracker *t, const tk_frame *full, int step, tk_frame **out);

/* The step at which ht_track_frame() scores a frame whose segmented hand
 * has hand_pixels pixels (options.score_pixels): the largest s in
 * 1 .. TK_MAX_PIXEL_STEP with hand_pixels / s^2 >= score_pixels (integer
 * division), 1 when none is or score_pixels is 0. */
#define TK_MAX_PIXEL_STEP 8
int tk_pixel_step(size_t hand_pixels, int score_pixels);
void tk_frame_destroy(tk_frame *f);

/* How many searches of a frame's first round have run at once: 2 once the
 * second search lane exists (options.search_threads 2 with the OpenCL ray
 * caster scoring, see fit_pose()), else 1. */
int tk_search_lanes(const ht_tracker *t);

/* The camera that f's poses are rendered with (the tracker's, or the
 * subsampled one of tk_frame_make_coarse()). */
void tk_frame_camera(const tk_frame *f, ht_camera *cam);

/* ht_track_frame()'s palm and finger steps from *pose against frame f, with
 * the tracker's current shape and no prediction: *pose receives the pose,
 * *cost its cost. */
ht_status tk_fit_pose(ht_tracker *t, const tk_frame *f, ht_pose *pose, double *cost);

/* One Torczon step over parameters first .. first + n - 1 of *pose alone
 * (the palm: HT_PALM_TX, 6; the fingers: HT_THUMB_CMC_FLEX, 20), from the
 * tracker's steps for them, against frame f; *cost its cost. */
ht_status tk_fit_params(ht_tracker *t, const tk_frame *f, ht_pose *pose, int first, int n,
                        double *cost);

/* Costs of n geometries against frame f, rendered in batches of at most
 * options.max_batch. */
ht_status tk_score(ht_tracker *t, const tk_frame *f, const hm_geometry *geoms, size_t n,
                   double *costs);

/* ht_segment_hand()'s defaults within the tracker's depth range: how both
 * ht_initialize() and options.segment_frame find the hand in a frame. */
void tk_segment_options(const ht_tracker *t, ht_segment_options *so);

/* The tracker's camera and options (copies). */
void tk_camera(const ht_tracker *t, ht_camera *cam);
void tk_options(const ht_tracker *t, ht_options *opt);

/* The size tolerance of round `round` (0 the first) of a frame's palm and
 * finger steps under the options: size_tol for the first; later rounds,
 * whose steps start step_shrink^round as large, stop at the first round's
 * final simplex size (size_tol / step_shrink^round of their own start),
 * but at most at size_tol_max of it, and never before size_tol. */
double tk_round_size_tol(const ht_options *opt, int round);

/* The tracker's last-error text, formatted; returns s. */
ht_status tk_fail(ht_tracker *t, ht_status s, const char *fmt, ...) HT_PRINTF(3, 4);

#endif
