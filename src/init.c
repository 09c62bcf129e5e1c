/* Initialisation from one frame, no prior pose: see handtrack.h,
 * ht_initialize(). The hand is segmented in the whole frame
 * (ht_segment_hand()), a set of hypotheses is made from its principal axes
 * and scored in batches by the two-sided cost, and the best few are refined
 * by the tracker's own palm and finger steps. It drives the tracker through
 * tracker.h; the tracker learns nothing. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hand_model.h"
#include "handtrack.h"
#include "tracker.h"
#include "util.h"

/* Finger configurations tried at every palm hypothesis: straight, spread,
 * relaxed, a fist. Index: finger angles in pose order (HT_THUMB_CMC_FLEX
 * on). */
enum { N_FINGER_SETS = 4 };

static void finger_set(int k, ht_pose *p)
{
    for (int i = HT_THUMB_CMC_FLEX; i < HT_POSE_DOF; i++)
        p->p[i] = 0.0;
    if (k == 1) { /* spread */
        p->p[HT_INDEX_MCP_ABD] = 0.15;
        p->p[HT_RING_MCP_ABD] = -0.15;
        p->p[HT_LITTLE_MCP_ABD] = -0.3;
        p->p[HT_THUMB_CMC_ABD] = 0.3;
    }
    if (k >= 2) { /* relaxed, fist: the four fingers' three flexions */
        const double a = k == 2 ? 0.35 : 1.2;
        for (int f = HT_INDEX; f <= HT_LITTLE; f++) {
            p->p[HT_FINGER_PARAM(f) + 0] = a;
            p->p[HT_FINGER_PARAM(f) + 2] = a;
            p->p[HT_FINGER_PARAM(f) + 3] = a;
        }
    }
}

/* The rotation vector of a rotation matrix (columns: the palm frame's axes
 * in camera coordinates). */
static void rotvec_of(const double r[3][3], double rv[3])
{
    const double tr = r[0][0] + r[1][1] + r[2][2];
    double c = 0.5 * (tr - 1.0);
    c = c > 1 ? 1 : c < -1 ? -1 : c;
    const double angle = acos(c);
    if (angle < 1e-9) {
        rv[0] = rv[1] = rv[2] = 0;
        return;
    }
    double axis[3];
    if (angle < 3.14159265358979 - 1e-4) {
        axis[0] = r[2][1] - r[1][2];
        axis[1] = r[0][2] - r[2][0];
        axis[2] = r[1][0] - r[0][1];
    } else { /* near pi: the axis from the diagonal */
        int i = r[0][0] >= r[1][1] && r[0][0] >= r[2][2] ? 0 : r[1][1] >= r[2][2] ? 1 : 2;
        const int j = (i + 1) % 3, k = (i + 2) % 3;
        axis[i] = sqrt(fmax(0.0, 0.5 * (r[i][i] + 1)));
        axis[j] = r[j][i] / (2 * axis[i]);
        axis[k] = r[k][i] / (2 * axis[i]);
    }
    const double n = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    for (int q = 0; q < 3; q++)
        rv[q] = n > 0 ? axis[q] / n * angle : 0;
}

static void cross(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static void normalize(double v[3])
{
    const double n = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (n > 0)
        for (int k = 0; k < 3; k++)
            v[k] /= n;
}

/* Rodrigues: v turned by angle about the unit axis u. */
static void turn(const double v[3], const double u[3], double angle, double out[3])
{
    double uxv[3];
    cross(u, v, uxv);
    const double c = cos(angle), s = sin(angle), d = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]);
    for (int k = 0; k < 3; k++)
        out[k] = v[k] * c + uxv[k] * s + u[k] * d * (1 - c);
}

