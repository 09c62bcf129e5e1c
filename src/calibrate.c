/* Hand-size calibration: the tracker's shape fitted to several frames with
 * their poses, alternating pose and shape (see handtrack.h,
 * ht_calibrate_shape()). It drives the tracker through tracker.h and
 * produces an ht_hand_shape; the tracker learns nothing else. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hand_model.h"
#include "handtrack.h"
#include "tracker.h"
#include "util.h"

/* The factors, in this order: scale; palm width, length, thickness; the
 * five fingers' lengths; the five fingers' radii. */
enum { CAL_SCALE = 0, CAL_PALM = 1, CAL_LENGTH = 4, CAL_RADIUS = 9, CAL_N = 14 };

void ht_calibrate_options_default(ht_calibrate_options *o)
{
    if (!o)
        return;
    memset(o, 0, sizeof *o);
    o->params = HT_CALIB_ALL;
    o->rounds = 3;
    o->max_evals = 600;
    o->step = 0.06;
    o->min_factor = 0.6;
    o->max_factor = 1.6;
}

/* The shape that factors x make of the start shape s0. */
static void apply_factors(const ht_hand_shape *s0, const double x[CAL_N], ht_hand_shape *out)
{
    *out = *s0;
    out->scale = s0->scale * x[CAL_SCALE];
    out->palm_width_mm = s0->palm_width_mm * x[CAL_PALM + 0];
    out->palm_length_mm = s0->palm_length_mm * x[CAL_PALM + 1];
    out->palm_thickness_mm = s0->palm_thickness_mm * x[CAL_PALM + 2];
    for (int f = 0; f < HT_NUM_FINGERS; f++) {
        /* the finger bases sit on the palm: they move with its dimensions */
        for (int i = 0; i < 3; i++)
            out->finger_base_mm[f][i] = s0->finger_base_mm[f][i] * x[CAL_PALM + i];
        for (int k = 0; k < 3; k++)
            out->finger_length_mm[f][k] = s0->finger_length_mm[f][k] * x[CAL_LENGTH + f];
        for (int k = 0; k < 4; k++)
            out->finger_radius_mm[f][k] = s0->finger_radius_mm[f][k] * x[CAL_RADIUS + f];
    }
}

/* The shape step's objective: the mean two-sided cost over the frames of
 * the shapes that candidate factor vectors make, each frame's candidates
 * rendered as one batch. */
typedef struct cal_ctx {
    ht_tracker *t;
    const ht_hand_shape *s0;
    double x[CAL_N];      /* the current factors; the step varies idx[] */
    int idx[CAL_N], n;
    tk_frame **frames;
    const ht_pose *poses;
    size_t nf;
    hm_geometry *geoms;   /* cap candidates */
    double *costs;        /* cap */
    size_t cap;
    size_t evaluations;
    ht_status status;
} cal_ctx;

static int grow(cal_ctx *c, size_t k)
{
    if (k <= c->cap)
        return 1;
    hm_geometry *g = realloc(c->geoms, k * sizeof *g);
    if (!g)
        return 0;
    c->geoms = g;
    double *f = realloc(c->costs, k * sizeof *f);
    if (!f)
        return 0;
    c->costs = f;
    c->cap = k;
    return 1;
}

static int shape_batch(void *user, const double *x, size_t k, size_t n, double *f)
{
    cal_ctx *c = user;
    if (!grow(c, k)) {
        c->status = tk_fail(c->t, HT_ERR_NO_MEMORY, "calibration: out of memory");
        return 1;
    }
    for (size_t j = 0; j < k; j++)
        f[j] = 0;
    for (size_t fi = 0; fi < c->nf; fi++) {
        for (size_t j = 0; j < k; j++) {
            double full[CAL_N];
            memcpy(full, c->x, sizeof full);
            for (size_t i = 0; i < n; i++)
                full[c->idx[i]] = x[j * n + i];
            ht_hand_shape s;
            apply_factors(c->s0, full, &s);
            if ((c->status = hm_geometry_of(&s, &c->poses[fi], &c->geoms[j])) != HT_OK) {
                tk_fail(c->t, c->status, "calibration: a candidate shape has no geometry");
                return 1;
            }
        }
        if ((c->status = tk_score(c->t, c->frames[fi], c->geoms, k, c->costs)) != HT_OK)
            return 1;
        for (size_t j = 0; j < k; j++)
            f[j] += c->costs[j] / (double)c->nf;
    }
    c->evaluations += k;
    return 0;
}

