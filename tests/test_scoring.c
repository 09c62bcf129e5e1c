/* Tests of scoring in the ray caster (render.h's rd_score(), through
 * cost.h's cost_eval_poses()): the OpenCL renderer, made in the cost
 * stage's context, looks its hits up in the distance volume and reduces
 * them on the device, with no depth tile. Its costs must be those of the
 * long way, render then cost: the depth tiles of the same renderer scored
 * by the plain-C reference (cost_ref.c, double accumulation) on a volume
 * that the C backend built from the same points. Counts equal exactly;
 * sums to float rounding (the per-pixel values are the same float
 * operations, summed in another order).
 *
 * The observation is a hand rendered by the same renderer; the batches are
 * hand poses around it: a sweep of one finger (most primitives shared: the
 * base tile), palm moves (none shared), in the ROI that covers them and in
 * one cut so that the hands cross its right and bottom edges (the blocks
 * there hold lanes outside the ROI). */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "cost.h"
#include "util.h"
#include "volume.h"

enum { FB = 1024, N = 14 };

typedef struct fixture {
    clx_ctx *cl;
    rd_renderer *rd;    /* the ray caster in cl */
    ht_camera cam;
    uint16_t *obs;      /* the observed depth, camera size */
    float *pts;
    size_t npts;
    vol_ctx *vol_cl, *vol_c;
    cost_ctx *ctx_cl, *ctx_c;
    cost_depth dep_cl, dep_c;
    cost_volume cv_cl, cv_c;
    ht_hand_shape shape; /* the default hand, every batch's */
    hm_geometry g[N];
} fixture;

static ht_pose observed_pose(void)
{
    ht_pose p;
    ht_pose_default(&p);
    p.p[HT_PALM_RX] = 0.3;
    p.p[HT_PALM_RZ] = 0.2;
    p.p[HT_FINGER_PARAM(HT_MIDDLE) + 2] = 0.5;
    return p;
}

/* Poses 0-7: the index finger swept (palm and other fingers as observed);
 * 8-13: the palm moved by up to 12 mm and 0.15 rad, fingers bent. */
static void batch(const ht_hand_shape *shape, hm_geometry *g)
{
    uint64_t seed = 99;
    for (int k = 0; k < N; k++) {
        ht_pose p = observed_pose();
        const int q = HT_FINGER_PARAM(HT_INDEX);
        if (k < 8) {
            p.p[q + 0] = 0.12 * k;
            p.p[q + 2] = 0.15 * k;
        } else {
            for (int i = 0; i < HT_POSE_DOF; i++) {
                seed = seed * 6364136223846793005ull + 1442695040888963407ull;
                const double u = (double)(seed >> 11) / 9007199254740992.0 - 0.5;
                p.p[i] += i < 3 ? 24 * u : i < 6 ? 0.3 * u : 0.6 * u;
            }
        }
        assert_int_equal(HT_OK, hm_geometry_of(shape, &p, &g[k]));
    }
}

static int setup(void **state)
{
    static fixture fx;
    memset(&fx, 0, sizeof fx);
    *state = &fx;
    char err[2048] = "";
    if (clx_create(NULL, &fx.cl, err, sizeof err) != HT_OK) {
        print_message("      no OpenCL device: %s\n", err);
        return 0;
    }
    ht_camera_default(&fx.cam);
    const ht_camera *cam = &fx.cam;
    assert_int_equal(HT_OK, rd_create_in("opencl", fx.cl, FB, FB, &fx.rd, err, sizeof err));
    /* the observation: the hand rendered over the whole image, in mm */
    ht_hand_shape_default(&fx.shape);
    const ht_pose p0 = observed_pose();
    hm_geometry g0;
    assert_int_equal(HT_OK, hm_geometry_of(&fx.shape, &p0, &g0));
    const rd_roi full = {0, 0, cam->width, cam->height};
    rd_layout l;
    assert_int_equal(HT_OK, rd_layout_for(fx.rd, &full, 1, &l, err, sizeof err));
    float *z = ht_aligned_alloc(128, l.floats * sizeof *z);
    assert_non_null(z);
    assert_int_equal(HT_OK, rd_render(fx.rd, cam, &full, &g0, 1, z, err, sizeof err));
    const size_t px = (size_t)cam->width * (size_t)cam->height;
    fx.obs = malloc(px * sizeof *fx.obs);
    fx.pts = malloc(3 * px * sizeof *fx.pts);
    assert_non_null(fx.obs);
    assert_non_null(fx.pts);
    for (size_t i = 0; i < px; i++)
        fx.obs[i] = z[i] > 0 ? (uint16_t)lrintf(z[i]) : 0;
    ht_aligned_free(z);
    assert_int_equal(HT_OK, ht_depth_to_points(cam, fx.obs, 1, 0, fx.pts, px, &fx.npts));
    assert_true(fx.npts > 2000);
    /* the same volume on both backends: the device's for scoring, the
     * host's for the C reference */
    vol_grid grid;
    assert_int_equal(HT_OK, vol_create(fx.cl, &fx.vol_cl, err, sizeof err));
    assert_int_equal(HT_OK, vol_create(NULL, &fx.vol_c, err, sizeof err));
    assert_int_equal(HT_OK, vol_build(fx.vol_cl, fx.pts, fx.npts, NULL, &grid, err, sizeof err));
    assert_int_equal(HT_OK, vol_build(fx.vol_c, fx.pts, fx.npts, NULL, &grid, err, sizeof err));
    cost_volume_from(fx.vol_cl, &fx.cv_cl);
    cost_volume_from(fx.vol_c, &fx.cv_c);
    assert_non_null(fx.cv_cl.device);
    assert_non_null(fx.cv_c.host);
    assert_int_equal(HT_OK, cost_create(fx.cl, N, (size_t)FB * FB, &fx.ctx_cl, err, sizeof err));
    assert_int_equal(HT_OK, cost_create(NULL, N, (size_t)FB * FB, &fx.ctx_c, err, sizeof err));
    assert_int_equal(HT_OK, cost_depth_make(fx.ctx_cl, cam, fx.obs, &fx.dep_cl, err, sizeof err));
    assert_int_equal(HT_OK, cost_depth_make(fx.ctx_c, cam, fx.obs, &fx.dep_c, err, sizeof err));
    batch(&fx.shape, fx.g);
    return 0;
}

