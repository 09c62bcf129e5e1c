/* httrack bench cost: per-evaluation time of the paper's F (nearest and
 * trilinear lookups, OpenCL batched and plain C) against the exact baselines
 * d1 and d2 and the silhouette cost, on one frame of the paper's sequence;
 * the kernel's throughput; the share of an evaluation spent rendering
 * against reducing. */
#define _GNU_SOURCE
#include <getopt.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "clctx.h"
#include "cost.h"
#include "hand_model.h"
#include "render.h"
#include "seq.h"
#include "util.h"
#include "volume.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack bench cost [OPTIONS]\n"
        "\n"
        "Times one batch of candidate poses, rendered once, under every cost:\n"
        "F with nearest and trilinear lookups (OpenCL, one kernel launch for the\n"
        "batch, and plain C), the two-sided cost FD (F plus the data term, in the\n"
        "same launch; timed in turn with F, three rounds), the exact mean distance\n"
        "d1 and the directed Hausdorff distance d2 model to data (uniform grid\n"
        "over the observed cloud; early break of Taha and Hanbury), both also by\n"
        "brute force for one pose, d1 and d2 data to model (the paper's eq. 1\n"
        "and 2: a grid over each pose's model cloud), and the silhouette cost.\n"
        "The observation is frame I of a sequence folder (httrack synth -o DIR),\n"
        "or, without --seq, a hand rendered in the pose of the paper's sequence\n"
        "halfway through its closing. Candidates: the frame's pose with every\n"
        "finger angle moved by up to --spread-rad and the palm by up to\n"
        "--spread-mm, at random (fixed seed); or, with --finger-step, as\n"
        "Torczon's finger step makes them: pose k moves finger parameter k mod\n"
        "20 alone, by --spread-rad, up in the first 20 poses, down in the next\n"
        "20, and so on, 1.5 times as far every 40 (the ray caster scores such\n"
        "a batch as differences from a reference pose). The batch is rendered over the\n"
        "region that covers every candidate's pixels, as the tracker renders\n"
        "F, d1 and d2. Each cost is timed on the same rendered tiles, again\n"
        "and again (the fastest repetition is reported); the last line times\n"
        "render then F in turn, as in tracking, where F reads tiles fresh from\n"
        "the renderer, and the same for FD, interleaved with F (medians).\n"
        "With --loop R it times only what tracking does with the batch, FD\n"
        "scored in the OpenCL ray caster's kernel, against the GL renderer's\n"
        "tiles then FD's kernel: R rounds of each, alternating, each round 10\n"
        "calls back to back after one warm-up round, and prints the fastest\n"
        "and the median round per evaluation and their ratio, nothing else\n"
        "(a shared machine's speed moves single timings; the fastest of many\n"
        "short rounds moves least).\n"
        "\n"
        "Options:\n"
        "      --seq DIR        sequence folder (camera.json, depth/, poses.csv)\n"
        "      --frame I        frame of the sequence (default 50)\n"
        "      --batch N        poses per batch (default 60: 3 x 20 finger parameters)\n"
        "      --reps R         repetitions of each timing, the fastest reported\n"
        "                       (default 15; d1 and d2 at most 3)\n"
        "      --voxel MM       voxel side of the distance volume (default 2)\n"
        "      --spread-rad A   finger angle perturbation (default 0.15)\n"
        "      --spread-mm D    palm perturbation (default 5)\n"
        "      --finger-step    candidates of a finger step (above) instead of random\n"
        "      --wg N           OpenCL work-items per pose (default: the library's)\n"
        "      --device SEL     OpenCL device (see httrack info); default: HT_OPENCL_DEVICE\n"
        "                       or the first\n"
        "      --loop R         only the rounds above, R of each (needs OpenCL)\n"
        "      --json           one JSON object on stdout instead of the table\n"
        "  -h, --help           this text\n"
        "\n"
        "Example:\n"
        "  httrack bench cost --reps 3\n"
        "  httrack bench cost --finger-step --batch 20 --loop 30\n"
        "  httrack synth -o seq && httrack bench cost --seq seq --frame 50 --json\n");
}

typedef struct opts {
    const char *seq, *device;
    int frame, batch, reps, wg, json, loop;
    double voxel_mm, spread_rad, spread_mm;
    int finger_step;
} opts;

/* The paper's sequence at its halfway point, as httrack synth draws it:
 * palm 520 mm away tilted by 0.15 rad, index slightly bent, the middle, ring
 * and little fingers half closed. */
static void synth_like_pose(ht_pose *p)
{
    ht_pose_default(p);
    p->p[HT_PALM_TZ] = 520;
    p->p[HT_PALM_RX] = 0.15;
    p->p[HT_INDEX_MCP_ABD] = 0.08;
    p->p[HT_INDEX_MCP_FLEX] = 0.1;
    p->p[HT_INDEX_PIP_FLEX] = 0.15;
    const int fingers[3] = {HT_MIDDLE, HT_RING, HT_LITTLE};
    for (int k = 0; k < 3; k++) {
        int b = HT_FINGER_PARAM(fingers[k]);
        p->p[b + 0] = 1.25 * 0.5;
        p->p[b + 2] = 1.45 * 0.5;
        p->p[b + 3] = 0.95 * 0.5;
    }
}

