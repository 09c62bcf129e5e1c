/* The tracking options shared by `httrack track` and `httrack calibrate`. */
#define _GNU_SOURCE
#include "track_opts.h"

#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "seq.h"

static const struct {
    const char *name;
    ht_cost cost;
} cost_names[] = {{"fd", HT_COST_FD},
                  {"f", HT_COST_F_TRILINEAR},
                  {"f-trilinear", HT_COST_F_TRILINEAR},
                  {"f-nearest", HT_COST_F_NEAREST},
                  {"d1", HT_COST_D1_DATA},
                  {"d2", HT_COST_D2_DATA},
                  {"d1-model", HT_COST_D1_MODEL},
                  {"d2-model", HT_COST_D2_MODEL},
                  {"silhouette", HT_COST_SILHOUETTE}};

const char *track_cost_name(ht_cost c)
{
    for (size_t i = 0; i < sizeof cost_names / sizeof cost_names[0]; i++)
        if (cost_names[i].cost == c)
            return cost_names[i].name;
    return "?";
}

enum {
    O_INIT = 256, O_COST, O_VOXEL, O_ALTS, O_ALT_TOL, O_SHRINK, O_EV_PALM, O_EV_FING,
    O_SIZE_TOL, O_SPEC, O_RESTARTS, O_NO_PREDICT, O_PALM_FIRST, O_SHAPE, O_BACKEND,
    O_DEVICE, O_FD_W, O_FD_TAU, O_SEG, O_DMIN, O_DMAX, O_PALM_MM, O_PALM_RAD, O_FING_RAD,
    O_CAMERA, O_DSCALE, O_DFORMAT, O_SEGMENT, O_REINIT, O_RENDERER, O_SIZE_TOL_MAX,
    O_SCORE_PIXELS, O_SEARCH_THREADS, O_CONTRACTION, O_NO_REUSE, O_PALM_MOTION
};

const struct option track_opts[TRACK_OPTS_COUNT] = {
    {"init", required_argument, 0, O_INIT},
    {"cost", required_argument, 0, O_COST},
    {"voxel", required_argument, 0, O_VOXEL},
    {"alternations", required_argument, 0, O_ALTS},
    {"alternation-tol", required_argument, 0, O_ALT_TOL},
    {"step-shrink", required_argument, 0, O_SHRINK},
    {"max-evals-palm", required_argument, 0, O_EV_PALM},
    {"max-evals-fingers", required_argument, 0, O_EV_FING},
    {"size-tol", required_argument, 0, O_SIZE_TOL},
    {"size-tol-max", required_argument, 0, O_SIZE_TOL_MAX},
    {"score-pixels", required_argument, 0, O_SCORE_PIXELS},
    {"search-threads", required_argument, 0, O_SEARCH_THREADS},
    {"contraction", required_argument, 0, O_CONTRACTION},
    {"palm-step-motion", required_argument, 0, O_PALM_MOTION},
    {"speculative", no_argument, 0, O_SPEC},
    {"no-reuse", no_argument, 0, O_NO_REUSE},
    {"restarts", required_argument, 0, O_RESTARTS},
    {"no-predict", no_argument, 0, O_NO_PREDICT},
    {"palm-first", no_argument, 0, O_PALM_FIRST},
    {"shape", required_argument, 0, O_SHAPE},
    {"backend", required_argument, 0, O_BACKEND},
    {"device", required_argument, 0, O_DEVICE},
    {"fd-weight", required_argument, 0, O_FD_W},
    {"fd-tau", required_argument, 0, O_FD_TAU},
    {"segment-margin", required_argument, 0, O_SEG},
    {"depth-min", required_argument, 0, O_DMIN},
    {"depth-max", required_argument, 0, O_DMAX},
    {"renderer", required_argument, 0, O_RENDERER},
    {"palm-step-mm", required_argument, 0, O_PALM_MM},
    {"palm-step-rad", required_argument, 0, O_PALM_RAD},
    {"finger-step-rad", required_argument, 0, O_FING_RAD},
    {"camera", required_argument, 0, O_CAMERA},
    {"depth-scale", required_argument, 0, O_DSCALE},
    {"depth-format", required_argument, 0, O_DFORMAT},
    {"segment", required_argument, 0, O_SEGMENT},
    {"reinit-below", required_argument, 0, O_REINIT},
};