static int teardown(void **state)
{
    fixture *fx = *state;
    cost_depth_release(&fx->dep_cl);
    cost_depth_release(&fx->dep_c);
    cost_destroy(fx->ctx_cl);
    cost_destroy(fx->ctx_c);
    vol_destroy(fx->vol_cl);
    vol_destroy(fx->vol_c);
    rd_destroy(fx->rd); /* before the context it borrows */
    clx_destroy(fx->cl);
    free(fx->obs);
    free(fx->pts);
    return 0;
}

/* The ROIs of the batch's first n poses: the one that covers them, and the
 * same cut to about two thirds of its width and height, 16 k + 9 columns
 * and 4 k + 3 rows (the ray caster's blocks are 16 x 4 pixels), so that
 * the hands cross its right and bottom edges inside a block. */
static void rois(const fixture *fx, size_t n, rd_roi out[2])
{
    rd_roi_covering(&fx->cam, fx->g, n, &out[0]);
    out[1] = out[0];
    out[1].w = 2 * out[0].w / 3 / 16 * 16 + 9;
    out[1].h = 2 * out[0].h / 3 / 4 * 4 + 3;
    assert_true(out[1].w < out[0].w && out[1].h < out[0].h);
}

/* The long way for the same batch: the renderer's depth tiles of the n
 * poses g over roi, scored by the C reference into fr (its sums, counts
 * and data sums then in cost_last_*(fx->ctx_c)). */
static void c_reference(fixture *fx, ht_cost kind, const rd_roi *roi, const hm_geometry *g,
                        size_t n, double *fr)
{
    char err[2048] = "";
    const cost_observation o_c = {&fx->cv_c, NULL, fx->obs, &fx->dep_c};
    float *tiles = NULL;
    rd_layout lay;
    assert_int_equal(HT_OK, cost_tiles_acquire(fx->ctx_c, &tiles, err, sizeof err));
    assert_int_equal(HT_OK, rd_layout_for(fx->rd, roi, n, &lay, err, sizeof err));
    assert_int_equal(HT_OK, rd_render(fx->rd, &fx->cam, roi, g, n, tiles, err, sizeof err));
    const cost_batch b = {&fx->cam, *roi, lay, tiles, n};
    assert_int_equal(HT_OK, cost_eval(fx->ctx_c, kind, &o_c, &b, fr, err, sizeof err));
}

static const ht_cost KINDS[] = {HT_COST_F_NEAREST, HT_COST_F_TRILINEAR, HT_COST_FD,
                                HT_COST_SILHOUETTE};