/* The hypotheses: the palm frame's y axis along the hand's axis (the
 * fingers at -y) from either end (the segmentation's choice of the hand's
 * end, and the other: a hand seen without its forearm has no telling end;
 * ends = 1: the segmentation's alone, when it cut a forearm off the other),
 * its z axis (the back of the hand) either way along the blob's normal,
 * then turned about the axis (roll, rad) and about the palm's x axis
 * (tilt, rad); the palm's centre at one of the distances (mm) from the tip
 * along the axis, 10 mm behind the surface; each with every finger set.
 * Palm-major: hypothesis k is palm k / N_FINGER_SETS, and its end and side
 * are group k / (m / (ends * N_SIGNS)). (Turns about the palm's normal and
 * sideways shifts of 12 mm among the hypotheses, tried as well, did not
 * pay for their time; step 5 turns the winner instead.) */
static const double rolls[] = {-0.6, -0.3, 0.0, 0.3, 0.6}, tilts[] = {-0.3, 0.0, 0.3},
                    dists[] = {95, 115, 135, 155, 175};
#define LEN(a) (sizeof(a) / sizeof(a)[0])
enum { N_ENDS = 2, N_SIGNS = 2 };
#define N_PALMS (N_ENDS * N_SIGNS * LEN(rolls) * LEN(tilts) * LEN(dists))
#define N_HYP (N_PALMS * N_FINGER_SETS)

/* How many of the best palms go through the finger sweeps and the palm
 * step (the trade-off measured in docs/benchmarks.md; fewer when the
 * hypotheses come from one end alone), and how much a last sweep must
 * lower the winner's cost (share) to earn another refinement. */
enum { N_CANDIDATES = 8, N_CANDIDATES_ONE_END = 6 };
#define POLISH_GAIN 0.03

/* How many of them, the cheapest after their first sweep and palm step,
 * get the second sweep: on hadjust_user1 the palm that wins was first or
 * second by then on all eight frames, on 200 synthetic frames (with and
 * without a forearm) third or better on 195 (docs/benchmarks.md). */
enum { N_SECOND_SWEEP = 3 };

/* A forearm was cut off when the segmentation left out at least this share
 * of the hand's pixels past the wrist (hadjust_user1's raw frames: 27-85%;
 * the model's own frames, which have no forearm: 0 on 93 of 100 random
 * ones, 11% and 18% on two, where the base of a long palm seen at a slant
 * was cut: the wrist's end, so the end is right there too). */
#define FOREARM_SHARE 0.1

/* The palm's rotation vector for the hand's axis ax (unit, towards the
 * fingertips) and the back of the hand along n (unit, normal to ax), rolled
 * about the axis and then tilted about the palm's x axis; ez_roll receives
 * the rolled normal (the palm's centre is set back along it). */
static void palm_rotation(const double ax[3], const double n[3], double roll, double tilt,
                          double rv[3], double ez_roll[3])
{
    const double ey0[3] = {-ax[0], -ax[1], -ax[2]}; /* the fingers at -y */
    double ex[3], ey[3], ez[3];
    turn(n, ey0, roll, ez_roll);
    cross(ey0, ez_roll, ex);
    turn(ey0, ex, tilt, ey);
    turn(ez_roll, ex, tilt, ez);
    const double r[3][3] = {{ex[0], ey[0], ez[0]}, {ex[1], ey[1], ez[1]}, {ex[2], ey[2], ez[2]}};
    rotvec_of(r, rv);
}