void track_cli_default(track_cli *tc)
{
    memset(tc, 0, sizeof *tc);
    ht_options_default(&tc->opt);
    tc->src.encoding = -1;
    tc->segment = -1;
}

void track_opts_help(FILE *f)
{
    fprintf(f,
        "Camera and depth (over the sequence's camera.json):\n"
        "      --camera NAME       a sensor's intrinsics and depth format: kinect1 (the\n"
        "                          NYU hand dataset's Kinect v1), sr300, sr305 (Intel\n"
        "                          RealSense, raw units of 0.125 mm), qvga (htrack's\n"
        "                          QVGA mode), paper; camera.json is then not needed\n"
        "      --depth-scale MM    mm per stored depth unit (camera.json's\n"
        "                          depth_scale_mm; default 1; 0.125 for RealSense raw\n"
        "                          frames, 1000 for .npy frames in metres)\n"
        "      --depth-format NAME gray16 (16-bit grayscale PNG or .npy; default) or\n"
        "                          nyu_rgb (8-bit RGB PNG, depth = 256 G + B)\n"
        "      --depth-min MM      observed depth range kept (default: camera.json's\n"
        "      --depth-max MM      depth_min_mm/depth_max_mm or the preset's, else 100\n"
        "                          and 2000)\n"
        "\n");
    fprintf(f,
        "Tracking options:\n"
        "      --init CSV          start pose: the first row of this poses.csv\n"
        "                          (default: the sequence's own poses.csv, else\n"
        "                          found in the first frame alone: ht_initialize())\n"
        "      --segment WHEN      find the hand in each whole frame first\n"
        "                          (ht_segment_hand(): the nearest hand-sized blob,\n"
        "                          the forearm cut past the wrist; the tracker's\n"
        "                          re-initialisation sees the whole frame, whose\n"
        "                          forearm tells the fingers' end): on, off, or auto\n"
        "                          (default: on when the start pose is found, for a\n"
        "                          camera's raw frames; off for a given start)\n"
        "      --reinit-below X    loss detection: when under X of the observed hand\n"
        "                          pixels, or of the model's, lie within 10 mm of\n"
        "                          each other, or no hand pixel is near the last\n"
        "                          pose, find the pose from the frame alone and keep\n"
        "                          the better (default 0.75; 0: never)\n"
        "      --cost NAME         fd (default: F plus the data-to-model term, both\n"
        "                          ways), f (the paper's F, model to data, trilinear\n"
        "                          lookups), f-nearest (F, nearest voxel), d1, d2 (the\n"
        "                          paper's eq. 1 and 2, exact, data to model), d1-model,\n"
        "                          d2-model (the same, model to data), silhouette\n"
        "      --fd-weight W       fd = F + W * D (default 1; 0 gives F)\n"
        "      --fd-tau MM         fd's truncation of each pixel's depth difference and\n"
        "                          the cost of an unexplained pixel (default 25)\n"
        "      --shape SHAPE       hand shape of the tracker's model: a JSON file (e.g.\n"
        "                          one that `httrack calibrate` wrote), or the name of a\n"
        "                          shipped shape: default, large (5%% larger, longer\n"
        "                          middle and little fingers); NAME.json is looked for\n"
        "                          in $HANDTRACK_SHAPE_PATH, then share/handtrack/shapes\n"
        "                          of the install\n"
        "      --segment-margin MM keep observed pixels within MM of the previous pose's\n"
        "                          model box (default 40; 0: the depth range only, for\n"
        "                          frames that are already masked to the hand)\n");
    fprintf(f,
        "      --voxel MM          distance volume voxel side (default 2)\n"
        "      --alternations N    at most N rounds of palm step + finger step per\n"
        "                          frame (default 6); a round that lowers the cost by\n"
        "                          less than --alternation-tol (default 0.01, relative)\n"
        "                          is the last\n"
        "      --alternation-tol X\n"
        "      --step-shrink X     each round starts with the last one's simplex steps\n"
        "                          times X (default 0.5)\n"
        "      --palm-step-mm MM   start simplex steps: palm translation (default 8),\n"
        "      --palm-step-rad R   palm rotation (default 0.08), finger angles\n"
        "      --finger-step-rad R (default 0.25)\n"
        "      --palm-step-motion X  a frame's palm steps start at X times the palm's\n"
        "                          last frame-to-frame motion (its largest parameter\n"
        "                          change, in start steps), within 1/4 and 1 of the\n"
        "                          start steps above, and stop at the same simplex\n"
        "                          size (default 0: the start steps always; 4: a\n"
        "                          still palm starts at a quarter, measured 6%% fewer\n"
        "                          evaluations on the paper sequences, worst frames\n"
        "                          less sure)\n"
        "      --max-evals-palm N  evaluation budget of each palm step (default 400)\n"
        "      --max-evals-fingers N  same for each finger step (default 1200)\n"
        "      --size-tol X        stop a step when the simplex is X times its start\n"
        "                          size (default 0.015625 = 1/64)\n"
        "      --size-tol-max X    a later round stops where the first did (the same\n"
        "                          simplex size), but at most at X of its own start\n"
        "                          (default 0.015625: every round at --size-tol of its\n"
        "                          start; 0.0625: about a quarter fewer evaluations,\n"
        "                          finger angles less precise)\n"
        "      --score-pixels N    score the poses on every s-th pixel of every s-th\n"
        "                          row, s the largest step (at most 8) that keeps at\n"
        "                          least N of the segmented hand's pixels (default\n"
        "                          2500, about the paper's 320x240 hand: every pixel\n"
        "                          there, every other one at 640x480); 0: every pixel\n"
        "      --search-threads N  2 (default): the first round's two step orders run\n"
        "                          on two threads with the OpenCL ray caster (the same\n"
        "                          poses as one after the other); 1: one thread\n"
        "      --contraction X     a step that finds no better point shrinks its\n"
        "                          simplex to X (default 0.5; 0.25: a quarter fewer\n"
        "                          evaluations, measured less precise at 640x480 and\n"
        "                          from a start far off; the start pose's search\n"
        "                          keeps 0.5)\n"
        "      --speculative       Torczon's speculative batches of 3n points\n"
        "      --no-reuse          score every candidate, also one equal to a pose the\n"
        "                          same step scored a batch or two before (default:\n"
        "                          reuse that score; about 5%% fewer evaluations)\n"
        "      --palm-first        only palm step then finger step in the first round\n"
        "                          (default: also the other order, keep the better)\n"
        "      --no-predict        start each frame from the previous pose, without the\n"
        "                          constant-velocity prediction\n"
        "      --restarts N        restart a converged step from its best point with\n"
        "                          the start steps, up to N times (default 0)\n"
        "      --backend NAME      auto (default), opencl or c\n");
    fprintf(f,
        "      --device SEL        OpenCL device: \"P:D\" or a name substring\n"
        "                          (default: $HT_OPENCL_DEVICE, then the first)\n"
        "      --renderer NAME     depth renderer of the candidate poses: auto\n"
        "                          (default: opencl when the backend is OpenCL, else\n"
        "                          osmesa, else egl), opencl (the ray caster of\n"
        "                          kernels/render.cl on the OpenCL device), osmesa\n"
        "                          (OSMesa's shaders; the same quadrics, depth within\n"
        "                          0.001 mm) or egl (the same shaders on a headless\n"
        "                          EGL context, for Mesa without OSMesa; httrack info\n"
        "                          lists the renderers built)\n");
}