static void test_scored_costs_equal_render_then_the_c_reference(void **state)
{
    fixture *fx = *state;
    if (!fx->cl)
        skip();
    char err[2048] = "";
    assert_true(rd_can_score(fx->rd, fx->cl));
    const cost_observation o_cl = {&fx->cv_cl, NULL, fx->obs, &fx->dep_cl};
    int checked = 0;
    for (int pass = 0; pass < 2; pass++) {
        /* the sweep alone (shared primitives: a base tile), then all */
        const size_t n = pass ? N : 8;
        rd_roi roi[2];
        rois(fx, n, roi);
        for (int ri = 0; ri < 2; ri++)
            for (size_t ki = 0; ki < sizeof KINDS / sizeof KINDS[0]; ki++) {
                const ht_cost kind = KINDS[ki];
                double fs[N], fr[N];
                int scored = 0;
                assert_int_equal(HT_OK, cost_eval_poses(fx->ctx_cl, fx->rd, kind, &o_cl,
                                                        &fx->cam, &roi[ri], fx->g, n, fs, NULL,
                                                        &scored, err, sizeof err));
                assert_int_equal(1, scored);
                /* the sweep differs from its most common pose in one
                 * finger: differences (with the palm moves, whichever
                 * the backend chooses) */
                if (pass == 0)
                    assert_int_equal(1, rd_scored_as_differences(fx->rd));
                long cs[N];
                double ss[N], ds[N];
                if (kind != HT_COST_SILHOUETTE) {
                    memcpy(cs, cost_last_counts(fx->ctx_cl), n * sizeof *cs);
                    memcpy(ss, cost_last_sums(fx->ctx_cl), n * sizeof *ss);
                    if (kind == HT_COST_FD)
                        memcpy(ds, cost_last_data_sums(fx->ctx_cl), n * sizeof *ds);
                }
                c_reference(fx, kind, &roi[ri], fx->g, n, fr); /* the long way */
                for (size_t k = 0; k < n; k++) {
                    if (kind == HT_COST_SILHOUETTE) {
                        /* integer counts into the same formula */
                        if (memcmp(&fs[k], &fr[k], sizeof fs[k]) != 0)
                            fail_msg("silhouette, ROI %d, pose %zu: scored %.17g, tiles %.17g",
                                     ri, k, fs[k], fr[k]);
                        continue;
                    }
                    const long cr = cost_last_counts(fx->ctx_c)[k];
                    if (cs[k] != cr)
                        fail_msg("kind %d, ROI %d, pose %zu: %ld model pixels scored, %ld "
                                 "in the tiles", (int)kind, ri, k, cs[k], cr);
                    assert_true(cr > 500);
                    const double sr = cost_last_sums(fx->ctx_c)[k];
                    if (!(fabs(ss[k] - sr) <= 2e-6 * sr))
                        fail_msg("kind %d, ROI %d, pose %zu: sum %.9g scored, %.9g by C",
                                 (int)kind, ri, k, ss[k], sr);
                    if (kind == HT_COST_FD) {
                        const double dr = cost_last_data_sums(fx->ctx_c)[k];
                        if (!(fabs(ds[k] - dr) <= 2e-6 * dr + 1e-6))
                            fail_msg("FD, ROI %d, pose %zu: data sum %.9g scored, %.9g by C",
                                     ri, k, ds[k], dr);
                        checked += dr > 0;
                    }
                    assert_true(fabs(fs[k] - fr[k]) <= 2e-6 * fabs(fr[k]));
                }
            }
    }
    assert_true(checked >= 2 * (8 + N)); /* FD's data term was there to compare */
}

/* A finger step as Torczon's search makes it: every pose moves one finger
 * parameter of the observed pose, one pose is the observed pose itself
 * (no difference anywhere) and one bends the index so far that it leaves
 * the cut ROI's tile (a record the reference has and the pose lacks).
 * Scored as differences and whole, the same counts and, to float
 * rounding, the same sums as the depth tiles scored by the C reference. */
enum { M = 12 };

/* That batch's geometry: pose 0 the observed pose, 1 .. M - 2 one finger
 * parameter each moved, M - 1 the index bent far past its limits. */
static void finger_step(const fixture *fx, hm_geometry g[M])
{
    for (int k = 0; k < M; k++) {
        ht_pose p = observed_pose();
        if (k > 0 && k < M - 1)
            p.p[HT_FINGER_PARAM(k % 5) + k / 5] += k % 2 ? 0.2 : -0.15;
        if (k == M - 1)
            p.p[HT_FINGER_PARAM(HT_INDEX)] = 2.5;
        assert_int_equal(HT_OK, hm_geometry_of(&fx->shape, &p, &g[k]));
    }
}