static size_t make_hypotheses(const ht_segment_info *info, int ends, ht_pose *out)
{
    size_t m = 0;
    for (int end = 0; end < ends; end++) {
        double ax[3], n[3], tip[3];
        memcpy(ax, info->axis, sizeof ax);
        memcpy(n, info->normal, sizeof n);
        normalize(ax);
        for (int k = 0; k < 3; k++) /* the other end: length_mm back along the axis */
            tip[k] = end ? info->tip_mm[k] - ax[k] * info->length_mm : info->tip_mm[k];
        if (end)
            for (int k = 0; k < 3; k++)
                ax[k] = -ax[k];
        const double d = ax[0] * n[0] + ax[1] * n[1] + ax[2] * n[2];
        for (int k = 0; k < 3; k++)
            n[k] -= d * ax[k];
        normalize(n);
        for (int sg = 0; sg < N_SIGNS; sg++) {
            const double ns[3] = {sg ? -n[0] : n[0], sg ? -n[1] : n[1], sg ? -n[2] : n[2]};
            for (size_t ro = 0; ro < LEN(rolls); ro++)
                for (size_t ti = 0; ti < LEN(tilts); ti++) {
                    double rv[3], ez[3];
                    palm_rotation(ax, ns, rolls[ro], tilts[ti], rv, ez);
                    for (size_t di = 0; di < LEN(dists); di++)
                        for (int fs = 0; fs < N_FINGER_SETS; fs++) {
                            ht_pose *p = &out[m++];
                            finger_set(fs, p);
                            for (int k = 0; k < 3; k++) {
                                p->p[HT_PALM_TX + k] = tip[k] - ax[k] * dists[di] + ez[k] * 10.0;
                                p->p[HT_PALM_RX + k] = rv[k];
                            }
                        }
                }
        }
    }
    return m;
}

/* Step 5's turns of the winner about its palm's normal (rad): the
 * hypotheses take the palm's in-plane angle from the hand's principal
 * axis, which a thumb or little finger spread wide pulls aside. */
static const double turns[] = {-0.3, -0.15, 0.15, 0.3};

/* Step 5 refines its turn against the frame on every COARSE_STEP-th pixel
 * before the frame itself: a fit from a turned palm can take all six of
 * the tracker's rounds (hadjust_user1 frame 1: 7100 evaluations at full
 * resolution), and a quarter of the pixels a pose makes those rounds
 * cheaper; the last fit at full resolution starts near its end (the
 * measurements are in docs/benchmarks.md). */
enum { COARSE_STEP = 2 };

/* ... and against the frame itself only when its cost on the coarse frame
 * is at most this share above the winner's there: the last fit moved that
 * share by at most 3.5% (points) on hadjust_user1's eight frames, the
 * turns that won came in 13-19% below, and those above 5% lost by 8% or
 * more after the fit. */
#define TURN_GATE 0.05

/* *p's palm turned by angle about its own normal (the palm frame's z
 * axis), about the palm's centre. */
static void turn_in_plane(ht_pose *p, double angle)
{
    double r[3][3], out[3][3];
    hm_rotvec_to_matrix(&p->p[HT_PALM_RX], r);
    const double c = cos(angle), s = sin(angle);
    for (int i = 0; i < 3; i++) { /* out = r Rz(angle) */
        out[i][0] = r[i][0] * c + r[i][1] * s;
        out[i][1] = -r[i][0] * s + r[i][1] * c;
        out[i][2] = r[i][2];
    }
    rotvec_of((const double(*)[3])out, &p->p[HT_PALM_RX]);
}

/* The finger sweep's grid: every combination of these values of one
 * finger's four angles (pose order), the rest of the pose held. A long
 * finger's distal flexion follows its middle one (0.75 of it, about how
 * the two move together); the Torczon steps that follow free it. */
static const double mcp_flex[] = {0.0, 0.3, 0.6, 0.9, 1.2}, mcp_abd[] = {-0.15, 0.0, 0.15},
                    pip_flex[] = {0.0, 0.4, 0.8, 1.2};
static const double cmc_flex[] = {0.0, 0.3, 0.6}, cmc_abd[] = {-0.1, 0.3, 0.7},
                    tmcp_flex[] = {0.0, 0.3, 0.6}, ip_flex[] = {0.0, 0.4, 0.8};
enum {
    N_FINGER_GRID = 1 + LEN(cmc_flex) * LEN(cmc_abd) * LEN(tmcp_flex) * LEN(ip_flex),
    N_LONG_GRID = 1 + LEN(mcp_flex) * LEN(mcp_abd) * LEN(pip_flex)
};
_Static_assert(N_FINGER_GRID <= N_HYP && N_LONG_GRID <= N_HYP,
               "a finger's grid fits the hypotheses' room");

