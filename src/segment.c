/* Hand segmentation in a whole scene (hand, arm, body, objects), without a
 * prior pose: see handtrack.h, ht_segment_hand(). The steps:
 *   1. blobs: 4-connected pixels within the depth range whose depths differ
 *      by less than step_mm;
 *   2. the hand's blob: the nearest (10th percentile of depth) of those
 *      with at least min_area_mm2 of surface; a blob larger than a hand and
 *      forearm (the arm joins the body) is cut to its piece within near_mm
 *      of its nearest points;
 *   3. pieces of the hand that a depth step cut off (a finger crossing in
 *      front of the others): smaller blobs with a pixel within merge_mm in
 *      3D of a hand pixel;
 *   4. the forearm cut: the blob's principal axis; the hand's end is the
 *      one that does not touch the image border when the other does (the
 *      arm leaves the image), else the nearer end when the two ends'
 *      depths differ by more than 30 mm, else the end farther from the
 *      border;
 *      from the tip, the blob's width across the axis in 10 mm slices: the
 *      wrist is the first slice past 100 mm as narrow as 1.25 times the
 *      forearm (the median width from 230 mm on), and forearm_keep_mm
 *      beyond it is kept.
 * Every length is in mm, measured on the back-projected points. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "handtrack.h"
#include "pointcloud.h"
#include "util.h"

/* An end of the blob touches the image border when one of its pixels is
 * this close to it (pixels). */
#define BORDER_PX 2

void ht_segment_options_default(ht_segment_options *o)
{
    if (!o)
        return;
    o->depth_min_mm = 100.0;
    o->depth_max_mm = 2000.0;
    o->step_mm = 20.0;
    o->min_area_mm2 = 3000.0;
    o->max_area_mm2 = 60000.0;
    o->max_extent_mm = 500.0;
    o->near_mm = 150.0;
    o->merge_mm = 30.0;
    o->forearm_keep_mm = 45.0;
}

/* ---- small helpers ------------------------------------------------------ */

static int cmp_float(const void *a, const void *b)
{
    const float x = *(const float *)a, y = *(const float *)b;
    return x < y ? -1 : x > y;
}

/* The q-quantile (0..1) of v[0..n-1] (sorts v). */
static float quantile(float *v, size_t n, double q)
{
    qsort(v, n, sizeof *v, cmp_float);
    size_t i = (size_t)(q * (double)(n - 1) + 0.5);
    return v[i < n ? i : n - 1];
}

/* Eigen-decomposition of a symmetric 3x3 matrix by Jacobi rotations: the
 * columns of vec are the eigenvectors, val the eigenvalues, sorted from the
 * largest. */
static void eigen3(double a_in[3][3], double val[3], double vec[3][3])
{
    double a[3][3], v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    memcpy(a, a_in, sizeof a);
    for (int sweep = 0; sweep < 50; sweep++) {
        const double off = fabs(a[0][1]) + fabs(a[0][2]) + fabs(a[1][2]);
        if (off < 1e-12 * (fabs(a[0][0]) + fabs(a[1][1]) + fabs(a[2][2]) + 1e-300))
            break;
        for (int p = 0; p < 2; p++)
            for (int q = p + 1; q < 3; q++) {
                if (a[p][q] == 0)
                    continue;
                const double th = 0.5 * (a[q][q] - a[p][p]) / a[p][q];
                const double t = (th >= 0 ? 1 : -1) / (fabs(th) + sqrt(th * th + 1));
                const double c = 1 / sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < 3; k++) { /* a = J^T a J */
                    const double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < 3; k++) {
                    const double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for (int k = 0; k < 3; k++) {
                    const double vkp = v[k][p], vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq;
                    v[k][q] = s * vkp + c * vkq;
                }
            }
    }
    int order[3] = {0, 1, 2};
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (a[order[j]][order[j]] > a[order[i]][order[i]]) {
                int t = order[i];
                order[i] = order[j];
                order[j] = t;
            }
    for (int i = 0; i < 3; i++) {
        val[i] = a[order[i]][order[i]];
        for (int k = 0; k < 3; k++)
            vec[k][i] = v[k][order[i]];
    }
}

/* ---- the frame's blobs --------------------------------------------------- */

typedef struct seg {
    const ht_camera *cam;
    const uint16_t *depth;
    const ht_segment_options *o;
    int w, h;
    int32_t *label;  /* per pixel: blob, or -1 */
    int32_t *queue;  /* pixel indices, w * h */
    float *scratch;  /* w * h floats */
    int32_t n;       /* blobs */
} seg;