static void test_a_finger_step_scores_as_differences_as_whole(void **state)
{
    fixture *fx = *state;
    if (!fx->cl)
        skip();
    char err[2048] = "";
    hm_geometry g[M];
    finger_step(fx, g);
    rd_roi roi[2];
    rd_roi_covering(&fx->cam, g, M, &roi[0]);
    roi[1] = roi[0];
    roi[1].h = roi[0].h / 2 + 3; /* the fingers' rows: the bent index leaves it */
    const rd_score_mode modes[] = {RD_SCORE_F_NEAREST, RD_SCORE_F_TRILINEAR, RD_SCORE_FD,
                                   RD_SCORE_SILHOUETTE};
    _Static_assert(sizeof modes / sizeof modes[0] == sizeof KINDS / sizeof KINDS[0],
                   "a scoring mode for each of KINDS");
    /* the arguments the tracker's cost_eval_poses() passes, but whole
     * forced one way and the other */
    const cost_observation o_cl = {&fx->cv_cl, NULL, fx->obs, &fx->dep_cl};
    for (int ri = 0; ri < 2; ri++)
        for (int mi = 0; mi < 4; mi++) {
            double sums[2][M], data[2][M];
            long counts[2][M];
            for (int whole = 0; whole < 2; whole++) {
                rd_score_args a;
                cost_score_args(fx->ctx_cl, modes[mi], &o_cl, &a);
                a.whole = whole;
                assert_int_equal(HT_OK, rd_score(fx->rd, &fx->cam, &roi[ri], g, M, &a,
                                                 sums[whole], counts[whole], data[whole], err,
                                                 sizeof err));
                assert_int_equal(!whole, rd_scored_as_differences(fx->rd));
            }
            double fr[M];
            c_reference(fx, KINDS[mi], &roi[ri], g, M, fr);
            for (int k = 0; k < M; k++) {
                const long cr = mi == 3 ? counts[1][k] : cost_last_counts(fx->ctx_c)[k];
                if (counts[0][k] != counts[1][k] || counts[0][k] != cr)
                    fail_msg("mode %d, ROI %d, pose %d: %ld model pixels as differences, %ld "
                             "whole, %ld in the tiles", mi, ri, k, counts[0][k], counts[1][k], cr);
                if (mi == 3) { /* integer counts */
                    assert_true(data[0][k] == data[1][k]);
                    continue;
                }
                const double sr = cost_last_sums(fx->ctx_c)[k];
                for (int whole = 0; whole < 2; whole++)
                    if (!(fabs(sums[whole][k] - sr) <= 2e-6 * sr))
                        fail_msg("mode %d, ROI %d, pose %d: sum %.9g (whole %d), %.9g by C", mi,
                                 ri, k, sums[whole][k], whole, sr);
                if (mi == 2) {
                    const double dr = cost_last_data_sums(fx->ctx_c)[k];
                    for (int whole = 0; whole < 2; whole++)
                        if (!(fabs(data[whole][k] - dr) <= 2e-6 * dr + 1e-6))
                            fail_msg("FD, ROI %d, pose %d: data sum %.9g (whole %d), %.9g by C",
                                     ri, k, data[whole][k], whole, dr);
                }
            }
            /* the observed pose's own cost is the reference's, whatever the
             * order; the bent index lost model pixels */
            assert_true(counts[0][M - 1] < counts[0][0]);
        }
}

/* A difference tile's block keeps the reference's records whose pixel box
 * meets it, as the host's mask of the block says (src/render_cl.c's
 * block_masks()); a whole tile's block tests each of its records itself.
 * Over the finger step's ROI widened left by 0-15 columns and up by 0-15
 * rows, so that the records' box edges fall on every column and row of
 * a block (its first and last among them), FD scored as differences has
 * the model pixels and, to float rounding, the sums of the same batch
 * scored whole. */
static void test_block_masks_keep_the_records_at_block_edges(void **state)
{
    fixture *fx = *state;
    if (!fx->cl)
        skip();
    char err[2048] = "";
    hm_geometry g[M];
    finger_step(fx, g);
    rd_roi cover;
    rd_roi_covering(&fx->cam, g, M, &cover);
    assert_true(cover.u0 >= 16 && cover.v0 >= 16);
    const cost_observation o_cl = {&fx->cv_cl, NULL, fx->obs, &fx->dep_cl};
    rd_score_args a;
    cost_score_args(fx->ctx_cl, RD_SCORE_FD, &o_cl, &a);
    int rois = 0;
    for (int axis = 0; axis < 2; axis++)
        for (int s = 0; s < 16; s++) {
            rd_roi roi = cover;
            if (axis == 0) {
                roi.u0 -= s;
                roi.w += s;
            } else {
                roi.v0 -= s;
                roi.h += s;
            }
            double sums[2][M], data[2][M];
            long counts[2][M];
            for (int whole = 0; whole < 2; whole++) {
                a.whole = whole;
                assert_int_equal(HT_OK, rd_score(fx->rd, &fx->cam, &roi, g, M, &a, sums[whole],
                                                 counts[whole], data[whole], err, sizeof err));
                assert_int_equal(!whole, rd_scored_as_differences(fx->rd));
            }
            for (int k = 0; k < M; k++) {
                if (counts[0][k] != counts[1][k])
                    fail_msg("ROI moved %d %s, pose %d: %ld model pixels as differences, %ld "
                             "whole", s, axis ? "up" : "left", k, counts[0][k], counts[1][k]);
                if (!(fabs(sums[0][k] - sums[1][k]) <= 2e-6 * sums[1][k]) ||
                    !(fabs(data[0][k] - data[1][k]) <= 2e-6 * data[1][k] + 1e-6))
                    fail_msg("ROI moved %d %s, pose %d: sums %.9g and %.9g as differences, "
                             "%.9g and %.9g whole", s, axis ? "up" : "left", k, sums[0][k],
                             data[0][k], sums[1][k], data[1][k]);
                assert_true(counts[1][k] > 500);
            }
            rois++;
        }
    assert_int_equal(32, rois);
}