/* Finger f's grid from *base into out (the base itself first, so that the
 * sweep never makes the pose worse); returns the count. */
static size_t finger_grid(int f, const ht_pose *base, ht_pose *out)
{
    const int q = HT_FINGER_PARAM(f);
    size_t m = 0;
    out[m++] = *base;
    if (f == HT_THUMB) {
        for (size_t a = 0; a < LEN(cmc_flex); a++)
            for (size_t b = 0; b < LEN(cmc_abd); b++)
                for (size_t c = 0; c < LEN(tmcp_flex); c++)
                    for (size_t d = 0; d < LEN(ip_flex); d++) {
                        ht_pose *p = &out[m++];
                        *p = *base;
                        p->p[q + 0] = cmc_flex[a];
                        p->p[q + 1] = cmc_abd[b];
                        p->p[q + 2] = tmcp_flex[c];
                        p->p[q + 3] = ip_flex[d];
                    }
        return m;
    }
    for (size_t a = 0; a < LEN(mcp_flex); a++)
        for (size_t b = 0; b < LEN(mcp_abd); b++)
            for (size_t c = 0; c < LEN(pip_flex); c++) {
                ht_pose *p = &out[m++];
                *p = *base;
                p->p[q + 0] = mcp_flex[a];
                p->p[q + 1] = mcp_abd[b];
                p->p[q + 2] = pip_flex[c];
                p->p[q + 3] = 0.75 * pip_flex[c];
            }
    return m;
}

/* The n poses' geometries into geoms and their costs against fr into
 * costs, as one scored batch; `what` names the poses in the error. */
static ht_status score_poses(ht_tracker *t, const tk_frame *fr, const ht_hand_shape *shape,
                             const ht_pose *poses, size_t n, hm_geometry *geoms, double *costs,
                             const char *what)
{
    for (size_t j = 0; j < n; j++) {
        const ht_status s = hm_geometry_of(shape, &poses[j], &geoms[j]);
        if (s != HT_OK)
            return tk_fail(t, s, "ht_initialize: %s has no geometry", what);
    }
    return tk_score(t, fr, geoms, n, costs);
}

/* Room for one finger's grid, its geometries and costs. */
typedef struct {
    ht_pose *cand;
    hm_geometry *geoms;
    double *costs;
} sweep_room;

/* Each finger in turn (the four long ones, then the thumb) set to the best
 * of its grid, the rest held; each finger's grid is one scored batch.
 * pose, cost: in and out. */
static ht_status sweep_fingers(ht_tracker *t, const tk_frame *fr, const ht_hand_shape *shape,
                               ht_pose *pose, double *cost, const sweep_room *w)
{
    static const int order[5] = {HT_INDEX, HT_MIDDLE, HT_RING, HT_LITTLE, HT_THUMB};
    for (int k = 0; k < 5; k++) {
        const size_t m = finger_grid(order[k], pose, w->cand);
        const ht_status s =
            score_poses(t, fr, shape, w->cand, m, w->geoms, w->costs, "a finger pose");
        if (s != HT_OK)
            return s;
        const size_t best = ht_argmin(w->costs, m);
        *pose = w->cand[best];
        *cost = w->costs[best];
    }
    return HT_OK;
}

/* A candidate's first refinement: its fingers swept, then the palm step
 * alone. */
static ht_status sweep_and_step(ht_tracker *t, const tk_frame *fr, const ht_hand_shape *shape,
                                ht_pose *pose, double *cost, const sweep_room *w)
{
    const ht_status s = sweep_fingers(t, fr, shape, pose, cost, w);
    return s != HT_OK ? s : tk_fit_params(t, fr, pose, HT_PALM_TX, 6, cost);
}