static double rng_sym(uint64_t *s)
{
    return 2.0 * cli_rng_uniform(s) - 1.0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Everything one run needs. */
typedef struct bench {
    opts o;
    ht_camera cam;
    ht_hand_shape shape;
    ht_pose pose;
    uint16_t *obs;  /* observed depth, whole image */
    float *a;       /* observed cloud */
    size_t na;
    clx_ctx *cl;
    vol_ctx *vol_cl, *vol_c;
    cost_volume cv_cl, cv_c;
    cost_cloud *cloud;
    /* the GL renderer (OSMesa, else EGL: the tiles every cost reads), the
     * OpenCL ray caster, and EGL beside OSMesa when both are built */
    rd_renderer *rd, *rd_cl, *rd_egl;
    /* the ray caster in cl's context, scoring in its kernel */
    rd_renderer *rd_score;
    rd_roi roi;
    rd_layout lay;
    hm_geometry *geoms;
    double *ts, *tf; /* per-repetition times */
    cost_ctx *cost_cl, *cost_c;
    cost_depth dep_cl, dep_c; /* the observed depth for FD, per context */
    float *tiles; /* cost_cl's (or cost_c's) buffer */
    char err[4096];
} bench;

enum { FB_SIDE = 2048 };
/* renderers timed in turn: the GL one, the OpenCL ray caster, EGL beside
 * OSMesa */
enum { RD_COMPARED = 3 };

/* v as a JSON number, or null when it was not measured (NaN) or is not
 * finite (a ratio to a zero cost); buf holds 32 */
static const char *json_num(double v, char *buf)
{
    if (!isfinite(v)) /* JSON has no NaN or infinity */
        return "null";
    snprintf(buf, 32, "%.4g", v);
    return buf;
}

static int observe(bench *b, const char *cmd)
{
    const size_t px = (size_t)b->cam.width * (size_t)b->cam.height;
    b->obs = calloc(px, sizeof *b->obs);
    if (!b->obs)
        return cli_error(cmd, "out of memory");
    if (b->o.seq) {
        seq_dir s;
        char path[4096];
        if (seq_open(&s, b->o.seq, b->err, sizeof b->err) != 0)
            return cli_error(cmd, "%s", b->err);
        if (b->o.frame < 0 || (size_t)b->o.frame >= s.frames) {
            seq_close(&s);
            return cli_error(cmd, "--frame %d: the sequence has %zu frames", b->o.frame,
                             s.frames);
        }
        b->cam = s.cam;
        free(b->obs);
        b->obs = calloc((size_t)b->cam.width * (size_t)b->cam.height, sizeof *b->obs);
        if (!b->obs ||
            seq_read_depth(&s, (size_t)b->o.frame, b->obs, path, sizeof path, b->err,
                           sizeof b->err) != HT_OK) {
            seq_close(&s);
            return cli_error(cmd, "%s", b->obs ? b->err : "out of memory");
        }
        if (s.gt_poses && (size_t)b->o.frame < s.gt_count)
            b->pose = s.gt_poses[b->o.frame];
        else
            synth_like_pose(&b->pose);
        seq_close(&s);
        return CLI_OK;
    }
    /* render the pose over the whole image and round to whole mm */
    hm_geometry g;
    rd_roi full = {0, 0, b->cam.width, b->cam.height};
    rd_layout lay;
    float *img = ht_aligned_alloc(COST_TILE_ALIGN, px * sizeof(float));
    if (!img)
        return cli_error(cmd, "out of memory");
    if (hm_geometry_of(&b->shape, &b->pose, &g) != HT_OK ||
        rd_layout_for(b->rd, &full, 1, &lay, b->err, sizeof b->err) != HT_OK ||
        rd_render(b->rd, &b->cam, &full, &g, 1, img, b->err, sizeof b->err) != HT_OK) {
        ht_aligned_free(img);
        return cli_error(cmd, "rendering the observation: %s", b->err);
    }
    for (size_t i = 0; i < px; i++)
        b->obs[i] = img[i] > 0 ? (uint16_t)lrintf(img[i]) : 0;
    ht_aligned_free(img);
    return CLI_OK;
}

static void candidates(bench *b, ht_pose *poses)
{
    uint64_t s = 42;
    ht_pose lo, hi;
    ht_pose_limits(&lo, &hi);
    for (int k = 0; k < b->o.batch; k++) {
        poses[k] = b->pose;
        if (b->o.finger_step) { /* one parameter a pose */
            const int i = HT_FINGER_PARAM(0) + k % 20;
            const double d = b->o.spread_rad * ((k / 20) % 2 ? -1 : 1) * (1 + 0.5 * (k / 40));
            poses[k].p[i] = fmin(fmax(poses[k].p[i] + d, lo.p[i]), hi.p[i]);
            continue;
        }
        if (k == 0)
            continue; /* the frame's own pose */
        for (int i = 0; i < 3; i++)
            poses[k].p[HT_PALM_TX + i] += b->o.spread_mm * rng_sym(&s);
        for (int i = HT_FINGER_PARAM(0); i < HT_POSE_DOF; i++) {
            double v = poses[k].p[i] + b->o.spread_rad * rng_sym(&s);
            poses[k].p[i] = fmin(fmax(v, lo.p[i]), hi.p[i]);
        }
    }
}

/* The batch's n poses rendered by rd into fresh tiles of ctx (b->tiles),
 * as tracking renders before a cost launch; b->err on failure. */
static ht_status render_batch(bench *b, cost_ctx *ctx, rd_renderer *rd, size_t n)
{
    ht_status s = cost_tiles_acquire(ctx, &b->tiles, b->err, sizeof b->err);
    return s != HT_OK ? s
                      : rd_render(rd, &b->cam, &b->roi, b->geoms, n, b->tiles, b->err,
                                  sizeof b->err);
}

typedef struct timing {
    double batch_s; /* the fastest of the reps (the machine may be shared) */
    double median_s;
    double cost0;   /* the cost of pose 0, the frame's own */
} timing;

static int time_cost(bench *b, cost_ctx *ctx, const cost_volume *cv, ht_cost kind, int reps,
                     const char *cmd, timing *t)
{
    cost_observation obs = {cv, b->cloud, b->obs, ctx == b->cost_cl ? &b->dep_cl : &b->dep_c};
    cost_batch batch = {&b->cam, b->roi, b->lay, b->tiles, (size_t)b->o.batch};
    double *costs = malloc((size_t)b->o.batch * sizeof *costs);
    double *ts = malloc((size_t)reps * sizeof *ts);
    if (!costs || !ts) {
        free(costs);
        free(ts);
        return cli_error(cmd, "out of memory");
    }
    for (int r = -1; r < reps; r++) { /* r = -1: warm-up */
        double t0 = ht_now_s();
        if (cost_eval(ctx, kind, &obs, &batch, costs, b->err, sizeof b->err) != HT_OK) {
            free(costs);
            free(ts);
            return cli_error(cmd, "cost_eval: %s", b->err);
        }
        if (r >= 0)
            ts[r] = ht_now_s() - t0;
    }
    t->median_s = median(ts, reps); /* sorts ts */
    t->batch_s = ts[0];
    t->cost0 = costs[0];
    free(costs);
    free(ts);
    return CLI_OK;
}

/* d1 and d2 by brute force over one model cloud: O(|A| |B|), both from the
 * same loop (d2 into *max). */
static double d1_brute(const float *a, size_t na, const float *pb, size_t nb, double *max)
{
    double s = 0, m = 0;
    for (size_t i = 0; i < nb; i++) {
        double best = INFINITY;
        for (size_t j = 0; j < na; j++) {
            double dx = (double)a[3 * j] - pb[3 * i], dy = (double)a[3 * j + 1] - pb[3 * i + 1],
                   dz = (double)a[3 * j + 2] - pb[3 * i + 2];
            double d = dx * dx + dy * dy + dz * dz;
            best = d < best ? d : best;
        }
        s += sqrt(best);
        m = best > m ? best : m;
    }
    *max = sqrt(m);
    return nb ? s / (double)nb : INFINITY;
}

static void destroy(bench *b)
{
    cost_depth_release(&b->dep_cl);
    cost_depth_release(&b->dep_c);
    rd_destroy(b->rd_score); /* borrows b->cl */
    cost_destroy(b->cost_cl);
    cost_destroy(b->cost_c);
    cost_cloud_destroy(b->cloud);
    vol_destroy(b->vol_cl);
    vol_destroy(b->vol_c);
    clx_destroy(b->cl);
    rd_destroy(b->rd);
    rd_destroy(b->rd_cl);
    rd_destroy(b->rd_egl);
    free(b->geoms);
    free(b->ts);
    free(b->tf);
    free(b->obs);
    free(b->a);
}

/* --loop: rounds of 10 calls back to back, alternating: FD scored in the
 * ray caster (as tracking scores), then the GL renderer's tiles and FD's
 * kernel on them; the fastest and median round of each, per evaluation. */
enum { LOOP_CALLS = 10 };
static int score_loop(bench *b, const char *cmd, size_t n)
{
    if (!b->rd_score || !b->cost_cl)
        return cli_error(cmd, "--loop needs the OpenCL ray caster in an OpenCL context%s%s",
                         b->err[0] ? ": " : "", b->err);
    const cost_observation obs = {&b->cv_cl, b->cloud, b->obs, &b->dep_cl};
    const int rounds = b->o.loop;
    double *costs = malloc(n * sizeof *costs);
    double *t = malloc(2 * (size_t)rounds * sizeof *t);
    if (!costs || !t) {
        free(costs);
        free(t);
        return cli_error(cmd, "out of memory");
    }
    int rc = CLI_OK;
    for (int r = -1; r < rounds && rc == CLI_OK; r++) /* r = -1: warm-up */
        for (int k = 0; k < 2 && rc == CLI_OK; k++) {
            const double ta = ht_now_s();
            for (int q = 0; q < LOOP_CALLS && rc == CLI_OK; q++) {
                if (k == 0) {
                    if (cost_eval_poses(b->cost_cl, b->rd_score, HT_COST_FD, &obs, &b->cam,
                                        &b->roi, b->geoms, n, costs, NULL, NULL, b->err,
                                        sizeof b->err) != HT_OK)
                        rc = cli_error(cmd, "scoring in the ray caster: %s", b->err);
                    continue;
                }
                if (render_batch(b, b->cost_cl, b->rd, n) != HT_OK) {
                    rc = cli_error(cmd, "%s render: %s", rd_backend_name(b->rd), b->err);
                    continue;
                }
                const cost_batch batch = {&b->cam, b->roi, b->lay, b->tiles, n};
                if (cost_eval(b->cost_cl, HT_COST_FD, &obs, &batch, costs, b->err,
                              sizeof b->err) != HT_OK)
                    rc = cli_error(cmd, "FD on the %s tiles: %s", rd_backend_name(b->rd),
                                   b->err);
            }
            if (r >= 0)
                t[k * rounds + r] = (ht_now_s() - ta) / (double)(LOOP_CALLS * n);
        }
    if (rc == CLI_OK) {
        const int delta = rd_scored_as_differences(b->rd_score);
        double fast[2], med[2];
        for (int k = 0; k < 2; k++) {
            med[k] = median(t + k * rounds, rounds); /* sorts: [0] is the fastest */
            fast[k] = t[k * rounds];
        }
        const char *gl = rd_backend_name(b->rd);
        if (b->o.json) {
            printf("{\"batch\": %zu, \"finger_step\": %s, \"as_differences\": %s, "
                   "\"rounds\": %d, \"calls_a_round\": %d, \"gl_renderer\": \"%s\",\n"
                   " \"per_eval_s\": {\"scored_fastest\": %.4g, \"scored_median\": %.4g, "
                   "\"gl_render_fd_fastest\": %.4g, \"gl_render_fd_median\": %.4g},\n"
                   " \"gl_over_scored\": {\"fastest\": %.4g, \"median\": %.4g}}\n",
                   n, b->o.finger_step ? "true" : "false", delta ? "true" : "false", rounds,
                   LOOP_CALLS, gl, fast[0], med[0], fast[1], med[1], fast[1] / fast[0],
                   med[1] / med[0]);
        } else {
            char what[64];
            snprintf(what, sizeof what, "%s render + FD's kernel", gl);
            printf("batch of %zu %s poses (%s), %d rounds of %d calls each, per evaluation:\n"
                   "  %-30s fastest %7.1f us, median %7.1f us\n"
                   "  %-30s fastest %7.1f us, median %7.1f us\n"
                   "  %-30s fastest %7.2fx,   median %7.2fx\n",
                   n, b->o.finger_step ? "finger-step" : "random",
                   delta ? "scored as differences" : "scored whole", rounds, LOOP_CALLS,
                   "FD scored in the ray caster", 1e6 * fast[0], 1e6 * med[0], what,
                   1e6 * fast[1], 1e6 * med[1], "ratio", fast[1] / fast[0], med[1] / med[0]);
        }
    }
    free(costs);
    free(t);
    return rc;
}

int bench_cost(int argc, char **argv)
{
    const char *cmd = "bench cost";
    static const struct option lopts[] = {
        {"seq", required_argument, NULL, 's'},     {"frame", required_argument, NULL, 'f'},
        {"batch", required_argument, NULL, 'b'},   {"reps", required_argument, NULL, 'r'},
        {"voxel", required_argument, NULL, 'v'},   {"spread-rad", required_argument, NULL, 'a'},
        {"spread-mm", required_argument, NULL, 'm'}, {"device", required_argument, NULL, 'd'},
        {"wg", required_argument, NULL, 'w'},     {"json", no_argument, NULL, 'j'},
        {"finger-step", no_argument, NULL, 'F'},  {"loop", required_argument, NULL, 'l'},
        {"help", no_argument, NULL, 'h'},         {NULL, 0, NULL, 0}};
    bench *b = calloc(1, sizeof *b);
    if (!b)
        return cli_error(cmd, "out of memory");
    b->o = (opts){NULL, NULL, 50, 60, 15, 0, 0, 0, 2.0, 0.15, 5.0, 0};
    optind = 1;
    int c, rc = CLI_OK;
    while ((c = getopt_long(argc, argv, "h", lopts, NULL)) != -1) {
        switch (c) {
        case 's': b->o.seq = optarg; break;
        case 'd': b->o.device = optarg; break;
        case 'j': b->o.json = 1; break;
        case 'F': b->o.finger_step = 1; break;
        case 'f':
        case 'b':
        case 'r':
        case 'l':
        case 'w': {
            int v;
            const char *name = c == 'f'   ? "frame"
                               : c == 'b' ? "batch"
                               : c == 'r' ? "reps"
                               : c == 'l' ? "loop"
                                          : "wg";
            if (cli_parse_int(optarg, &v) != 0 || v < (c == 'f' ? 0 : 1)) {
                free(b);
                return cli_usage_error(cmd, "--%s wants a%s integer, not '%s'", name,
                                       c == 'f' ? " non-negative" : " positive", optarg);
            }
            *(c == 'f'   ? &b->o.frame
              : c == 'b' ? &b->o.batch
              : c == 'r' ? &b->o.reps
              : c == 'l' ? &b->o.loop
                         : &b->o.wg) = v;
            break;
        }
        case 'v':
        case 'a':
        case 'm': {
            double v;
            if (cli_parse_double(optarg, &v) != 0 || v < 0 || (c == 'v' && v <= 0)) {
                free(b);
                return cli_usage_error(cmd, "--%s wants a %s number, not '%s'",
                                       c == 'v' ? "voxel" : c == 'a' ? "spread-rad" : "spread-mm",
                                       c == 'v' ? "positive" : "non-negative", optarg);
            }
            *(c == 'v' ? &b->o.voxel_mm : c == 'a' ? &b->o.spread_rad : &b->o.spread_mm) = v;
            break;
        }
        case 'h': usage(stdout); free(b); return CLI_OK;
        default: free(b); return cli_bad_option(cmd, argv);
        }
    }
    if (optind < argc) {
        free(b);
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    }
    ht_camera_default(&b->cam);
    ht_hand_shape_default(&b->shape);
    synth_like_pose(&b->pose);
    const int reps = b->o.reps;

    if (rd_create(rd_default_gl_backend(), FB_SIDE, FB_SIDE, &b->rd, b->err, sizeof b->err) !=
        HT_OK) {
        rc = cli_error(cmd, "renderer: %s", b->err);
        goto out;
    }
    if (strcmp(rd_backend_name(b->rd), "egl") != 0 && rd_backend_built("egl") &&
        rd_create("egl", FB_SIDE, FB_SIDE, &b->rd_egl, b->err, sizeof b->err) != HT_OK)
        fprintf(stderr, "httrack bench cost: no EGL renderer (%s): its rows are left out\n",
                b->err); /* b->rd_egl stays NULL */
    if (rd_create("opencl", FB_SIDE, FB_SIDE, &b->rd_cl, b->err, sizeof b->err) != HT_OK)
        fprintf(stderr, "httrack bench cost: no OpenCL renderer (%s): its rows are left out\n",
                b->err); /* b->rd_cl stays NULL */
    if ((rc = observe(b, cmd)) != CLI_OK)
        goto out;
    /* the observed cloud A */
    const size_t px = (size_t)b->cam.width * (size_t)b->cam.height;
    b->a = malloc(3 * px * sizeof *b->a);
    if (!b->a || ht_depth_to_points(&b->cam, b->obs, 1, 0, b->a, px, &b->na) != HT_OK ||
        b->na == 0) {
        rc = cli_error(cmd, "the observed frame has no hand pixel");
        goto out;
    }

    /* observation: volumes (OpenCL, C) and the exact-distance grid */
    vol_params vp;
    vol_params_default(&vp);
    vp.voxel_mm = b->o.voxel_mm;
    vol_grid grid;
    double t0 = ht_now_s();
    if (vol_create(NULL, &b->vol_c, b->err, sizeof b->err) != HT_OK ||
        vol_build(b->vol_c, b->a, b->na, &vp, &grid, b->err, sizeof b->err) != HT_OK) {
        rc = cli_error(cmd, "C volume: %s", b->err);
        goto out;
    }
    const double t_vol_c = ht_now_s() - t0;
    cost_volume_from(b->vol_c, &b->cv_c);
    double t_vol_cl = NAN;
    ht_status s = clx_create(b->o.device, &b->cl, b->err, sizeof b->err);
    if (s == HT_OK) {
        t0 = ht_now_s();
        if (vol_create(b->cl, &b->vol_cl, b->err, sizeof b->err) != HT_OK ||
            vol_build(b->vol_cl, b->a, b->na, &vp, &grid, b->err, sizeof b->err) != HT_OK) {
            rc = cli_error(cmd, "OpenCL volume: %s", b->err);
            goto out;
        }
        clFinish(b->cl->queue);
        t_vol_cl = ht_now_s() - t0;
        cost_volume_from(b->vol_cl, &b->cv_cl);
        if (rd_create_in("opencl", b->cl, FB_SIDE, FB_SIDE, &b->rd_score, b->err,
                         sizeof b->err) != HT_OK)
            fprintf(stderr, "httrack bench cost: no scoring ray caster (%s): its row is left "
                            "out\n", b->err); /* b->rd_score stays NULL */
    } else if (!b->o.json) {
        fprintf(stderr, "httrack %s: no OpenCL (%s); timing the C backend only\n", cmd, b->err);
    }
    t0 = ht_now_s();
    if (cost_cloud_create(b->a, b->na, &b->cloud, b->err, sizeof b->err) != HT_OK) {
        rc = cli_error(cmd, "%s", b->err);
        goto out;
    }
    const double t_cloud = ht_now_s() - t0;

    /* the batch: geometry, the region that covers it (as the tracker
     * renders F, d1 and d2), layout, cost contexts, render */
    const size_t n = (size_t)b->o.batch;
    ht_pose *poses = malloc(n * sizeof *poses);
    b->geoms = malloc(n * sizeof *b->geoms);
    /* per-repetition times; destroy() frees them */
    double *ts = b->ts = malloc(RD_COMPARED * (size_t)reps * sizeof *ts); /* each backend */
    double *tf = b->tf = malloc((size_t)reps * sizeof *tf);
    if (!poses || !b->geoms || !ts || !tf) {
        free(poses);
        rc = cli_error(cmd, "out of memory");
        goto out;
    }
    candidates(b, poses);
    for (size_t k = 0; k < n; k++)
        if (hm_geometry_of(&b->shape, &poses[k], &b->geoms[k]) != HT_OK) {
            free(poses);
            rc = cli_error(cmd, "geometry of candidate %zu", k);
            goto out;
        }
    free(poses);
    rd_roi_covering(&b->cam, b->geoms, n, &b->roi);
    if (rd_layout_for(b->rd, &b->roi, n, &b->lay, b->err, sizeof b->err) != HT_OK) {
        rc = cli_error(cmd, "--batch %zu: %s", n, b->err);
        goto out;
    }
    if (cost_create(NULL, n, b->lay.floats, &b->cost_c, b->err, sizeof b->err) != HT_OK ||
        (b->cl && cost_create(b->cl, n, b->lay.floats, &b->cost_cl, b->err, sizeof b->err) !=
                      HT_OK)) {
        rc = cli_error(cmd, "cost context: %s", b->err);
        goto out;
    }
    size_t wg = b->cost_cl ? cost_set_work_group(b->cost_cl, (size_t)b->o.wg) : 0;
    /* the observed depth, once per frame as the tracker uploads it */
    t0 = ht_now_s();
    if (cost_depth_make(b->cost_c, &b->cam, b->obs, &b->dep_c, b->err, sizeof b->err) != HT_OK ||
        (b->cost_cl &&
         cost_depth_make(b->cost_cl, &b->cam, b->obs, &b->dep_cl, b->err, sizeof b->err) != HT_OK)) {
        rc = cli_error(cmd, "observed depth: %s", b->err);
        goto out;
    }
    const double t_depth = ht_now_s() - t0;
    cost_ctx *own = b->cost_cl ? b->cost_cl : b->cost_c;
    if (b->o.loop > 0) {
        rc = score_loop(b, cmd, n);
        goto out;
    }
    for (int r = -1; r < reps; r++) {
        double tr = ht_now_s();
        if (render_batch(b, own, b->rd, n) != HT_OK) {
            rc = cli_error(cmd, "render: %s", b->err);
            goto out;
        }
        if (r >= 0)
            ts[r] = ht_now_s() - tr;
    }
    median(ts, reps);
    const double t_render = ts[0];

    /* model points in the batch, and brute-force d1 of pose 0 for the ratio
     * to the grid */
    size_t model_pts = 0;
    double t_d1_brute;
    {
        cost_batch batch = {&b->cam, b->roi, b->lay, b->tiles, n};
        float *tmp = malloc(3 * (size_t)b->roi.w * b->roi.h * sizeof *tmp);
        if (!tmp) {
            rc = cli_error(cmd, "out of memory");
            goto out;
        }
        for (size_t k = 0; k < n; k++)
            model_pts += cost_tile_points(&batch, k, tmp);
        size_t nb0 = cost_tile_points(&batch, 0, tmp);
        t0 = ht_now_s();
        double d2b;
        volatile double d1b = d1_brute(b->a, b->na, tmp, nb0, &d2b);
        (void)d1b;
        t_d1_brute = ht_now_s() - t0;
        free(tmp);
    }

    /* the C costs, then the OpenCL ones, on the same tiles */
    timing fn_cl = {NAN, NAN, NAN}, ft_cl = {NAN, NAN, NAN}, fn_c = {NAN, NAN, NAN},
           ft_c = {NAN, NAN, NAN}, d1 = {NAN, NAN, NAN}, d2 = {NAN, NAN, NAN},
           sil = {NAN, NAN, NAN}, fd_cl = {NAN, NAN, NAN}, fd_c = {NAN, NAN, NAN},
           d1d = {NAN, NAN, NAN}, d2d = {NAN, NAN, NAN};
    const int slow_reps = reps < 3 ? reps : 3;
    if ((rc = time_cost(b, b->cost_c, &b->cv_c, HT_COST_F_NEAREST, reps, cmd, &fn_c)) ||
        (rc = time_cost(b, b->cost_c, &b->cv_c, HT_COST_F_TRILINEAR, reps, cmd, &ft_c)) ||
        (rc = time_cost(b, b->cost_c, &b->cv_c, HT_COST_FD, reps, cmd, &fd_c)) ||
        (rc = time_cost(b, b->cost_c, &b->cv_c, HT_COST_D1_MODEL, slow_reps, cmd, &d1)) ||
        (rc = time_cost(b, b->cost_c, &b->cv_c, HT_COST_D2_MODEL, slow_reps, cmd, &d2)) ||
        (rc = time_cost(b, b->cost_c, &b->cv_c, HT_COST_D1_DATA, slow_reps, cmd, &d1d)) ||
        (rc = time_cost(b, b->cost_c, &b->cv_c, HT_COST_D2_DATA, slow_reps, cmd, &d2d)) ||
        (rc = time_cost(b, b->cost_c, &b->cv_c, HT_COST_SILHOUETTE, reps, cmd, &sil))) {
        goto out;
    }
    if (b->cost_cl) {
        /* F and FD in turn, so that both see the machine in the same state */
        timing t_ft, t_fd;
        ft_cl.batch_s = fd_cl.batch_s = INFINITY;
        for (int round = 0; round < 3; round++) {
            if ((rc = time_cost(b, b->cost_cl, &b->cv_cl, HT_COST_F_TRILINEAR, reps, cmd,
                                &t_ft)) ||
                (rc = time_cost(b, b->cost_cl, &b->cv_cl, HT_COST_FD, reps, cmd, &t_fd)))
                goto out;
            if (t_ft.batch_s < ft_cl.batch_s)
                ft_cl = t_ft;
            if (t_fd.batch_s < fd_cl.batch_s)
                fd_cl = t_fd;
        }
        if ((rc = time_cost(b, b->cost_cl, &b->cv_cl, HT_COST_F_NEAREST, reps, cmd, &fn_cl)))
            goto out;
    }

    /* as in tracking: each F right after the render of its batch, so that
     * the kernel reads tiles fresh from the renderer rather than the ones
     * the repetitions above keep in cache */
    double t_render_fresh = NAN, t_ft_fresh = NAN, t_fd_fresh = NAN;
    {
        const cost_volume *cv = b->cost_cl ? &b->cv_cl : &b->cv_c;
        cost_observation obs = {cv, b->cloud, b->obs, b->cost_cl ? &b->dep_cl : &b->dep_c};
        double *tfd = malloc((size_t)reps * sizeof *tfd);
        double *costs = malloc(n * sizeof *costs);
        if (!costs || !tfd) {
            free(costs);
            free(tfd);
            rc = cli_error(cmd, "out of memory");
            goto out;
        }
        /* each repetition: render, F; render, FD */
        for (int r = 0; r < 2 * reps; r++) {
            const double ta = ht_now_s();
            if (render_batch(b, own, b->rd, n) != HT_OK) {
                free(costs);
                free(tfd);
                rc = cli_error(cmd, "render: %s", b->err);
                goto out;
            }
            const double tb = ht_now_s();
            cost_batch batch = {&b->cam, b->roi, b->lay, b->tiles, n};
            if (cost_eval(own, r % 2 ? HT_COST_FD : HT_COST_F_TRILINEAR, &obs, &batch, costs,
                          b->err, sizeof b->err) != HT_OK) {
                free(costs);
                free(tfd);
                rc = cli_error(cmd, "cost_eval: %s", b->err);
                goto out;
            }
            if (r % 2) {
                tfd[r / 2] = ht_now_s() - tb;
            } else {
                ts[r / 2] = tb - ta;
                tf[r / 2] = ht_now_s() - tb;
            }
        }
        free(costs);
        t_render_fresh = median(ts, reps);
        t_ft_fresh = median(tf, reps);
        t_fd_fresh = median(tfd, reps);
        free(tfd);
    }

    /* the renderer's backends on the same batch, in turn (OSMesa or EGL,
     * the OpenCL ray caster, and EGL beside OSMesa), each render followed by
     * FD as in tracking; and how far apart their depths are from the
     * first's */
    double t_rd[RD_COMPARED], t_rdfd[RD_COMPARED], max_dz[RD_COMPARED];
    rd_renderer *rds[RD_COMPARED] = {b->rd, b->rd_cl, b->rd_egl};
    for (int k = 0; k < RD_COMPARED; k++)
        t_rd[k] = t_rdfd[k] = max_dz[k] = NAN;
    double t_score = NAN, sc_rel = 0; /* scoring in the ray caster, per evaluation */
    int sc_delta = 0;                  /* ... as differences from a reference pose */
    if (b->rd_cl || b->rd_egl) {
        const cost_volume *cv = b->cost_cl ? &b->cv_cl : &b->cv_c;
        cost_observation obs = {cv, b->cloud, b->obs, b->cost_cl ? &b->dep_cl : &b->dep_c};
        float *ref = malloc(b->lay.floats * sizeof *ref);
        double *costs = malloc(n * sizeof *costs);
        double *tb2 = malloc(RD_COMPARED * (size_t)reps * sizeof *tb2);
        double *sc_costs = malloc(n * sizeof *sc_costs), *tsc = malloc((size_t)reps * sizeof *tsc);
        if (!ref || !costs || !tb2 || !sc_costs || !tsc) {
            free(ref);
            free(costs);
            free(tb2);
            free(sc_costs);
            free(tsc);
            rc = cli_error(cmd, "out of memory");
            goto out;
        }
        for (int r = 0; r < reps && rc == CLI_OK; r++) {
            /* the ray caster scoring FD in its kernel (no depth tiles),
             * first in each round; its costs beside the tiles' below */
            const int scoring = b->rd_score && b->cost_cl && b->rd_cl;
            if (scoring) {
                const double ta = ht_now_s();
                if (cost_eval_poses(b->cost_cl, b->rd_score, HT_COST_FD, &obs, &b->cam, &b->roi,
                                    b->geoms, n, sc_costs, NULL, NULL, b->err,
                                    sizeof b->err) != HT_OK) {
                    rc = cli_error(cmd, "scoring in the ray caster: %s", b->err);
                    break;
                }
                tsc[r] = ht_now_s() - ta;
                sc_delta = rd_scored_as_differences(b->rd_score);
            }
            for (int k = 0; k < RD_COMPARED && rc == CLI_OK; k++) {
                if (!rds[k])
                    continue;
                const double ta = ht_now_s();
                if (render_batch(b, own, rds[k], n) != HT_OK) {
                    rc = cli_error(cmd, "render (%s): %s", rd_backend_name(rds[k]), b->err);
                    break;
                }
                const double tm = ht_now_s();
                cost_batch batch = {&b->cam, b->roi, b->lay, b->tiles, n};
                if (cost_eval(own, HT_COST_FD, &obs, &batch, costs, b->err, sizeof b->err) !=
                    HT_OK) {
                    rc = cli_error(cmd, "cost_eval: %s", b->err);
                    break;
                }
                ts[r + k * reps] = tm - ta;
                tb2[r + k * reps] = ht_now_s() - ta;
                if (k == 0 && r == 0)
                    memcpy(ref, b->tiles, b->lay.floats * sizeof *ref);
                if (rds[k] == b->rd_cl && scoring && r == 0)
                    for (size_t i = 0; i < n; i++)
                        sc_rel = fmax(sc_rel, fabs(sc_costs[i] - costs[i]) / fabs(costs[i]));
                if (k > 0 && r == 0) {
                    /* over the pixels either covers: a coverage difference
                     * counts as the depth there (EGL vs OSMesa: 0 = the same
                     * bits); the ray caster, over the pixels both cover */
                    max_dz[k] = 0;
                    for (size_t i = 0; i < b->lay.floats; i++)
                        if (rds[k] == b->rd_egl ? (ref[i] > 0 || b->tiles[i] > 0)
                                                : (ref[i] > 0 && b->tiles[i] > 0))
                            max_dz[k] = fmax(max_dz[k], fabs((double)ref[i] - b->tiles[i]));
                }
            }
        }
        if (rc == CLI_OK && b->rd_score && b->cost_cl && b->rd_cl)
            t_score = median(tsc, reps) / (double)n;
        if (rc == CLI_OK)
            for (int k = 0; k < RD_COMPARED; k++)
                if (rds[k]) {
                    t_rd[k] = median(ts + k * reps, reps) / (double)n;
                    t_rdfd[k] = median(tb2 + k * reps, reps) / (double)n;
                }
        free(ref);
        free(costs);
        free(tb2);
        free(sc_costs);
        free(tsc);
        if (rc != CLI_OK)
            goto out;
    }

    const double nd = (double)n;
    const double per_fn = (b->cost_cl ? fn_cl.batch_s : fn_c.batch_s) / nd;
    const double per_ft = (b->cost_cl ? ft_cl.batch_s : ft_c.batch_s) / nd;
    const double per_fd = (b->cost_cl ? fd_cl.batch_s : fd_c.batch_s) / nd;
    const char *dev = b->cl ? b->cl->device_name : "none";
    if (b->o.json) {
        printf("{\"device\": \"%s\", \"frame_source\": \"%s\", \"frame\": %d, "
               "\"observed_points\": %zu, \"roi\": [%d, %d, %d, %d], \"batch\": %zu, "
               "\"model_points_per_pose\": %.1f, \"voxel_mm\": %g, "
               "\"volume\": [%d, %d, %d], \"work_group\": %zu, \"reps\": %d, "
               "\"statistic\": \"fastest of reps\",\n",
               dev, b->o.seq ? b->o.seq : "rendered", b->o.seq ? b->o.frame : -1, b->na,
               b->roi.u0, b->roi.v0, b->roi.w, b->roi.h, n, (double)model_pts / nd,
               b->o.voxel_mm, grid.nx, grid.ny, grid.nz, wg, reps);
        printf(" \"per_eval_s\": {\"f_nearest_cl\": %.4g, \"f_trilinear_cl\": %.4g, "
               "\"fd_cl\": %.4g, \"f_nearest_c\": %.4g, \"f_trilinear_c\": %.4g, "
               "\"fd_c\": %.4g, \"d1\": %.4g, \"d1_d2_bruteforce\": %.4g, \"d2\": %.4g, "
               "\"d1_data\": %.4g, \"d2_data\": %.4g, \"silhouette\": %.4g, "
               "\"render\": %.4g},\n",
               fn_cl.batch_s / nd, ft_cl.batch_s / nd, fd_cl.batch_s / nd, fn_c.batch_s / nd,
               ft_c.batch_s / nd, fd_c.batch_s / nd, d1.batch_s / nd, t_d1_brute,
               d2.batch_s / nd, d1d.batch_s / nd, d2d.batch_s / nd, sil.batch_s / nd,
               t_render / nd);
        printf(" \"ratio_to_f_trilinear\": {\"d1\": %.4g, \"d2\": %.4g, \"f_nearest\": %.4g, "
               "\"fd\": %.4g, \"fd_fresh\": %.4g, \"d1_data\": %.4g, \"d2_data\": %.4g},\n",
               d1.batch_s / nd / per_ft, d2.batch_s / nd / per_ft, per_fn / per_ft,
               per_fd / per_ft, t_fd_fresh / t_ft_fresh, d1d.batch_s / nd / per_ft,
               d2d.batch_s / nd / per_ft);
        printf(" \"kernel_points_per_s\": {\"nearest\": %.4g, \"trilinear\": %.4g},\n",
               (double)model_pts / fn_cl.batch_s, (double)model_pts / ft_cl.batch_s);
        printf(" \"c_points_per_s\": {\"nearest\": %.4g, \"trilinear\": %.4g},\n",
               (double)model_pts / fn_c.batch_s, (double)model_pts / ft_c.batch_s);
        printf(" \"batch_s\": {\"render\": %.4g, \"f_trilinear\": %.4g, "
               "\"reduce_share_of_render\": %.4g},\n",
               t_render, per_ft * nd, per_ft * nd / t_render);
        printf(" \"fresh_batch_median_s\": {\"render\": %.4g, \"f_trilinear\": %.4g, "
               "\"fd\": %.4g, \"reduce_share_of_render\": %.4g},\n",
               t_render_fresh, t_ft_fresh, t_fd_fresh, t_ft_fresh / t_render_fresh);
        printf(" \"setup_s\": {\"volume_cl\": %.4g, \"volume_c\": %.4g, \"d1_d2_grid\": %.4g, "
               "\"observed_depth\": %.4g},\n",
               t_vol_cl, t_vol_c, t_cloud, t_depth);
        char j[3][32];
        /* osmesa_*: the first GL renderer's (EGL's in a build without
         * OSMesa, gl_renderer says); egl_*: EGL beside OSMesa (null when
         * not both are built); max_depth_difference_mm: opencl vs it */
        printf(" \"renderer_backends_per_eval_median_s\": {\"gl_renderer\": \"%s\", "
               "\"osmesa_render\": %.4g, "
               "\"opencl_render\": %.4g, \"osmesa_render_fd\": %.4g, \"opencl_render_fd\": "
               "%.4g, \"render_speedup\": %.4g, \"render_fd_speedup\": %.4g, "
               "\"max_depth_difference_mm\": %.4g, \"egl_render\": %s, "
               "\"egl_render_fd\": %s, \"egl_max_depth_difference_mm\": %s},\n",
               rd_backend_name(b->rd), t_rd[0], t_rd[1], t_rdfd[0], t_rdfd[1],
               t_rd[0] / t_rd[1], t_rdfd[0] / t_rdfd[1], max_dz[1], json_num(t_rd[2], j[0]),
               json_num(t_rdfd[2], j[1]), json_num(max_dz[2], j[2]));
        /* FD scored in the ray caster's kernel, against render + FD on the
         * tiles (OpenCL, and the GL renderer) */
        char js[4][32];
        printf(" \"scoring_in_ray_caster_per_eval_median_s\": {\"fd\": %s, "
               "\"speedup_over_opencl_render_fd\": %s, \"speedup_over_gl_render_fd\": %s, "
               "\"max_relative_cost_difference\": %s, \"as_differences\": %s},\n",
               json_num(t_score, js[0]), json_num(t_rdfd[1] / t_score, js[1]),
               json_num(t_rdfd[0] / t_score, js[2]),
               json_num(isnan(t_score) ? NAN : sc_rel, js[3]), sc_delta ? "true" : "false");
        printf(" \"cost_of_own_pose\": {\"f_trilinear\": %.4g, \"f_nearest\": %.4g, "
               "\"d1\": %.4g, \"d2\": %.4g, \"silhouette\": %.4g}}\n",
               ft_c.cost0, fn_c.cost0, d1.cost0, d2.cost0, sil.cost0);
    } else {
        printf("cost benchmark: %s frame%s, %zu observed points, ROI %dx%d at (%d, %d)\n",
               b->o.seq ? b->o.seq : "rendered", b->o.seq ? "" : " (paper pose, mid-closing)",
               b->na, b->roi.w, b->roi.h, b->roi.u0, b->roi.v0);
        printf("batch of %zu poses, %.0f model points a pose; volume %dx%dx%d of %g mm; "
               "OpenCL device: %s, %zu work-items a pose; best of %d\n\n",
               n, (double)model_pts / nd, grid.nx, grid.ny, grid.nz, b->o.voxel_mm, dev, wg, reps);
        printf("%-28s %12s %12s\n", "per evaluation", "time", "x F_tri");
        const struct {
            const char *name;
            double t;
        } rows[] = {
            {"F nearest, OpenCL batched", fn_cl.batch_s / nd},
            {"F trilinear, OpenCL batched", ft_cl.batch_s / nd},
            {"FD (two-sided), OpenCL", fd_cl.batch_s / nd},
            {"F nearest, C", fn_c.batch_s / nd},
            {"F trilinear, C", ft_c.batch_s / nd},
            {"FD (two-sided), C", fd_c.batch_s / nd},
            {"d1 model->data (grid)", d1.batch_s / nd},
            {"d1 and d2 brute force", t_d1_brute},
            {"d2 model->data (early brk)", d2.batch_s / nd},
            {"d1 data->model (paper)", d1d.batch_s / nd},
            {"d2 data->model (paper)", d2d.batch_s / nd},
            {"silhouette", sil.batch_s / nd},
            {"render (for comparison)", t_render / nd},
        };
        for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
            if (isnan(rows[i].t))
                continue;
            printf("%-28s %9.2f us %12.1f\n", rows[i].name, 1e6 * rows[i].t, rows[i].t / per_ft);
        }
        printf("\nkernel throughput: %.3g model points/s (nearest), %.3g (trilinear); "
               "C: %.3g, %.3g\n",
               (double)model_pts / fn_cl.batch_s, (double)model_pts / ft_cl.batch_s,
               (double)model_pts / fn_c.batch_s, (double)model_pts / ft_c.batch_s);
        printf("one batch, tiles in cache: render %.2f ms, F trilinear %.3f ms = %.1f%% of the render\n",
               1e3 * t_render, 1e3 * per_ft * nd, 100 * per_ft * nd / t_render);
        printf("render then F, as in tracking (median of %d): render %.2f ms, F trilinear "
               "%.3f ms = %.1f%% of the render\n",
               reps, 1e3 * t_render_fresh, 1e3 * t_ft_fresh, 100 * t_ft_fresh / t_render_fresh);
        printf("FD / F trilinear on the same batch: %.3f (tiles in cache), %.3f (fresh tiles, "
               "median)\n", per_fd / per_ft, t_fd_fresh / t_ft_fresh);
        printf("per frame: volume %.2f ms (OpenCL), %.2f ms (C); d1/d2 grid %.2f ms\n",
               1e3 * t_vol_cl, 1e3 * t_vol_c, 1e3 * t_cloud);
        if (!isnan(t_rd[1]))
            printf("renderer backends, per evaluation (median of %d, in turn): render %.1f us "
                   "(%s) vs %.1f us (opencl) = %.2fx; render + FD %.1f vs %.1f us = "
                   "%.2fx; depths differ by at most %.2g mm\n",
                   reps, 1e6 * t_rd[0], rd_backend_name(b->rd), 1e6 * t_rd[1],
                   t_rd[0] / t_rd[1], 1e6 * t_rdfd[0], 1e6 * t_rdfd[1], t_rdfd[0] / t_rdfd[1],
                   max_dz[1]);
        if (!isnan(t_score))
            printf("scoring in the ray caster (no depth tiles%s), per evaluation (median of "
                   "%d, in turn): render + FD %.1f us = %.2fx the OpenCL render + FD, %.2fx "
                   "%s's; costs differ from the tiles' by at most %.2g (relative)\n",
                   sc_delta ? "; as differences from a reference pose" : "", reps,
                   1e6 * t_score, t_rdfd[1] / t_score, t_rdfd[0] / t_score,
                   rd_backend_name(b->rd), sc_rel);
        if (!isnan(t_rd[2]))
            printf("GL renderers, per evaluation (median of %d, in turn): render %.1f us "
                   "(osmesa) vs %.1f us (egl) = %.2fx; render + FD %.1f vs %.1f us; depths "
                   "differ by at most %.2g mm\n",
                   reps, 1e6 * t_rd[0], 1e6 * t_rd[2], t_rd[0] / t_rd[2], 1e6 * t_rdfd[0],
                   1e6 * t_rdfd[2], max_dz[2]);
        printf("cost of the frame's own pose: F_tri %.3f, F_near %.3f, d1 %.3f, d2 %.3f mm, "
               "silhouette %.4f\n",
               ft_c.cost0, fn_c.cost0, d1.cost0, d2.cost0, sil.cost0);
    }
out:
    destroy(b);
    free(b);
    return rc;
}