/* The poses of a finger step whose every pose also moves a second
 * finger (pose k: finger k % 5's joint k / 5 % 4, and finger (k + 2) % 5's
 * base): the tiles replace two fingers' records, in front of and behind
 * each other. */
static void two_finger_step(const fixture *fx, hm_geometry g[M])
{
    for (int k = 0; k < M; k++) {
        ht_pose p = observed_pose();
        if (k > 0) {
            p.p[HT_FINGER_PARAM(k % 5) + k / 5 % 4] += k % 2 ? 0.25 : -0.2;
            p.p[HT_FINGER_PARAM((k + 2) % 5)] += k % 3 ? 0.3 : -0.3;
        }
        assert_int_equal(HT_OK, hm_geometry_of(&fx->shape, &p, &g[k]));
    }
}

/* A finger step of the index bent towards the camera (its MCP at 1.45
 * rad: its spheres and cones one behind the other along the rays), each
 * pose moving one of its four parameters: where a tile replaces every
 * one of a pixel's nearest reference hits, score_deltas() casts the
 * records it keeps. */
static void end_on_finger_step(const fixture *fx, hm_geometry g[M])
{
    for (int k = 0; k < M; k++) {
        ht_pose p = observed_pose();
        p.p[HT_FINGER_PARAM(HT_INDEX)] = 1.45;
        if (k > 0)
            p.p[HT_FINGER_PARAM(HT_INDEX) + (k - 1) % 4] += (k % 2 ? 0.2 : -0.25) * (1 + k / 4);
        assert_int_equal(HT_OK, hm_geometry_of(&fx->shape, &p, &g[k]));
    }
}

/* score_deltas() (a work-item a block through several tiles, the
 * reference cast once a block) gives render_tiles()'s partials of a batch
 * scored as differences bit for bit (rd_set_delta_items(): 0, then 1, 2,
 * 5 and all of the batch's tiles a work-item), under every scoring mode,
 * for finger steps of one and of two fingers a pose and of a finger seen
 * end on, over the ROI that
 * covers them, one cut through the fingers' rows (blocks with lanes
 * outside the ROI) and the covering ROI widened left and up by 5 and 11
 * (less where the image ends; the records' boxes on other columns and
 * rows of a block). Either way
 * the sums are exactly those that render_tiles() scored whole and the C
 * reference agree with (the tests above). */