/* A candidate's whole refinement: that, and the fingers swept again. */
static ht_status refine_candidate(ht_tracker *t, const tk_frame *fr, const ht_hand_shape *shape,
                                  ht_pose *pose, double *cost, const sweep_room *w)
{
    const ht_status s = sweep_and_step(t, fr, shape, pose, cost, w);
    return s != HT_OK ? s : sweep_fingers(t, fr, shape, pose, cost, w);
}

ht_status ht_initialize(ht_tracker *t, const uint16_t *depth_mm, ht_pose *pose,
                        ht_init_stats *stats)
{
    if (!t)
        return HT_ERR_INVALID_ARG;
    if (!depth_mm || !pose)
        return tk_fail(t, HT_ERR_INVALID_ARG, "ht_initialize: %s is NULL",
                       depth_mm ? "pose" : "depth_mm");
    const double t0 = ht_now_s();
    ht_status s = tk_ready(t);
    if (s != HT_OK)
        return s;
    ht_camera cam;
    ht_hand_shape shape;
    tk_camera(t, &cam);
    ht_tracker_get_shape(t, &shape);
    const size_t npix = (size_t)cam.width * (size_t)cam.height;
    uint16_t *hand = malloc(npix * sizeof *hand);
    ht_pose *hyp = malloc(N_HYP * sizeof *hyp);
    hm_geometry *geoms = malloc(N_HYP * sizeof *geoms);
    double *cost = malloc(N_HYP * sizeof *cost);
    tk_frame *f = NULL, *coarse = NULL;
    if (!hand || !hyp || !geoms || !cost) {
        s = tk_fail(t, HT_ERR_NO_MEMORY, "ht_initialize: out of memory");
        goto done;
    }
    /* 1. the hand in the whole frame */
    ht_segment_options so;
    tk_segment_options(t, &so);
    ht_segment_info info;
    char err[512];
    if ((s = ht_segment_hand(&cam, depth_mm, &so, hand, &info, err, sizeof err)) != HT_OK) {
        tk_fail(t, s, "ht_initialize: %s", err);
        goto done;
    }
    if ((s = tk_frame_make(t, HT_COST_FD, hand, NULL, &f)) != HT_OK ||
        (s = tk_frame_make_coarse(t, f, COARSE_STEP, &coarse)) != HT_OK)
        goto done;
    /* 2. the hypotheses, scored in batches: from both ends of the hand's
     * axis, or from the tip's end alone when the segmentation cut a forearm
     * off the other */
    const int ends =
        (double)info.forearm_pixels >= FOREARM_SHARE * (double)info.pixels ? 1 : N_ENDS;
    const size_t m = make_hypotheses(&info, ends, hyp);
    if ((s = score_poses(t, f, &shape, hyp, m, geoms, cost, "a hypothesis")) != HT_OK)
        goto done;
    /* 3. the best palms, each with its best finger set: first the best of
     * each end and side (a curled hand seen edge-on often scores better
     * the wrong way round), then the next best; each with its fingers
     * swept and the palm step alone, and the cheapest few of them with
     * their fingers swept again */
    ht_pose rp[N_CANDIDATES];
    double rc[N_CANDIDATES];
    int chosen[N_CANDIDATES];
    int nchosen = 0;
    const size_t per_group = m / ((size_t)ends * N_SIGNS);
    const int ncand = ends == 1 ? N_CANDIDATES_ONE_END : N_CANDIDATES;
    for (int r = 0; r < ncand; r++) {
        int best = -1;
        for (size_t k = 0; k < m; k++) {
            int taken = r < ends * N_SIGNS && k / per_group != (size_t)r;
            for (int q = 0; q < nchosen; q++)
                taken |= chosen[q] / N_FINGER_SETS == (int)k / N_FINGER_SETS;
            if (!taken && isfinite(cost[k]) && (best < 0 || cost[k] < cost[best]))
                best = (int)k;
        }
        if (best >= 0)
            chosen[nchosen++] = best;
    }
    if (nchosen == 0) {
        s = tk_fail(t, HT_ERR_NO_HAND, "ht_initialize: no hypothesis renders a pixel");
        goto done;
    }
    for (int q = 0; q < nchosen; q++) {
        rp[q] = hyp[chosen[q]];
        rc[q] = cost[chosen[q]];
    }
    const sweep_room sw = {hyp, geoms, cost}; /* the hypotheses are done with */
    for (int q = 0; q < nchosen; q++)
        if ((s = sweep_and_step(t, f, &shape, &rp[q], &rc[q], &sw)) != HT_OK)
            goto done;
    int second[N_CANDIDATES] = {0}; /* 1: one of the N_SECOND_SWEEP cheapest */
    for (int r = 0; r < N_SECOND_SWEEP && r < nchosen; r++) {
        int best = -1;
        for (int q = 0; q < nchosen; q++)
            if (!second[q] && (best < 0 || rc[q] < rc[best]))
                best = q;
        second[best] = 1;
    }
    int win = 0;
    for (int q = 0; q < nchosen; q++) {
        if (second[q] && (s = sweep_fingers(t, f, &shape, &rp[q], &rc[q], &sw)) != HT_OK)
            goto done;
        if (rc[q] < rc[win])
            win = q;
    }
    /* 4. the best of those refined by the tracker's palm and finger steps;
     * then the fingers swept once more, and refined again if that paid */
    ht_pose best_pose = rp[win];
    double best_cost = rc[win];
    if ((s = tk_fit_pose(t, f, &best_pose, &best_cost)) != HT_OK)
        goto done;
    ht_pose p = best_pose;
    double c = best_cost;
    if ((s = sweep_fingers(t, f, &shape, &p, &c, &sw)) != HT_OK)
        goto done;
    if (c < (1.0 - POLISH_GAIN) * best_cost) {
        if ((s = tk_fit_pose(t, f, &p, &c)) != HT_OK)
            goto done;
        if (c < best_cost) {
            best_cost = c;
            best_pose = p;
        }
    }
    /* 5. the winner turned about its palm's normal, scored as one batch
     * against the coarse frame; the best turn refined there as the
     * candidates were and fitted, then, if it comes near the winner there,
     * fitted against the frame itself, and kept if it costs less there */
    for (size_t k = 0; k < LEN(turns); k++) {
        hyp[k] = best_pose;
        turn_in_plane(&hyp[k], turns[k]);
    }
    if ((s = score_poses(t, coarse, &shape, hyp, LEN(turns), geoms, cost, "a turned palm")) !=
        HT_OK)
        goto done;
    const size_t bt = ht_argmin(cost, LEN(turns));
    p = hyp[bt];
    c = cost[bt];
    if (isfinite(c)) {
        hm_geometry g;
        double winner = HUGE_VAL; /* the winner's cost on the coarse frame */
        if ((s = refine_candidate(t, coarse, &shape, &p, &c, &sw)) != HT_OK ||
            (s = tk_fit_pose(t, coarse, &p, &c)) != HT_OK ||
            (s = score_poses(t, coarse, &shape, &best_pose, 1, &g, &winner, "the winner")) !=
                HT_OK)
            goto done;
        if (c <= (1.0 + TURN_GATE) * winner) {
            if ((s = tk_fit_pose(t, f, &p, &c)) != HT_OK)
                goto done;
            if (c < best_cost) {
                best_cost = c;
                best_pose = p;
            }
        }
    }
    *pose = best_pose;
    if (stats) {
        stats->hand_pixels = info.pixels;
        stats->hypotheses = m;
        stats->refined = (size_t)nchosen;
        stats->cost = best_cost;
        stats->time_s = ht_now_s() - t0;
    }
    s = HT_OK;
done:
    tk_frame_destroy(coarse); /* it borrows f's volume */
    tk_frame_destroy(f);
    free(hand);
    free(hyp);
    free(geoms);
    free(cost);
    return s;
}