/* One shape step over the factors idx[0..n-1]; the best goes into c->x and
 * into the tracker. */
static ht_status shape_step(cal_ctx *c, const int *idx, int n,
                            const ht_calibrate_options *o, double *f_best)
{
    c->n = n;
    memcpy(c->idx, idx, (size_t)n * sizeof *idx);
    double x0[CAL_N], steps[CAL_N], lo[CAL_N], hi[CAL_N], xb[CAL_N];
    for (int i = 0; i < n; i++) {
        x0[i] = c->x[idx[i]];
        steps[i] = o->step;
        lo[i] = o->min_factor;
        hi[i] = o->max_factor;
    }
    ht_mds_options mo;
    ht_mds_options_default(&mo);
    mo.size_tol = 1.0 / 64.0;
    mo.max_evaluations = (size_t)o->max_evals;
    ht_options to;
    tk_options(c->t, &to);
    mo.reuse = to.reuse_points;
    const ht_mds_problem prob = {(size_t)n, shape_batch, c, lo, hi};
    ht_mds_result res;
    char err[512];
    c->status = HT_OK;
    ht_status s = ht_mds_minimize(&prob, x0, steps, &mo, NULL, 0, xb, &res, err, sizeof err);
    if (s == HT_ERR_CALLBACK)
        return c->status;
    if (s != HT_OK)
        return tk_fail(c->t, s, "calibration: shape step: %s", err);
    for (int i = 0; i < n; i++)
        c->x[idx[i]] = xb[i];
    *f_best = res.f_best;
    ht_hand_shape s_new;
    apply_factors(c->s0, c->x, &s_new);
    return ht_tracker_set_shape(c->t, &s_new);
}

/* Every frame's pose re-fitted with the tracker's shape; the mean cost. */
static ht_status pose_step(cal_ctx *c, ht_pose *poses, double *mean)
{
    double sum = 0;
    for (size_t i = 0; i < c->nf; i++) {
        double f = 0;
        ht_status s = tk_fit_pose(c->t, c->frames[i], &poses[i], &f);
        if (s != HT_OK)
            return s;
        sum += f;
    }
    *mean = sum / (double)c->nf;
    return HT_OK;
}