static void test_every_split_of_the_delta_tiles_scores_the_same_bits(void **state)
{
    fixture *fx = *state;
    if (!fx->cl)
        skip();
    char err[2048] = "";
    const rd_score_mode modes[] = {RD_SCORE_F_NEAREST, RD_SCORE_F_TRILINEAR, RD_SCORE_FD,
                                   RD_SCORE_SILHOUETTE};
    const int items[] = {0, 1, 2, 5, -1};
    enum { ITEMS = sizeof items / sizeof items[0] };
    const cost_observation o_cl = {&fx->cv_cl, NULL, fx->obs, &fx->dep_cl};
    int compared = 0;
    for (int batch = 0; batch < 3; batch++) {
        hm_geometry g[M];
        if (batch == 0)
            finger_step(fx, g);
        else if (batch == 1)
            two_finger_step(fx, g);
        else
            end_on_finger_step(fx, g);
        rd_roi roi[4];
        rd_roi_covering(&fx->cam, g, M, &roi[0]);
        roi[1] = roi[0];
        roi[1].h = roi[0].h / 2 + 3;
        for (int r = 2; r < 4; r++) {
            int d = r == 2 ? 5 : 11;
            d = d < roi[0].u0 ? d : roi[0].u0;
            d = d < roi[0].v0 ? d : roi[0].v0;
            assert_true(d > 0);
            roi[r] = roi[0];
            roi[r].u0 -= d;
            roi[r].v0 -= d;
            roi[r].w += d;
            roi[r].h += d;
        }
        for (int ri = 0; ri < 4; ri++)
            for (int mi = 0; mi < 4; mi++) {
                double sums[ITEMS][M], data[ITEMS][M];
                long counts[ITEMS][M];
                rd_score_args a;
                cost_score_args(fx->ctx_cl, modes[mi], &o_cl, &a);
                for (int it = 0; it < ITEMS; it++) {
                    rd_set_delta_items(fx->rd, items[it]);
                    if (rd_score(fx->rd, &fx->cam, &roi[ri], g, M, &a, sums[it], counts[it],
                                 data[it], err, sizeof err) != HT_OK)
                        fail_msg("batch %d, ROI %d, mode %d, %d tiles a work-item: %s", batch,
                                 ri, mi, items[it], err);
                    assert_int_equal(1, rd_scored_as_differences(fx->rd));
                }
                for (int it = 1; it < ITEMS; it++)
                    for (int k = 0; k < M; k++)
                        if (counts[it][k] != counts[0][k] || sums[it][k] != sums[0][k] ||
                            data[it][k] != data[0][k])
                            fail_msg("batch %d, ROI %d, mode %d, pose %d: %ld pixels, sums "
                                     "%.9g %.9g with %d tiles a work-item, %ld, %.9g %.9g "
                                     "by render_tiles",
                                     batch, ri, mi, k, counts[it][k], sums[it][k], data[it][k],
                                     items[it], counts[0][k], sums[0][k], data[0][k]);
                for (int k = 1; k < M; k++)
                    assert_true(counts[0][k] > 500);
                compared++;
            }
    }
    rd_set_delta_items(fx->rd, -1);
    assert_int_equal(48, compared);
}

/* A batch whose poses have different primitive counts (a geometry made by
 * hand: the first pose lacks its last sphere, another its last cone) is scored
 * whole, and right: slots no longer name the same primitive across poses. */
static void test_poses_with_other_primitive_counts_are_scored_whole(void **state)
{
    fixture *fx = *state;
    if (!fx->cl)
        skip();
    enum { M = 6 };
    char err[2048] = "";
    hm_geometry g[M];
    for (int k = 0; k < M; k++) {
        ht_pose p = observed_pose();
        p.p[HT_FINGER_PARAM(HT_MIDDLE) + 2] += 0.1 * k;
        assert_int_equal(HT_OK, hm_geometry_of(&fx->shape, &p, &g[k]));
    }
    g[0].n_spheres--; /* the first pose has fewer: the others have a slot more */
    g[4].n_cones--;
    rd_roi roi;
    rd_roi_covering(&fx->cam, g, M, &roi);
    const cost_observation o_cl = {&fx->cv_cl, NULL, fx->obs, &fx->dep_cl};
    double fs[M], fr[M];
    int scored = 0;
    assert_int_equal(HT_OK, cost_eval_poses(fx->ctx_cl, fx->rd, HT_COST_FD, &o_cl, &fx->cam,
                                            &roi, g, M, fs, NULL, &scored, err, sizeof err));
    assert_int_equal(1, scored);
    assert_int_equal(0, rd_scored_as_differences(fx->rd));
    c_reference(fx, HT_COST_FD, &roi, g, M, fr);
    for (int k = 0; k < M; k++)
        if (!(fabs(fs[k] - fr[k]) <= 2e-6 * fabs(fr[k])))
            fail_msg("pose %d: scored %.9g, tiles %.9g", k, fs[k], fr[k]);
    /* the two poses that lost a primitive cost otherwise than their
     * neighbours would with it: the missing sphere and cone were seen */
    assert_true(cost_last_counts(fx->ctx_c)[0] < cost_last_counts(fx->ctx_c)[1] ||
                cost_last_counts(fx->ctx_c)[4] < cost_last_counts(fx->ctx_c)[3]);
}

/* The cut ROI has fewer model pixels than the covering one for every pose:
 * the hands cross its edges (what the first test's cut ROI checks). */
static void test_the_cut_roi_loses_pixels_at_its_edges(void **state)
{
    fixture *fx = *state;
    if (!fx->cl)
        skip();
    char err[2048] = "";
    const cost_observation o_cl = {&fx->cv_cl, NULL, fx->obs, &fx->dep_cl};
    rd_roi roi[2];
    rois(fx, N, roi);
    long c[2][N];
    for (int ri = 0; ri < 2; ri++) {
        double f[N];
        assert_int_equal(HT_OK, cost_eval_poses(fx->ctx_cl, fx->rd, HT_COST_F_TRILINEAR, &o_cl,
                                                &fx->cam, &roi[ri], fx->g, N, f, NULL, NULL,
                                                err, sizeof err));
        memcpy(c[ri], cost_last_counts(fx->ctx_cl), sizeof c[ri]);
    }
    for (int k = 0; k < N; k++)
        assert_true(c[1][k] + 100 < c[0][k]);
}