static const char *opt_name(int c)
{
    for (size_t i = 0; i < TRACK_OPTS_COUNT; i++)
        if (track_opts[i].val == c)
            return track_opts[i].name;
    return "?";
}

/* --NAME X with X in (0, 1): the simplex tolerances and the contraction. */
static int open_unit_option(const char *cmd, const char *name, const char *arg, double *out)
{
    double v = 0;
    if (cli_parse_double(arg, &v) || !(v > 0) || v >= 1)
        return cli_usage_error(cmd, "--%s wants a number in (0, 1), not '%s'", name, arg);
    *out = v;
    return 0;
}

int track_opts_handle(const char *cmd, int c, const char *arg, track_cli *tc)
{
    ht_options *o = &tc->opt;
    double v = 0;
    int iv = 0;
    const char *name = opt_name(c);
    switch (c) {
    case O_INIT: tc->init = arg; return 0;
    case O_SHAPE: tc->shape_path = arg; return 0;
    case O_DEVICE: o->opencl_device = arg; return 0;
    case O_CAMERA: case O_DSCALE: case O_DFORMAT:
        return seq_source_option(cmd, name, arg, &tc->src);
    case O_REINIT:
        if (cli_parse_double(arg, &v) || v < 0 || v > 1)
            return cli_usage_error(cmd, "--reinit-below wants a number in [0, 1], not '%s'",
                                   arg);
        o->reinit_below = v;
        return 0;
    case O_SEGMENT:
        if (!strcmp(arg, "on")) tc->segment = 1;
        else if (!strcmp(arg, "off")) tc->segment = 0;
        else if (!strcmp(arg, "auto")) tc->segment = -1;
        else return cli_usage_error(cmd, "--segment is on, off or auto, not '%s'", arg);
        return 0;
    case O_SPEC: o->speculative = 1; return 0;
    case O_NO_REUSE: o->reuse_points = 0; return 0;
    case O_NO_PREDICT: o->predict = 0; return 0;
    case O_PALM_FIRST: o->both_orders = 0; return 0;
    case O_COST:
        for (size_t i = 0; i < sizeof cost_names / sizeof cost_names[0]; i++)
            if (!strcmp(arg, cost_names[i].name)) {
                o->cost = cost_names[i].cost;
                return 0;
            }
        return cli_usage_error(cmd, "unknown --cost '%s' (fd, f, f-nearest, d1, d2, d1-model, "
                               "d2-model, silhouette)", arg);
    case O_RENDERER:
        return cli_parse_renderer(cmd, arg, &o->renderer);
    case O_BACKEND:
        if (!strcmp(arg, "auto")) o->backend = HT_BACKEND_AUTO;
        else if (!strcmp(arg, "opencl")) o->backend = HT_BACKEND_OPENCL;
        else if (!strcmp(arg, "c")) o->backend = HT_BACKEND_C;
        else return cli_usage_error(cmd, "--backend is auto, opencl or c, not '%s'", arg);
        return 0;
    /* whole numbers >= 1 (restarts >= 0) */
    case O_ALTS: case O_EV_PALM: case O_EV_FING: case O_RESTARTS:
        if (cli_parse_int(arg, &iv) || iv < (c == O_RESTARTS ? 0 : 1))
            return cli_usage_error(cmd, "--%s wants an integer >= %d, not '%s'", name,
                                   c == O_RESTARTS ? 0 : 1, arg);
        if (c == O_ALTS) o->alternations = iv;
        if (c == O_EV_PALM) o->max_evals_palm = iv;
        if (c == O_EV_FING) o->max_evals_fingers = iv;
        if (c == O_RESTARTS) o->restarts = iv;
        return 0;
    /* numbers > 0 */
    case O_VOXEL: case O_FD_TAU: case O_PALM_MM: case O_PALM_RAD: case O_FING_RAD:
        if (cli_parse_double(arg, &v) || !(v > 0))
            return cli_usage_error(cmd, "--%s wants a number > 0, not '%s'", name, arg);
        if (c == O_VOXEL) o->voxel_mm = v;
        if (c == O_FD_TAU) o->fd_tau_mm = v;
        if (c == O_PALM_MM) o->palm_step_mm = v;
        if (c == O_PALM_RAD) o->palm_step_rad = v;
        if (c == O_FING_RAD) o->finger_step_rad = v;
        return 0;
    /* numbers >= 0 */
    case O_FD_W: case O_SEG: case O_DMIN: case O_DMAX: case O_PALM_MOTION:
        if (cli_parse_double(arg, &v) || v < 0)
            return cli_usage_error(cmd, "--%s wants a number >= 0, not '%s'", name, arg);
        if (c == O_PALM_MOTION) o->palm_step_motion = v;
        if (c == O_FD_W) o->fd_weight = v;
        if (c == O_SEG) o->segment_margin_mm = v;
        if (c == O_DMIN) o->depth_min_mm = v;
        if (c == O_DMAX) o->depth_max_mm = v;
        if (c == O_DMIN || c == O_DMAX) tc->range_given = 1;
        return 0;
    case O_ALT_TOL:
        if (cli_parse_double(arg, &v) || v < 0 || v >= 1)
            return cli_usage_error(cmd, "--alternation-tol wants a number in [0, 1), not '%s'",
                                   arg);
        o->alternation_tol = v;
        return 0;
    case O_SHRINK:
        if (cli_parse_double(arg, &v) || !(v > 0) || v > 1)
            return cli_usage_error(cmd, "--step-shrink wants a number in (0, 1], not '%s'", arg);
        o->step_shrink = v;
        return 0;
    case O_SIZE_TOL:
        return open_unit_option(cmd, name, arg, &o->size_tol);
    case O_SIZE_TOL_MAX:
        return open_unit_option(cmd, name, arg, &o->size_tol_max);
    case O_SCORE_PIXELS:
        if (cli_parse_int(arg, &iv) || iv < 0 || iv > 10000000)
            return cli_usage_error(cmd, "--score-pixels wants an integer in 0..10000000, not '%s'",
                                   arg);
        o->score_pixels = iv;
        return 0;
    case O_SEARCH_THREADS:
        if (cli_parse_int(arg, &iv) || iv < 1 || iv > 2)
            return cli_usage_error(cmd, "--search-threads wants 1 or 2, not '%s'", arg);
        o->search_threads = iv;
        return 0;
    case O_CONTRACTION:
        return open_unit_option(cmd, name, arg, &o->contraction);
    }
    return -1;
}