static int in_range(const seg *s, size_t i, const uint8_t *allowed)
{
    const double z = s->depth[i];
    return z > 0 && z >= s->o->depth_min_mm &&
           (s->o->depth_max_mm <= 0 || z <= s->o->depth_max_mm) && (!allowed || allowed[i]);
}

/* Labels the 4-connected blobs of the pixels in range (and allowed, when
 * given) whose neighbours' depths differ by less than step_mm. */
static void label_blobs(seg *s, const uint8_t *allowed)
{
    const size_t npix = (size_t)s->w * (size_t)s->h;
    for (size_t i = 0; i < npix; i++)
        s->label[i] = -1;
    s->n = 0;
    for (size_t start = 0; start < npix; start++) {
        if (s->label[start] >= 0 || !in_range(s, start, allowed))
            continue;
        size_t head = 0, tail = 0;
        s->queue[tail++] = (int32_t)start;
        s->label[start] = s->n;
        while (head < tail) {
            const int32_t i = s->queue[head++];
            const int x = i % s->w, y = i / s->w;
            const int32_t nb[4] = {x > 0 ? i - 1 : -1, x + 1 < s->w ? i + 1 : -1,
                                   y > 0 ? i - s->w : -1, y + 1 < s->h ? i + s->w : -1};
            for (int k = 0; k < 4; k++) {
                const int32_t j = nb[k];
                if (j < 0 || s->label[j] >= 0 || !in_range(s, (size_t)j, allowed))
                    continue;
                if (fabs((double)s->depth[j] - (double)s->depth[i]) >= s->o->step_mm)
                    continue;
                s->label[j] = s->n;
                s->queue[tail++] = j;
            }
        }
        s->n++;
    }
}

static void point_of(const seg *s, size_t i, double p[3])
{
    const double z = s->depth[i];
    const int x = (int)(i % (size_t)s->w), y = (int)(i / (size_t)s->w);
    pc_back_project(s->cam, x, y, z, p);
}

/* Per blob: pixel count, surface (mm^2: a pixel at depth z covers
 * z^2 / (fx fy)). */
typedef struct blob {
    size_t count;
    double area;
    float z10;
} blob;

/* The blobs' counts, areas and depth 10th percentiles (for those with at
 * least min_area), and the nearest such blob; -1 when there is none. */
static int32_t nearest_blob(seg *s, blob *b)
{
    const size_t npix = (size_t)s->w * (size_t)s->h;
    for (int32_t c = 0; c < s->n; c++)
        b[c] = (blob){0, 0, INFINITY};
    for (size_t i = 0; i < npix; i++) {
        const int32_t c = s->label[i];
        if (c < 0)
            continue;
        const double z = s->depth[i];
        b[c].count++;
        b[c].area += z * z / (s->cam->fx * s->cam->fy);
    }
    int32_t best = -1;
    for (int32_t c = 0; c < s->n; c++) {
        if (b[c].area < s->o->min_area_mm2)
            continue;
        size_t k = 0;
        for (size_t i = 0; i < npix; i++)
            if (s->label[i] == c)
                s->scratch[k++] = (float)s->depth[i];
        b[c].z10 = quantile(s->scratch, k, 0.10);
        if (best < 0 || b[c].z10 < b[best].z10)
            best = c;
    }
    return best;
}

/* The blob's principal axes: the centroid, the axes (columns, longest
 * first) and the points' extent along the first. */
static void blob_axes(const seg *s, const uint8_t *in, double c[3], double ax[3][3],
                      double *extent)
{
    const size_t npix = (size_t)s->w * (size_t)s->h;
    double sum[3] = {0, 0, 0}, cov[3][3] = {{0}};
    size_t n = 0;
    for (size_t i = 0; i < npix; i++)
        if (in[i]) {
            double p[3];
            point_of(s, i, p);
            for (int k = 0; k < 3; k++)
                sum[k] += p[k];
            n++;
        }
    for (int k = 0; k < 3; k++)
        c[k] = sum[k] / (double)n;
    for (size_t i = 0; i < npix; i++)
        if (in[i]) {
            double p[3];
            point_of(s, i, p);
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++)
                    cov[a][b] += (p[a] - c[a]) * (p[b] - c[b]);
        }
    double val[3];
    eigen3(cov, val, ax);
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < npix; i++)
        if (in[i]) {
            double p[3];
            point_of(s, i, p);
            const double t = (p[0] - c[0]) * ax[0][0] + (p[1] - c[1]) * ax[1][0] +
                             (p[2] - c[2]) * ax[2][0];
            lo = fmin(lo, t);
            hi = fmax(hi, t);
        }
    *extent = hi - lo;
}