/* cost_score_poses(): a second ray caster on a command queue of its own in
 * the same OpenCL context (a copy of the context's clx_ctx but for the
 * queue), its sums in the caller's arrays, gives every kind's costs bit
 * for bit as cost_eval_poses() with the context's own renderer, and leaves
 * the context's last sums alone; it refuses what it cannot score (a
 * renderer of another context or queue than the one named, a baseline
 * cost) instead of rendering tiles. */
static void test_a_second_renderer_scores_into_its_own_sums(void **state)
{
    fixture *fx = *state;
    if (!fx->cl)
        skip();
    char err[2048] = "";
    rd_roi roi[2];
    rois(fx, N, roi);
    clx_ctx lane = *fx->cl;
    cl_int rc;
    lane.queue = clCreateCommandQueue(lane.context, lane.device, 0, &rc);
    assert_int_equal(CL_SUCCESS, rc);
    rd_renderer *r2 = NULL;
    assert_int_equal(HT_OK, rd_create_in("opencl", &lane, FB, FB, &r2, err, sizeof err));
    double sums[N], data[N];
    long counts[N];
    const cost_sums mine = {sums, counts, data};
    const cost_observation o_cl = {&fx->cv_cl, NULL, fx->obs, &fx->dep_cl};
    for (size_t ki = 0; ki < sizeof KINDS / sizeof KINDS[0]; ki++) {
        double a[N], b[N];
        assert_int_equal(HT_OK, cost_eval_poses(fx->ctx_cl, fx->rd, KINDS[ki], &o_cl, &fx->cam,
                                                &roi[0], fx->g, N, a, NULL, NULL, err,
                                                sizeof err));
        const double s0 = cost_last_sums(fx->ctx_cl) ? cost_last_sums(fx->ctx_cl)[0] : 0;
        assert_int_equal(HT_OK, cost_score_poses(fx->ctx_cl, &lane, r2, KINDS[ki], &o_cl,
                                                 &fx->cam, &roi[0], fx->g, N, &mine, b, err,
                                                 sizeof err));
        assert_memory_equal(a, b, sizeof a);
        if (cost_last_sums(fx->ctx_cl))
            assert_true(cost_last_sums(fx->ctx_cl)[0] == s0);
    }
    assert_int_equal(HT_ERR_UNSUPPORTED,
                     cost_score_poses(fx->ctx_cl, fx->cl, r2, HT_COST_FD, &o_cl, &fx->cam,
                                      &roi[0], fx->g, N, &mine, sums, err, sizeof err));
    assert_non_null(strstr(err, "cannot score"));
    assert_int_equal(HT_ERR_UNSUPPORTED,
                     cost_score_poses(fx->ctx_cl, &lane, r2, HT_COST_D1_MODEL, &o_cl,
                                      &fx->cam, &roi[0], fx->g, N, &mine, sums, err,
                                      sizeof err));
    assert_int_equal(HT_ERR_SIZE,
                     cost_score_poses(fx->ctx_cl, &lane, r2, HT_COST_FD, &o_cl, &fx->cam,
                                      &roi[0], fx->g, N + 1, &mine, sums, err, sizeof err));
    rd_destroy(r2);
    clReleaseCommandQueue(lane.queue);
}

/* What cannot be scored goes the long way and says so: the exact
 * baselines, an observation without its device buffers, a renderer of
 * another context; and rd_score() itself refuses them. */