ht_status ht_calibrate_shape(ht_tracker *t, const uint16_t *const *depth_mm, size_t count,
                             ht_pose *poses, const ht_calibrate_options *opt,
                             ht_hand_shape *shape, ht_calibrate_stats *stats)
{
    if (!t)
        return HT_ERR_INVALID_ARG;
    if (!depth_mm || !poses || count == 0)
        return tk_fail(t, HT_ERR_INVALID_ARG, "ht_calibrate_shape: %s",
                       count == 0 ? "no frame" : !depth_mm ? "depth_mm is NULL"
                                                           : "poses is NULL");
    ht_calibrate_options o;
    if (opt)
        o = *opt;
    else
        ht_calibrate_options_default(&o);
    if (o.params == 0 || (o.params & ~(unsigned)HT_CALIB_ALL) || o.rounds < 1 ||
        o.rounds > 100 || o.max_evals < 2 * CAL_N || !isfinite(o.step) || !(o.step > 0) ||
        !isfinite(o.min_factor) || !isfinite(o.max_factor) || !(o.min_factor > 0) ||
        !(o.min_factor < 1) || !(o.max_factor > 1))
        return tk_fail(t, HT_ERR_INVALID_ARG,
                       "ht_calibrate_shape: options out of range (params 0x%x in 1..0x%x, "
                       "rounds %d in 1..100, max_evals %d >= %d, step %g > 0, factors "
                       "%g < 1 < %g)", o.params, (unsigned)HT_CALIB_ALL, o.rounds,
                       o.max_evals, 2 * CAL_N, o.step, o.min_factor, o.max_factor);
    for (size_t i = 0; i < count; i++)
        if (!depth_mm[i])
            return tk_fail(t, HT_ERR_INVALID_ARG, "ht_calibrate_shape: frame %zu is NULL", i);
    const double t_start = ht_now_s();
    ht_status s = tk_ready(t);
    if (s != HT_OK)
        return s;
    ht_hand_shape s0;
    ht_tracker_get_shape(t, &s0);
    cal_ctx c;
    memset(&c, 0, sizeof c);
    c.t = t;
    c.s0 = &s0;
    c.poses = poses;
    c.nf = count;
    for (int i = 0; i < CAL_N; i++)
        c.x[i] = 1.0;
    ht_pose *work = malloc(count * sizeof *work);
    c.frames = calloc(count, sizeof *c.frames);
    if (!work || !c.frames) {
        s = tk_fail(t, HT_ERR_NO_MEMORY, "ht_calibrate_shape: out of memory");
        goto done;
    }
    memcpy(work, poses, count * sizeof *work);
    c.poses = work;
    for (size_t i = 0; i < count; i++)
        if ((s = tk_frame_make(t, HT_COST_FD, depth_mm[i], &work[i], &c.frames[i])) != HT_OK)
            goto done;

    /* the cost of the poses as given, with the start shape */
    double f = 0, start = 0;
    for (size_t i = 0; i < count; i++) {
        hm_geometry g;
        double ci;
        if ((s = hm_geometry_of(&s0, &work[i], &g)) != HT_OK ||
            (s = tk_score(t, c.frames[i], &g, 1, &ci)) != HT_OK)
            goto done;
        start += ci / (double)count;
    }
    int rest[CAL_N], nrest = 0;
    if (o.params & HT_CALIB_PALM)
        for (int i = 0; i < 3; i++)
            rest[nrest++] = CAL_PALM + i;
    if (o.params & HT_CALIB_LENGTHS)
        for (int i = 0; i < 5; i++)
            rest[nrest++] = CAL_LENGTH + i;
    if (o.params & HT_CALIB_RADII)
        for (int i = 0; i < 5; i++)
            rest[nrest++] = CAL_RADIUS + i;
    const int scale_idx[1] = {CAL_SCALE};
    int r;
    for (r = 0; r < o.rounds; r++) {
        if ((s = pose_step(&c, work, &f)) != HT_OK)
            goto done;
        if ((o.params & HT_CALIB_SCALE) && (s = shape_step(&c, scale_idx, 1, &o, &f)) != HT_OK)
            goto done;
        if (nrest > 0 && (s = shape_step(&c, rest, nrest, &o, &f)) != HT_OK)
            goto done;
    }
    /* the poses that go with the final shape */
    if ((s = pose_step(&c, work, &f)) != HT_OK)
        goto done;
    memcpy(poses, work, count * sizeof *poses);
    if (shape)
        ht_tracker_get_shape(t, shape);
    if (stats) {
        stats->cost_start = start;
        stats->cost_end = f;
        stats->evaluations = c.evaluations;
        stats->rounds = r;
        stats->time_s = ht_now_s() - t_start;
    }
done:
    if (s != HT_OK) {
        /* the tracker keeps the shape it had */
        char keep[4096];
        snprintf(keep, sizeof keep, "%s", ht_tracker_last_error(t));
        ht_tracker_set_shape(t, &s0);
        tk_fail(t, s, "%s", keep);
    }
    if (c.frames)
        for (size_t i = 0; i < count; i++)
            tk_frame_destroy(c.frames[i]);
    free(c.frames);
    free(c.geoms);
    free(c.costs);
    free(work);
    return s;
}