int track_cli_check_args(const char *cmd, int argc, char **argv, const char *out,
                         const char *out_what, const track_cli *tc)
{
    (void)argv;
    if (optind + 1 != argc)
        return cli_usage_error(cmd, optind >= argc ? "the sequence folder is missing"
                                                   : "one sequence folder, please");
    if (!out)
        return cli_usage_error(cmd, "the output %s is missing (-o)", out_what);
    char err[2048];
    if (ht_options_check(&tc->opt, err, sizeof err) != HT_OK)
        return cli_usage_error(cmd, "%s", err);
    return CLI_OK;
}

int track_cli_finish(const char *cmd, track_cli *tc, const seq_dir *seq, const ht_pose *gt,
                     ht_hand_shape *shape, ht_pose *start)
{
    char err[2048];
    if (!tc->range_given && seq->fmt.max_mm > 0) {
        tc->opt.depth_min_mm = seq->fmt.min_mm;
        tc->opt.depth_max_mm = seq->fmt.max_mm;
    }
    if (ht_options_check(&tc->opt, err, sizeof err) != HT_OK)
        return cli_usage_error(cmd, "%s", err);
    ht_hand_shape_default(shape);
    if (tc->shape_path &&
        cli_read_shape(tc->shape_path, shape, err, sizeof err) != HT_OK)
        return cli_error(cmd, "%s", err);
    if (tc->init) {
        ht_pose *p = NULL;
        size_t n = 0, first = 0; /* its first pose, whatever its frame */
        if (seq_read_poses(tc->init, &p, &n, &first, err, sizeof err))
            return cli_error(cmd, "%s", err);
        if (n == 0) {
            free(p);
            return cli_error(cmd, "%s has no pose", tc->init);
        }
        *start = p[0];
        free(p);
    } else if (gt) {
        *start = *gt;
    } else {
        ht_pose_default(start); /* replaced by ht_initialize() on the first frame */
        tc->auto_init = 1;
    }
    if (tc->segment < 0)
        tc->segment = tc->auto_init;
    return CLI_OK;
}

void track_warn_fallbacks(const char *cmd, ht_tracker *t)
{
    const char *device = ht_tracker_device(t);
    if (!strncmp(device, "C (no OpenCL", 12)) {
        fprintf(stderr, "httrack %s: warning: %s; using the plain-C fallback\n", cmd, device);
        return;
    }
    const char *renderer = ht_tracker_renderer(t);
    if (!renderer || strncmp(device, "OpenCL", 6) != 0)
        return;
    const char *note = ht_tracker_renderer_note(t);
    if (*note)
        fprintf(stderr, "httrack %s: warning: %s; rendering with %s, several times slower\n",
                cmd, note, renderer);
}