static void test_what_cannot_be_scored_is_rendered_and_costed(void **state)
{
    fixture *fx = *state;
    if (!fx->cl)
        skip();
    char err[2048] = "";
    rd_roi roi[2];
    rois(fx, N, roi);
    double a[N], b[N];
    int scored = -1;
    /* F with the host volume only: rendered, then the C lookups */
    const cost_observation host_only = {&fx->cv_c, NULL, fx->obs, &fx->dep_c};
    assert_int_equal(HT_OK, cost_eval_poses(fx->ctx_cl, fx->rd, HT_COST_F_TRILINEAR, &host_only,
                                            &fx->cam, &roi[0], fx->g, N, a, NULL, &scored, err,
                                            sizeof err));
    assert_int_equal(0, scored);
    const cost_observation o_cl = {&fx->cv_cl, NULL, fx->obs, &fx->dep_cl};
    assert_int_equal(HT_OK, cost_eval_poses(fx->ctx_cl, fx->rd, HT_COST_F_TRILINEAR, &o_cl,
                                            &fx->cam, &roi[0], fx->g, N, b, NULL, &scored, err,
                                            sizeof err));
    assert_int_equal(1, scored);
    for (int k = 0; k < N; k++)
        assert_true(fabs(a[k] - b[k]) <= 2e-6 * b[k]);
    /* FD without the observed depth on the device (and so, here, on the
     * host volume): the C loop */
    cost_depth host_dep = fx->dep_c;
    const cost_observation no_dev_depth = {&fx->cv_c, NULL, fx->obs, &host_dep};
    assert_int_equal(HT_OK, cost_eval_poses(fx->ctx_cl, fx->rd, HT_COST_FD, &no_dev_depth,
                                            &fx->cam, &roi[0], fx->g, 2, a, NULL, &scored, err,
                                            sizeof err));
    assert_int_equal(0, scored);
    /* a ray caster in a context of its own cannot read this one's buffers */
    rd_renderer *own = NULL;
    assert_int_equal(HT_OK, rd_create("opencl", FB, FB, &own, err, sizeof err));
    assert_false(rd_can_score(own, fx->cl));
    assert_int_equal(HT_OK, cost_eval_poses(fx->ctx_cl, own, HT_COST_F_TRILINEAR, &o_cl,
                                            &fx->cam, &roi[0], fx->g, N, a, NULL, &scored, err,
                                            sizeof err));
    assert_int_equal(0, scored);
    for (int k = 0; k < N; k++)
        assert_true(fabs(a[k] - b[k]) <= 2e-6 * b[k]);
    double sums[N], data[N];
    long counts[N];
    rd_score_args args;
    memset(&args, 0, sizeof args);
    args.mode = RD_SCORE_SILHOUETTE;
    args.cl = fx->cl;
    args.observed = fx->dep_cl.device;
    assert_int_equal(HT_ERR_UNSUPPORTED, rd_score(own, &fx->cam, &roi[0], fx->g, N, &args,
                                                  sums, counts, data, err, sizeof err));
    assert_non_null(strstr(err, "cannot score"));
    rd_destroy(own);
    /* the exact baselines: never scored */
    cost_cloud *cloud = NULL;
    assert_int_equal(HT_OK, cost_cloud_create(fx->pts, fx->npts, &cloud, err, sizeof err));
    const cost_observation with_cloud = {&fx->cv_cl, cloud, fx->obs, &fx->dep_cl};
    assert_int_equal(HT_OK, cost_eval_poses(fx->ctx_cl, fx->rd, HT_COST_D1_MODEL, &with_cloud,
                                            &fx->cam, &roi[0], fx->g, 3, a, NULL, &scored, err,
                                            sizeof err));
    assert_int_equal(0, scored);
    cost_cloud_destroy(cloud);
    /* rd_score's own checks */
    args.observed = NULL;
    assert_int_equal(HT_ERR_INVALID_ARG, rd_score(fx->rd, &fx->cam, &roi[0], fx->g, N, &args,
                                                  sums, counts, data, err, sizeof err));
    assert_non_null(strstr(err, "observed depth"));
    args.mode = RD_SCORE_F_TRILINEAR;
    assert_int_equal(HT_ERR_INVALID_ARG, rd_score(fx->rd, &fx->cam, &roi[0], fx->g, N, &args,
                                                  sums, counts, data, err, sizeof err));
    assert_non_null(strstr(err, "volume"));
    args.mode = (rd_score_mode)9;
    assert_int_equal(HT_ERR_INVALID_ARG, rd_score(fx->rd, &fx->cam, &roi[0], fx->g, N, &args,
                                                  sums, counts, data, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, rd_score(fx->rd, &fx->cam, &roi[0], fx->g, N, NULL,
                                                  sums, counts, data, err, sizeof err));
    /* a batch over cost_max_batch() */
    assert_int_equal(HT_ERR_SIZE, cost_eval_poses(fx->ctx_cl, fx->rd, HT_COST_FD, &o_cl,
                                                  &fx->cam, &roi[0], fx->g, N + 1, a, NULL,
                                                  NULL, err, sizeof err));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scored_costs_equal_render_then_the_c_reference),
        cmocka_unit_test(test_a_finger_step_scores_as_differences_as_whole),
        cmocka_unit_test(test_block_masks_keep_the_records_at_block_edges),
        cmocka_unit_test(test_every_split_of_the_delta_tiles_scores_the_same_bits),
        cmocka_unit_test(test_poses_with_other_primitive_counts_are_scored_whole),
        cmocka_unit_test(test_the_cut_roi_loses_pixels_at_its_edges),
        cmocka_unit_test(test_a_second_renderer_scores_into_its_own_sums),
        cmocka_unit_test(test_what_cannot_be_scored_is_rendered_and_costed),
    };
    return cmocka_run_group_tests_name("scoring in the ray caster", tests, setup, teardown);
}
