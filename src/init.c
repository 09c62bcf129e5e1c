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
 * end, and the other: a hand seen without its forearm has no telling end),
 * its z axis (the back of the hand) either way along the blob's normal and
 * turned by -0.4, 0, 0.4 rad about the axis, the palm's centre 110, 135 or
 * 160 mm from the tip along the axis and 10 mm behind the surface; each
 * with every finger set. */
enum { N_ENDS = 2, N_SIGNS = 2, N_ROLLS = 3, N_DISTS = 3 };
#define N_HYP (N_ENDS * N_SIGNS * N_ROLLS * N_DISTS * N_FINGER_SETS)

static size_t make_hypotheses(const ht_segment_info *info, ht_pose *out)
{
    static const double rolls[N_ROLLS] = {-0.4, 0.0, 0.4}, dists[N_DISTS] = {110, 135, 160};
    size_t m = 0;
    for (int end = 0; end < N_ENDS; end++) {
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
    for (int sg = 0; sg < N_SIGNS; sg++)
        for (int ro = 0; ro < N_ROLLS; ro++) {
            double ey[3] = {-ax[0], -ax[1], -ax[2]}, ez0[3], ez[3], ex[3];
            for (int k = 0; k < 3; k++)
                ez0[k] = sg ? -n[k] : n[k];
            turn(ez0, ey, rolls[ro], ez);
            cross(ey, ez, ex);
            const double r[3][3] = {{ex[0], ey[0], ez[0]}, {ex[1], ey[1], ez[1]},
                                    {ex[2], ey[2], ez[2]}};
            double rv[3];
            rotvec_of(r, rv);
            for (int di = 0; di < N_DISTS; di++)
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
    return m;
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
    ht_options opt;
    ht_hand_shape shape;
    tk_camera(t, &cam);
    tk_options(t, &opt);
    ht_tracker_get_shape(t, &shape);
    const size_t npix = (size_t)cam.width * (size_t)cam.height;
    uint16_t *hand = malloc(npix * sizeof *hand);
    ht_pose *hyp = malloc(N_HYP * sizeof *hyp);
    hm_geometry *geoms = malloc(N_HYP * sizeof *geoms);
    double *cost = malloc(N_HYP * sizeof *cost);
    tk_frame *f = NULL;
    if (!hand || !hyp || !geoms || !cost) {
        s = tk_fail(t, HT_ERR_NO_MEMORY, "ht_initialize: out of memory");
        goto done;
    }
    /* 1. the hand in the whole frame */
    ht_segment_options so;
    ht_segment_options_default(&so);
    so.depth_min_mm = opt.depth_min_mm;
    so.depth_max_mm = opt.depth_max_mm;
    ht_segment_info info;
    char err[512];
    if ((s = ht_segment_hand(&cam, depth_mm, &so, hand, &info, err, sizeof err)) != HT_OK) {
        tk_fail(t, s, "ht_initialize: %s", err);
        goto done;
    }
    if ((s = tk_frame_make(t, HT_COST_FD, hand, NULL, &f)) != HT_OK)
        goto done;
    /* 2. the hypotheses, scored in batches */
    const size_t m = make_hypotheses(&info, hyp);
    for (size_t k = 0; k < m; k++)
        if ((s = hm_geometry_of(&shape, &hyp[k], &geoms[k])) != HT_OK) {
            tk_fail(t, s, "ht_initialize: a hypothesis has no geometry");
            goto done;
        }
    if ((s = tk_score(t, f, geoms, m, cost)) != HT_OK)
        goto done;
    /* 3. the best few, refined by the palm and finger steps (twice) */
    enum { REFINE = 3 };
    int chosen[REFINE];
    int nchosen = 0;
    for (int r = 0; r < REFINE; r++) {
        int best = -1;
        for (size_t k = 0; k < m; k++) {
            int taken = 0;
            for (int q = 0; q < nchosen; q++)
                taken |= chosen[q] == (int)k;
            if (!taken && isfinite(cost[k]) && (best < 0 || cost[k] < cost[best]))
                best = (int)k;
        }
        if (best < 0)
            break;
        chosen[nchosen++] = best;
    }
    if (nchosen == 0) {
        s = tk_fail(t, HT_ERR_NO_HAND, "ht_initialize: no hypothesis renders a pixel");
        goto done;
    }
    double best_cost = INFINITY;
    ht_pose best_pose = hyp[chosen[0]];
    for (int q = 0; q < nchosen; q++) {
        ht_pose p = hyp[chosen[q]];
        double c = INFINITY;
        if ((s = tk_fit_pose(t, f, &p, &c)) != HT_OK)
            goto done;
        if (c < best_cost) {
            best_cost = c;
            best_pose = p;
        }
    }
    /* the winner once more, from where it ended */
    if ((s = tk_fit_pose(t, f, &best_pose, &best_cost)) != HT_OK)
        goto done;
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
    tk_frame_destroy(f);
    free(hand);
    free(hyp);
    free(geoms);
    free(cost);
    return s;
}