/* ---- the public call ----------------------------------------------------- */

ht_status ht_segment_hand(const ht_camera *cam, const uint16_t *depth_mm,
                          const ht_segment_options *opt, uint16_t *hand_mm,
                          ht_segment_info *info, char *err, size_t err_len)
{
    ht_segment_options def;
    ht_segment_options_default(&def);
    const ht_segment_options *o = opt ? opt : &def;
    ht_status st = ht_camera_check(cam, err, err_len);
    if (st != HT_OK)
        return st;
    if (!depth_mm || !hand_mm)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "ht_segment_hand: %s is NULL",
                       depth_mm ? "hand_mm" : "depth_mm");
    const double pos[] = {o->step_mm, o->min_area_mm2, o->max_area_mm2, o->max_extent_mm,
                          o->near_mm, o->merge_mm};
    for (size_t k = 0; k < sizeof pos / sizeof pos[0]; k++)
        if (!isfinite(pos[k]) || !(pos[k] > 0))
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "ht_segment_hand: options must be finite and > 0 (step, areas, "
                           "extent, near, merge)");
    if (!isfinite(o->forearm_keep_mm) || o->forearm_keep_mm < 0 || !isfinite(o->depth_min_mm) ||
        !isfinite(o->depth_max_mm) || o->depth_min_mm < 0 ||
        (o->depth_max_mm > 0 && o->depth_max_mm < o->depth_min_mm))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "ht_segment_hand: forearm_keep_mm must be >= 0 and the depth range a "
                       "range");
    if (info)
        memset(info, 0, sizeof *info);
    const size_t npix = (size_t)cam->width * (size_t)cam->height;
    seg s = {cam, depth_mm, o, cam->width, cam->height, NULL, NULL, NULL, 0};
    s.label = malloc(npix * sizeof *s.label);
    s.queue = malloc(npix * sizeof *s.queue);
    s.scratch = malloc(npix * sizeof *s.scratch);
    uint8_t *in = calloc(npix, 1);
    blob *b = malloc(npix * sizeof *b); /* at most one blob a pixel */
    float *t = malloc(npix * sizeof *t), *across = malloc(npix * sizeof *across);
    if (!s.label || !s.queue || !s.scratch || !in || !b || !t || !across) {
        st = ht_fail(err, err_len, HT_ERR_NO_MEMORY, "ht_segment_hand: out of memory");
        goto done;
    }
    memset(hand_mm, 0, npix * sizeof *hand_mm);

    /* 1.-2. the nearest blob large enough for a hand */
    label_blobs(&s, NULL);
    int32_t best = nearest_blob(&s, b);
    if (best < 0) {
        st = ht_fail(err, err_len, HT_ERR_NO_HAND,
                     "no blob of %g mm^2 or more within %g..%g mm: no hand in view",
                     o->min_area_mm2, o->depth_min_mm, o->depth_max_mm);
        goto done;
    }
    for (size_t i = 0; i < npix; i++)
        in[i] = s.label[i] == best;
    double c[3], ax[3][3], extent;
    blob_axes(&s, in, c, ax, &extent);
    if (b[best].area > o->max_area_mm2 || extent > o->max_extent_mm) {
        /* the arm joins the body: its part nearest to the camera */
        size_t k = 0;
        for (size_t i = 0; i < npix; i++)
            if (in[i])
                s.scratch[k++] = (float)depth_mm[i];
        const double znear = quantile(s.scratch, k, 0.01);
        for (size_t i = 0; i < npix; i++)
            in[i] = in[i] && depth_mm[i] <= znear + o->near_mm;
        label_blobs(&s, in);
        best = nearest_blob(&s, b);
        if (best < 0) {
            st = ht_fail(err, err_len, HT_ERR_NO_HAND,
                         "the nearest blob's part within %g mm of its nearest points is "
                         "under %g mm^2: no hand in view", o->near_mm, o->min_area_mm2);
            goto done;
        }
        /* the blobs outside the piece are relabelled from the whole frame
         * for the merge below */
        for (size_t i = 0; i < npix; i++)
            in[i] = s.label[i] == best;
        label_blobs(&s, NULL);
        for (int32_t q = 0; q < s.n; q++)
            b[q].count = 0;
        for (size_t i = 0; i < npix; i++)
            if (s.label[i] >= 0)
                b[s.label[i]].count++;
    }
    /* 3. pieces cut off by a depth step: blobs (not the hand's own, at most
     * a fifth of its size) with a pixel beside the hand within merge_mm */
    size_t hand_n = 0;
    for (size_t i = 0; i < npix; i++)
        hand_n += in[i];
    {
        uint8_t *merge = calloc((size_t)s.n, 1);
        if (!merge) {
            st = ht_fail(err, err_len, HT_ERR_NO_MEMORY, "ht_segment_hand: out of memory");
            goto done;
        }
        for (size_t i = 0; i < npix; i++) {
            const int32_t q = s.label[i];
            if (q < 0 || in[i] || merge[q] || b[q].count * 5 > hand_n)
                continue;
            const int x = (int)(i % (size_t)s.w), y = (int)(i / (size_t)s.w);
            double p[3];
            point_of(&s, i, p);
            /* the pixels that can lie within merge_mm: merge_mm at this
             * depth, in pixels (at most 24) */
            int r = (int)ceil(o->merge_mm * cam->fx / p[2]);
            r = r < 1 ? 1 : r > 24 ? 24 : r;
            for (int dy = -r; dy <= r && !merge[q]; dy++)
                for (int dx = -r; dx <= r && !merge[q]; dx++) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= s.w || yy >= s.h)
                        continue;
                    const size_t j = (size_t)yy * (size_t)s.w + (size_t)xx;
                    if (!in[j])
                        continue;
                    double r[3];
                    point_of(&s, j, r);
                    const double d2 = (p[0] - r[0]) * (p[0] - r[0]) +
                                      (p[1] - r[1]) * (p[1] - r[1]) +
                                      (p[2] - r[2]) * (p[2] - r[2]);
                    if (d2 < o->merge_mm * o->merge_mm)
                        merge[q] = 1;
                }
        }
        for (size_t i = 0; i < npix; i++)
            if (s.label[i] >= 0 && merge[s.label[i]] && !in[i])
                in[i] = 2; /* merged */
        free(merge);
    }
    /* 4. the axis, the hand's end, the width profile, the wrist */
    blob_axes(&s, in, c, ax, &extent);
    size_t n = 0;
    for (size_t i = 0; i < npix; i++)
        if (in[i]) {
            double p[3];
            point_of(&s, i, p);
            double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
            t[n] = (float)(d[0] * ax[0][0] + d[1] * ax[1][0] + d[2] * ax[2][0]);
            /* across the axis, in the blob's plane (second axis) */
            across[n] = (float)(d[0] * ax[0][1] + d[1] * ax[1][1] + d[2] * ax[2][1]);
            n++;
        }
    memcpy(s.scratch, t, n * sizeof *t);
    const float t10 = quantile(s.scratch, n, 0.10), t90 = s.scratch[(size_t)(0.90 * (n - 1) + 0.5)];
    double zlo = 0, zhi = 0;
    size_t nlo = 0, nhi = 0;
    int blo = s.w + s.h, bhi = s.w + s.h;
    n = 0;
    for (size_t i = 0; i < npix; i++)
        if (in[i]) {
            const int x = (int)(i % (size_t)s.w), y = (int)(i / (size_t)s.w);
            int bd = x < y ? x : y;
            bd = bd < s.w - 1 - x ? bd : s.w - 1 - x;
            bd = bd < s.h - 1 - y ? bd : s.h - 1 - y;
            if (t[n] <= t10) {
                zlo += depth_mm[i];
                nlo++;
                blo = bd < blo ? bd : blo;
            }
            if (t[n] >= t90) {
                zhi += depth_mm[i];
                nhi++;
                bhi = bd < bhi ? bd : bhi;
            }
            n++;
        }
    const double dz = zhi / (double)(nhi ? nhi : 1) - zlo / (double)(nlo ? nlo : 1);
    /* the hand at the low end of t: flip so that the hand is at +t. An arm
     * that comes towards the camera is the blob's nearer end, so the border
     * decides first where it can */
    const int touch_lo = blo <= BORDER_PX, touch_hi = bhi <= BORDER_PX;
    const int hand_low = touch_lo != touch_hi ? touch_hi : fabs(dz) > 30.0 ? dz > 0 : blo > bhi;
    const double sign = hand_low ? -1.0 : 1.0;
    double tip = -INFINITY;
    for (size_t k = 0; k < n; k++) {
        t[k] = (float)(sign * t[k]);
        tip = fmax(tip, t[k]);
    }
    /* widths of 10 mm slices from the tip */
    enum { SLICE_MM = 10, MAX_SLICES = 400 };
    float lo[MAX_SLICES], hi[MAX_SLICES];
    int cnt[MAX_SLICES];
    for (int k = 0; k < MAX_SLICES; k++) {
        lo[k] = INFINITY;
        hi[k] = -INFINITY;
        cnt[k] = 0;
    }
    int nslices = 0;
    for (size_t k = 0; k < n; k++) {
        const double dist = tip - t[k];
        const int sl = (int)(dist / SLICE_MM);
        if (sl < 0 || sl >= MAX_SLICES)
            continue;
        lo[sl] = fminf(lo[sl], across[k]);
        hi[sl] = fmaxf(hi[sl], across[k]);
        cnt[sl]++;
        if (sl + 1 > nslices)
            nslices = sl + 1;
    }
    float width[MAX_SLICES], far_w[MAX_SLICES];
    int nfar = 0;
    double narrowest = INFINITY;
    for (int k = 0; k < nslices; k++) {
        width[k] = cnt[k] > 5 ? hi[k] - lo[k] : NAN;
        const double centre = (k + 0.5) * SLICE_MM;
        if (isnan(width[k]))
            continue;
        if (centre >= 230)
            far_w[nfar++] = width[k];
        if (centre >= 100)
            narrowest = fmin(narrowest, width[k]);
    }
    const double forearm = nfar >= 2 ? quantile(far_w, (size_t)nfar, 0.5) : narrowest;
    double cut = INFINITY, wrist = NAN;
    if (isfinite(forearm))
        for (int k = 0; k < nslices; k++) {
            const double centre = (k + 0.5) * SLICE_MM;
            if (centre >= 100 && !isnan(width[k]) && width[k] < 1.25 * forearm) {
                wrist = centre;
                cut = centre + o->forearm_keep_mm;
                break;
            }
        }
    size_t kept = 0, cut_off = 0;
    double sum[3] = {0, 0, 0}, length = 0;
    n = 0;
    for (size_t i = 0; i < npix; i++)
        if (in[i]) {
            if (tip - t[n] <= cut) {
                hand_mm[i] = depth_mm[i];
                double p[3];
                point_of(&s, i, p);
                for (int k = 0; k < 3; k++)
                    sum[k] += p[k];
                length = fmax(length, tip - t[n]);
                kept++;
            } else {
                in[i] = 0;
                cut_off++;
            }
            n++;
        }
    if (info) {
        /* the hand's own axes and tip (a forearm cut off pulled the blob's
         * aside), the same way round; the length and the wrist stay
         * measured along the blob's axis, where the cut was made */
        double axis[3] = {sign * ax[0][0], sign * ax[1][0], sign * ax[2][0]};
        double normal[3] = {ax[0][2], ax[1][2], ax[2][2]};
        if (cut_off && kept > 3) {
            double hc[3], hax[3][3], hext;
            blob_axes(&s, in, hc, hax, &hext);
            const double d = hax[0][0] * axis[0] + hax[1][0] * axis[1] + hax[2][0] * axis[2];
            double hi_t = -INFINITY;
            for (int k = 0; k < 3; k++) {
                axis[k] = (d < 0 ? -1.0 : 1.0) * hax[k][0];
                normal[k] = hax[k][2];
                c[k] = hc[k];
            }
            for (size_t i = 0; i < npix; i++)
                if (in[i]) {
                    double p[3];
                    point_of(&s, i, p);
                    const double tt = (p[0] - c[0]) * axis[0] + (p[1] - c[1]) * axis[1] +
                                      (p[2] - c[2]) * axis[2];
                    hi_t = fmax(hi_t, tt);
                }
            tip = hi_t;
        }
        info->pixels = kept;
        for (int k = 0; k < 3; k++) {
            info->centroid_mm[k] = sum[k] / (double)(kept ? kept : 1);
            info->axis[k] = axis[k];
            info->normal[k] = normal[k];
        }
        info->length_mm = length;
        info->wrist_mm = wrist;
        info->forearm_pixels = cut_off;
        for (int k = 0; k < 3; k++)
            info->tip_mm[k] = c[k] + axis[k] * tip;
    }
    st = HT_OK;
done:
    free(s.label);
    free(s.queue);
    free(s.scratch);
    free(in);
    free(b);
    free(t);
    free(across);
    return st;
}
