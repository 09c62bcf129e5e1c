/* httrack track: track a sequence folder, frame after frame. */
#define _GNU_SOURCE
#include <cjson/cJSON.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "image_io.h"
#include "results.h"
#include "seq.h"
#include "track_opts.h"
#include "volume.h"
#include "util.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack track SEQ_DIR -o OUT_DIR [OPTIONS]\n"
        "\n"
        "Tracks the hand through the depth frames of SEQ_DIR (the sequence format\n"
        "of the README) and writes OUT_DIR/poses.csv, OUT_DIR/keypoints.csv and\n"
        "OUT_DIR/stats.csv (per frame: status, cost, evaluations, times), one row\n"
        "a frame appended as it is tracked, and OUT_DIR/run.json (what made them).\n"
        "Each frame starts from the previous frame's pose; the first starts from\n"
        "--init, else the ground truth's first pose (SEQ_DIR/poses.csv), else the\n"
        "pose found in the first frame with a hand (no pose given).\n"
        "\n"
        "Nothing is lost or overwritten:\n"
        "  - OUT_DIR may not be SEQ_DIR or inside it (its poses.csv and keypoints.csv\n"
        "    are the ground truth), and an OUT_DIR that holds results is refused\n"
        "    unless --force (they and eval's files are removed first) or --resume;\n"
        "  - the three files always hold the same frames: on SIGINT or SIGTERM the\n"
        "    run stops at once, says how many frames it kept and exits 130 or 143;\n"
        "    on a full disk the frame being written is taken back from all three\n"
        "    and the run exits 1 naming the file; a run killed outright leaves at\n"
        "    most that frame's rows unequal, and --resume cuts them back;\n"
        "  - --resume checks run.json (the same sequence, frames, camera, shape\n"
        "    and options) and continues after the last frame kept, with the same\n"
        "    poses, bit for bit, as a run that was never stopped.\n"
        "Where SEQ_DIR/mask/NNNNNN.png is there (a grayscale PNG, 0 = not the\n"
        "hand, the camera's size), only its pixels of frame NNNNNN are observed,\n"
        "in place of --segment's whole-frame segmentation.\n"
        "A missing or broken depth file is a failed frame (exit status 1): its\n"
        "row carries the previous pose; missing files are reported in one line,\n"
        "not one each.\n"
        "\n"
        "Options:\n"
        "  -o, --output DIR        output folder (created)\n"
        "      --force             replace the results OUT_DIR holds\n"
        "      --resume            continue the run whose results OUT_DIR holds\n"
        "      --frames N | A:B    track only the first N frames, or frames A..B-1\n"
        "                          (A: from A to the end, :B the first B); the\n"
        "                          files then hold rows for frames A..B-1, numbered\n"
        "                          so (eval and overlay read them so), and the start\n"
        "                          pose is the ground truth's of frame A, else\n"
        "                          --init's first, else found in the frames\n"
        "      --calibrate N       first fit the hand's size: track the first N\n"
        "                          frames, fit the shape to them (as `httrack\n"
        "                          calibrate`), write OUT_DIR/shape.json, then track\n"
        "                          them again from the first with that shape\n"
        "  -q, --quiet             no progress, only the summary\n"
        "  -h, --help              this text\n"
        "\n");
    track_opts_help(f);
    fprintf(f,
        "\n"
        "Example:\n"
        "  httrack synth -o seq && httrack track seq -o out && httrack eval out seq\n"
        "  httrack track seq -o out --calibrate 10     # a hand of unknown size\n"
        "  httrack track long -o out   # ^C after a while, then:\n"
        "  httrack track long -o out --resume\n");
}

/* SIGINT and SIGTERM: the run stops at once, unless a frame's rows are
 * being appended, in which case it stops right after them. The message is
 * made after every frame, so that the handler only has to write it. */
static volatile sig_atomic_t g_writing, g_pending;
static char g_stop_msg[4600];
static volatile size_t g_stop_len;

static void stop_now(int sig)
{
    static const char intr[] = "httrack track: interrupted (SIGINT): ",
                      term[] = "httrack track: terminated (SIGTERM): ";
    const char *head = sig == SIGINT ? intr : term;
    ssize_t w = write(2, head, (sig == SIGINT ? sizeof intr : sizeof term) - 1);
    w = write(2, g_stop_msg, g_stop_len);
    (void)w;
    _exit(128 + sig);
}

static void on_signal(int sig)
{
    if (g_writing)
        g_pending = sig;
    else
        stop_now(sig);
}

/* The text the handler writes: kept frames once the results exist, else
 * (kept == SIZE_MAX) that nothing was written yet. */
static void set_stop_msg(int tty, size_t kept, const char *out)
{
    const int n =
        kept == SIZE_MAX
            ? snprintf(g_stop_msg, sizeof g_stop_msg,
                       "stopped before frame 0; nothing written to %s\n", out)
            : snprintf(g_stop_msg, sizeof g_stop_msg,
                       "%s%zu frame%s kept in %s (poses.csv, keypoints.csv and stats.csv "
                       "alike)%s\n", tty ? "\n" : "", kept, kept == 1 ? "" : "s", out,
                       kept ? "; continue with --resume" : "");
    g_stop_len = n < 0 ? 0 : (size_t)n < sizeof g_stop_msg ? (size_t)n : sizeof g_stop_msg - 1;
}

/* Tracks frames [from, n) from *pose with the tracker's shape. Results go to
 * rows/poses/kp (entry i - base for frame i) and, when res is not NULL, are
 * appended to the result files frame by frame; rows[i - base].status says
 * how frame i went.
 * need_init: no start pose yet (the first frame with a hand gives it). */
typedef struct track_run {
    const char *cmd, *out;
    seq_dir *seq;
    ht_tracker *t;
    const track_cli *tc;
    uint16_t *depth, *hand; /* the frame, and its hand when --segment */
    uint8_t *mask;          /* the frame's mask/NNNNNN.png, where there is one */
    ht_pose *poses;
    double *kp;
    frame_row *rows;
    size_t base; /* the run's first frame (--frames A:B: A); entry 0 of the arrays */
    int tty;
} track_run;

static int track_frames(track_run *r, size_t from, size_t n, ht_pose pose, int need_init,
                        results *res, const char *label)
{
    char path[4200], err[2048];
    ht_hand_shape shape;
    ht_tracker_get_shape(r->t, &shape);
    const double t0 = ht_now_s();
    if (res)
        set_stop_msg(r->tty, res->rows, r->out);
    for (size_t i = from; i < n; i++) {
        ht_status s;
        int initialized = 0;
        const size_t e = i - r->base; /* frame i's entry */
        memset(&r->rows[e].st, 0, sizeof r->rows[e].st);
        if (!r->seq->present[i]) { /* reported once for all before the run */
            s = HT_ERR_IO;
            goto row;
        }
        s = seq_read_depth(r->seq, i, r->depth, path, sizeof path, err, sizeof err);
        if (s != HT_OK) {
            fprintf(stderr, "%shttrack track: frame %zu (%s) skipped: %s\n", r->tty ? "\n" : "",
                    i, path, err);
            goto row;
        }
        const uint16_t *frame = r->depth;
        char mpath[4200];
        s = seq_read_mask(r->seq, i, r->mask, mpath, sizeof mpath, err, sizeof err);
        if (s == HT_OK) {
            /* the sequence's own mask: the hand, whatever --segment says */
            const size_t np = (size_t)r->seq->cam.width * r->seq->cam.height;
            for (size_t j = 0; j < np; j++)
                r->depth[j] = r->mask[j] ? r->depth[j] : 0;
        } else if (s != HT_ERR_EMPTY) {
            fprintf(stderr, "%shttrack track: frame %zu skipped: %s\n", r->tty ? "\n" : "", i,
                    err);
            goto row;
        } else if (r->tc->segment && !r->tc->opt.segment_frame) {
            /* the hand in the whole frame; none found: a frame without hand */
            ht_segment_options so;
            ht_segment_options_default(&so);
            so.depth_min_mm = r->tc->opt.depth_min_mm;
            so.depth_max_mm = r->tc->opt.depth_max_mm;
            if (ht_segment_hand(&r->seq->cam, r->depth, &so, r->hand, NULL, NULL, 0) != HT_OK)
                memset(r->hand, 0,
                       (size_t)r->seq->cam.width * r->seq->cam.height * sizeof *r->hand);
            frame = r->hand;
        }
        if (need_init) {
            /* no start pose: the first frame with a hand gives it */
            ht_init_stats is;
            s = ht_initialize(r->t, r->depth, &pose, &is);
            if (s != HT_OK && s != HT_ERR_NO_HAND)
                fprintf(stderr, "%shttrack track: frame %zu (%s): %s\n", r->tty ? "\n" : "", i,
                        path, ht_tracker_last_error(r->t));
            if (s != HT_OK)
                goto row;
            need_init = 0;
            initialized = 1;
            fprintf(stderr, "%shttrack track: frame %zu: start pose found from the frame alone "
                    "(%zu hand pixels, cost %.2f mm, %.1f s)\n", r->tty ? "\n" : "", i,
                    is.hand_pixels, is.cost, is.time_s);
        }
        s = ht_track_frame(r->t, frame, &pose, &r->rows[e].st);
        if (s != HT_OK && s != HT_ERR_NO_HAND)
            fprintf(stderr, "%shttrack track: frame %zu (%s): %s\n", r->tty ? "\n" : "", i, path,
                    ht_tracker_last_error(r->t));
        /* the start pose came from this frame alone (--resume replays it) */
        r->rows[e].st.reinitialized |= initialized;
    row:
        r->rows[e].status = s;
        r->poses[e] = pose;
        ht_pose_keypoints(&shape, &pose, r->kp + e * HT_NUM_KEYPOINTS * 3);
        if (res) {
            g_writing = 1;
            const int wrc = results_append(res, &pose, r->kp + e * HT_NUM_KEYPOINTS * 3,
                                           &r->rows[e], err, sizeof err);
            set_stop_msg(r->tty, res->rows, r->out);
            g_writing = 0;
            if (g_pending)
                stop_now(g_pending);
            if (wrc)
                return cli_error(r->cmd, "%s%s; %zu frames kept, alike in all three files",
                                 r->tty ? "\n" : "", err, res->rows);
        }
        if (r->tty) {
            const double el = ht_now_s() - t0;
            const size_t all = n - r->base, done = i + 1 - r->base;
            const int width = 30, filled = (int)(done * width / all);
            fprintf(stderr, "\r%s[%.*s%*s] %zu/%zu  %.2f frames/s  cost %.2f ", label, filled,
                    "##############################", width - filled, "", done, all,
                    (double)(i + 1 - from) / el, r->rows[e].st.cost);
        }
    }
    if (r->tty)
        fputc('\n', stderr);
    return CLI_OK;
}

/* Where a resumed run stands after rows [0, kept): the tracker's
 * prediction history and whether a start pose is still to be found,
 * replayed from the rows as track_frames() made them. */
static int need_init_after(const frame_row *rows, const ht_pose *poses, size_t kept,
                           int auto_init, ht_tracker *t)
{
    ht_pose hist[2];
    size_t nh = 0;
    int need = auto_init;
    for (size_t k = 0; k < kept; k++) {
        if (rows[k].st.reinitialized)
            need = 0; /* a start pose was found here, even if tracking then failed */
        if (rows[k].status != HT_OK)
            continue; /* the tracker's history did not move */
        need = 0;
        if (rows[k].st.reinitialized || nh == 0) {
            hist[0] = poses[k];
            nh = 1;
        } else {
            hist[0] = hist[nh - 1];
            hist[1] = poses[k];
            nh = 2;
        }
    }
    ht_tracker_set_history(t, hist, nh);
    return need;
}

/* Misuse that would fail every frame, found before frame 0 with one
 * message: an OpenCL device that was asked for (--device, HT_OPENCL_DEVICE
 * or --backend opencl) and is not what the tracker got, unless --backend
 * c says not to use one; and a volume that no hand fits
 * (its box is at least the start pose's keypoints' box and the margin). */
static int misuse_before_frame0(const char *cmd, const ht_options *o, const char *device,
                                const ht_hand_shape *shape, const ht_pose *start)
{
    const int got_opencl = !strncmp(device, "OpenCL:", 7);
    const char *env = getenv("HT_OPENCL_DEVICE");
    if (!got_opencl && o->backend != HT_BACKEND_C) {
        if (o->opencl_device && o->opencl_device[0])
            return cli_error(cmd, "--device %s: %s", o->opencl_device, device);
        if (env && env[0])
            return cli_error(cmd, "HT_OPENCL_DEVICE=%s: %s", env, device);
        if (o->backend == HT_BACKEND_OPENCL)
            return cli_error(cmd, "--backend opencl: %s", device);
    }
    double kp[HT_NUM_KEYPOINTS * 3];
    float pts[HT_NUM_KEYPOINTS * 3];
    ht_pose_keypoints(shape, start, kp);
    for (int i = 0; i < HT_NUM_KEYPOINTS * 3; i++)
        pts[i] = (float)kp[i];
    vol_params vp;
    vol_params_default(&vp);
    vp.voxel_mm = o->voxel_mm;
    vp.margin_mm = o->margin_mm;
    vp.max_voxels = o->max_voxels;
    vol_grid g;
    size_t nf = 0;
    char err[512];
    if (vol_layout(pts, HT_NUM_KEYPOINTS, &vp, &g, &nf, err, sizeof err) != HT_OK)
        return cli_error(cmd, "no hand fits the distance volume (--voxel %g, margin %g mm): "
                         "even the start pose's keypoints give %s", o->voxel_mm, o->margin_mm,
                         err);
    return CLI_OK;
}

/* run.json: what made the results, for --resume to compare. */
static char *run_manifest(const track_cli *tc, const seq_dir *seq, size_t first, size_t n,
                          int calib, const ht_hand_shape *shape, const ht_pose *start)
{
    char rs[4096];
    cJSON *o = cJSON_CreateObject();
    if (!o)
        return NULL;
    char *real = realpath(seq->root, NULL);
    snprintf(rs, sizeof rs, "%s", real ? real : seq->root);
    free(real);
    const ht_options *p = &tc->opt;
    const double cam[6] = {seq->cam.width, seq->cam.height, seq->cam.fx, seq->cam.fy,
                           seq->cam.cx, seq->cam.cy};
    const double depth[4] = {seq->fmt.encoding, seq->fmt.scale_mm, p->depth_min_mm,
                             p->depth_max_mm};
    const double opts[] = {p->backend, p->cost, p->voxel_mm, p->margin_mm, (double)p->max_voxels,
                           p->max_batch, p->segment_margin_mm, p->roi_margin_mm, p->alternations,
                           p->alternation_tol, p->step_shrink, p->both_orders, p->palm_step_mm,
                           p->palm_step_rad, p->finger_step_rad, p->size_tol, p->max_evals_palm,
                           p->max_evals_fingers, p->speculative, p->restarts, p->predict,
                           p->fd_weight, p->fd_tau_mm, p->coverage_mm, p->reinit_below,
                           tc->segment, calib, p->renderer, p->size_tol_max,
                           p->score_pixels, p->contraction, p->reuse_points,
                           p->palm_step_motion};
    cJSON_AddStringToObject(o, "httrack", ht_version_string());
    cJSON_AddStringToObject(o, "sequence", rs);
    cJSON_AddNumberToObject(o, "frames", (double)(n - first));
    cJSON_AddNumberToObject(o, "first_frame", (double)first);
    cJSON_AddItemToObject(o, "camera", cJSON_CreateDoubleArray(cam, 6));
    cJSON_AddItemToObject(o, "depth", cJSON_CreateDoubleArray(depth, 4));
    cJSON_AddItemToObject(o, "options", cJSON_CreateDoubleArray(opts, sizeof opts / sizeof *opts));
    cJSON_AddStringToObject(o, "device", p->opencl_device ? p->opencl_device : "");
    cJSON_AddItemToObject(o, "shape", cJSON_CreateDoubleArray(&shape->scale,
                                                              sizeof *shape / sizeof(double)));
    if (start)
        cJSON_AddItemToObject(o, "start", cJSON_CreateDoubleArray(start->p, HT_POSE_DOF));
    else
        cJSON_AddNullToObject(o, "start");
    char *text = cJSON_Print(o);
    cJSON_Delete(o);
    return text;
}

/* --resume: the names of run.json's entries that differ from now's. */
static int manifest_differs(const char *was, const char *now, char *what, size_t len)
{
    cJSON *a = cJSON_Parse(was), *b = cJSON_Parse(now);
    int differ = 0;
    what[0] = 0;
    if (!a || !b) {
        snprintf(what, len, "run.json is not valid JSON");
        differ = 1;
    } else {
        for (cJSON *it = b->child; it; it = it->next) {
            cJSON *old = cJSON_GetObjectItemCaseSensitive(a, it->string);
            if (!strcmp(it->string, "httrack"))
                continue; /* a newer httrack may continue an older run's files */
            if (!old || !cJSON_Compare(old, it, 1)) {
                size_t l = strlen(what);
                snprintf(what + l, len - l, "%s%s", l ? ", " : "", it->string);
                differ = 1;
            }
        }
    }
    cJSON_Delete(a);
    cJSON_Delete(b);
    return differ;
}

/* --calibrate N: the shape fitted to the run's first n frames as the
 * first pass tracked them; the frames that could not be read or had no hand are left
 * out. */
static int calibrate_on(track_run *r, size_t n, const char *out)
{
    char path[4200], err[2048];
    uint16_t **frames = calloc(n, sizeof *frames);
    ht_pose *poses = calloc(n, sizeof *poses);
    size_t m = 0;
    int rc = CLI_FAIL;
    const size_t npix = (size_t)r->seq->cam.width * r->seq->cam.height;
    if (!frames || !poses) {
        cli_error(r->cmd, "out of memory");
        goto done;
    }
    for (size_t i = 0; i < n; i++) {
        if (r->rows[i].status != HT_OK)
            continue;
        if (!(frames[m] = malloc(npix * sizeof **frames))) {
            cli_error(r->cmd, "out of memory");
            goto done;
        }
        if (seq_read_depth(r->seq, r->base + i, frames[m], path, sizeof path, err,
                           sizeof err) != HT_OK) {
            cli_error(r->cmd, "%s", err);
            m++;
            goto done;
        }
        poses[m++] = r->poses[i];
    }
    if (m == 0) {
        cli_error(r->cmd, "--calibrate: none of the first %zu frames was tracked", n);
        goto done;
    }
    ht_calibrate_stats cs;
    ht_hand_shape shape;
    if (ht_calibrate_shape(r->t, (const uint16_t *const *)frames, m, poses, NULL, &shape, &cs) !=
        HT_OK) {
        cli_error(r->cmd, "calibration: %s", ht_tracker_last_error(r->t));
        goto done;
    }
    snprintf(path, sizeof path, "%s/shape.json", out);
    if (ht_hand_shape_write_json(path, &shape, err, sizeof err) != HT_OK) {
        cli_error(r->cmd, "%s", err);
        goto done;
    }
    printf("calibrate: %zu frames, cost %.3f -> %.3f mm, scale %.4f, palm %.1f x %.1f x %.1f mm, "
           "%.1f s; %s\n", m, cs.cost_start, cs.cost_end, shape.scale, shape.palm_width_mm,
           shape.palm_length_mm, shape.palm_thickness_mm, cs.time_s, path);
    rc = CLI_OK;
done:
    for (size_t i = 0; frames && i < m; i++)
        free(frames[i]);
    free(frames);
    free(poses);
    return rc;
}

/* --frames N (frames 0..N-1) or A:B (A..B-1; A: to the end, :B from 0). */
static int parse_frames(const char *arg, size_t *from, size_t *to)
{
    const char *colon = strchr(arg, ':');
    int a = 0, b = 0;
    if (!colon)
        return cli_parse_int(arg, &b) || b < 1 ? -1 : (*from = 0, *to = (size_t)b, 0);
    char head[32];
    const size_t hl = (size_t)(colon - arg);
    if (hl >= sizeof head)
        return -1;
    memcpy(head, arg, hl);
    head[hl] = 0;
    if ((hl && (cli_parse_int(head, &a) || a < 0)) ||
        (colon[1] && (cli_parse_int(colon + 1, &b) || b <= a)))
        return -1;
    *from = (size_t)a;
    *to = colon[1] ? (size_t)b : SIZE_MAX;
    return 0;
}

int cmd_track(int argc, char **argv)
{
    enum { O_FRAMES = 1, O_CALIBRATE, O_FORCE, O_RESUME };
    struct option longopts[TRACK_OPTS_COUNT + 8] = {
        {"output", required_argument, 0, 'o'},
        {"frames", required_argument, 0, O_FRAMES},
        {"calibrate", required_argument, 0, O_CALIBRATE},
        {"force", no_argument, 0, O_FORCE},
        {"resume", no_argument, 0, O_RESUME},
        {"quiet", no_argument, 0, 'q'},
        {"help", no_argument, 0, 'h'},
    };
    memcpy(longopts + 7, track_opts, sizeof track_opts);
    const char *cmd = "track", *out = NULL;
    int calib = 0, quiet = 0, force = 0, resume = 0, c;
    size_t fr_from = 0, fr_to = SIZE_MAX; /* --frames: [fr_from, fr_to) */
    track_cli tc;
    track_cli_default(&tc);
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qh", longopts, NULL)) != -1) {
        int r = track_opts_handle(cmd, c, optarg, &tc);
        if (r >= 0) {
            if (r)
                return r;
            continue;
        }
        switch (c) {
        case 'o': out = optarg; break;
        case O_FRAMES:
            if (parse_frames(optarg, &fr_from, &fr_to))
                return cli_usage_error(cmd, "--frames wants N (>= 1) or A:B (0 <= A < B; A: "
                                       "or :B), not '%s'", optarg);
            break;
        case O_CALIBRATE:
            if (cli_parse_int(optarg, &calib) || calib < 1)
                return cli_usage_error(cmd, "--calibrate wants an integer >= 1, not '%s'",
                                       optarg);
            break;
        case O_FORCE: force = 1; break;
        case O_RESUME: resume = 1; break;
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_bad_option(cmd, argv);
        }
    }
    int arc = track_cli_check_args(cmd, argc, argv, out, "folder (DIR)", &tc);
    /* SIGINT/SIGTERM from here on say what was kept: before the results
     * exist (opening the sequence, the tracker, the renderer), nothing */
    g_writing = g_pending = 0;
    set_stop_msg(0, SIZE_MAX, out ? out : "the output folder");
    {
        struct sigaction sa;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = on_signal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, NULL);
        sigaction(SIGTERM, &sa, NULL);
    }
    if (arc != CLI_OK)
        return arc;
    if (force && resume)
        return cli_usage_error(cmd, "--force and --resume exclude each other");
    char err[2048], path[4300];

    seq_dir seq;
    if (seq_open_source(&seq, argv[optind], &tc.src, err, sizeof err))
        return cli_error(cmd, "%s", err);
    int rc = CLI_FAIL, had = 0;
    track_run r;
    memset(&r, 0, sizeof r);
    r.cmd = cmd;
    r.out = out;
    r.seq = &seq;
    results res;
    memset(&res, 0, sizeof res);
    for (int i = 0; i < RES_FILES; i++)
        res.fd[i] = -1;
    char *manifest = NULL, *was = NULL;
    ht_hand_shape shape;
    ht_pose pose;
    /* frames [base, n) of the sequence */
    const size_t base = fr_from, n = fr_to < seq.frames ? fr_to : seq.frames;
    if (base >= seq.frames) {
        cli_usage_error(cmd, "--frames %zu:...: %s has %zu frames (0 to %zu)", base, seq.root,
                        seq.frames, seq.frames - 1);
        rc = CLI_USAGE;
        goto done;
    }
    rc = track_cli_finish(cmd, &tc, &seq,
                          seq.gt_poses && seq.gt_count > base ? seq.gt_poses + base : NULL,
                          &shape, &pose);
    if (rc != CLI_OK)
        goto done;
    rc = CLI_FAIL;
    /* --segment on a sequence without masks: the tracker finds the hand in
     * each whole frame, and its re-initialisation sees the whole frame;
     * with masks, frames without one are segmented here */
    tc.opt.segment_frame = tc.segment && !seq.has_masks;
    ht_status s = ht_tracker_create(&seq.cam, &shape, &tc.opt, &r.t);
    if (s != HT_OK) {
        cli_error(cmd, "cannot create the tracker: %s", ht_status_string(s));
        goto done;
    }
    const char *device = ht_tracker_device(r.t);
    if (misuse_before_frame0(cmd, &tc.opt, device, &shape, &pose) != CLI_OK)
        goto done;
    {
        /* the renderer opens on first need: a --renderer that cannot (no
         * OpenCL device for opencl) is one error here, not one a frame */
        uint16_t *probe = malloc((size_t)seq.cam.width * seq.cam.height * sizeof *probe);
        const ht_status ps = probe ? ht_render_depth(r.t, &pose, 1, probe) : HT_ERR_NO_MEMORY;
        free(probe);
        if (ps != HT_OK) {
            cli_error(cmd, "the renderer: %s%s", ht_tracker_last_error(r.t),
                      tc.opt.renderer == HT_RENDERER_OPENCL
                          ? (ht_renderer_built(HT_RENDERER_OSMESA)
                                 ? " (--renderer osmesa needs no OpenCL)"
                                 : " (--renderer egl needs no OpenCL)")
                          : "");
            goto done;
        }
    }
    track_warn_fallbacks(cmd, r.t);
    if ((rc = results_prepare(cmd, argv[optind], out, force, resume, &had)) != CLI_OK)
        goto done;
    rc = CLI_FAIL;
    size_t missing = 0, first_missing = 0, last_missing = 0;
    for (size_t i = base; i < n; i++)
        if (!seq.present[i]) {
            first_missing = missing++ ? first_missing : i;
            last_missing = i;
        }
    /* one line, not one a frame; they are failed frames (exit status 1) */
    if (missing == 1)
        fprintf(stderr, "httrack track: frame %zu (%s/depth/%s) skipped: no such file\n",
                first_missing, seq.root, seq.names[first_missing]);
    else if (missing > 1)
        fprintf(stderr, "httrack track: %zu of the %zu frames have no depth file in %s/depth "
                "(%s to %s): skipped, each row carrying the pose before\n", missing, n - base,
                seq.root, seq.names[first_missing], seq.names[last_missing]);
    const size_t npix = (size_t)seq.cam.width * seq.cam.height;
    const size_t nrun = n - base; /* entries: frame base + k at k */
    r.base = base;
    r.poses = calloc(nrun, sizeof *r.poses);
    r.kp = calloc(nrun * HT_NUM_KEYPOINTS * 3, sizeof *r.kp);
    r.rows = calloc(nrun, sizeof *r.rows);
    r.depth = malloc(npix * sizeof *r.depth);
    r.hand = malloc(npix * sizeof *r.hand);
    r.mask = malloc(npix);
    r.tc = &tc;
    manifest = run_manifest(&tc, &seq, base, n, calib, &shape, tc.auto_init ? NULL : &pose);
    if (!r.poses || !r.kp || !r.rows || !r.depth || !r.hand || !r.mask || !manifest) {
        cli_error(cmd, "out of memory");
        goto done;
    }

    r.tty = !quiet && isatty(2);
    set_stop_msg(r.tty, 0, out);

    size_t from = base;
    int need_init = tc.auto_init;
    if (resume && had) {
        /* the same run? then where it stopped */
        char what[512];
        if (!(was = results_read_manifest(out, err, sizeof err))) {
            cli_error(cmd, "--resume: %s; --force starts over", err);
            goto done;
        }
        if (manifest_differs(was, manifest, what, sizeof what)) {
            cli_error(cmd, "--resume: %s/run.json was made from another run: %s differ%s; "
                      "--force starts over", out, what, strchr(what, ',') ? "" : "s");
            goto done;
        }
        if (results_reopen(&res, out, base, r.poses, r.rows, nrun, err, sizeof err)) {
            cli_error(cmd, "--resume: %s", err);
            goto done;
        }
        from = base + res.rows;
        if (calib > 0 && res.rows > 0) { /* the calibration is done: its shape */
            snprintf(path, sizeof path, "%s/shape.json", out);
            if (ht_hand_shape_read_json(path, &shape, err, sizeof err) != HT_OK ||
                ht_tracker_set_shape(r.t, &shape) != HT_OK) {
                cli_error(cmd, "--resume: %s", err);
                goto done;
            }
            calib = 0;
        }
        if (res.rows > 0) {
            pose = r.poses[res.rows - 1];
            need_init = need_init_after(r.rows, r.poses, res.rows, tc.auto_init, r.t);
        }
        fprintf(stderr, "httrack track: --resume: %zu of %zu frames were done; going on from "
                "frame %zu\n", res.rows, nrun, from);
    } else {
        if (resume)
            fprintf(stderr, "httrack track: --resume: %s holds no results; starting from "
                    "frame %zu\n", out, base);
        if (results_write_manifest(out, manifest, err, sizeof err) ||
            results_create(&res, out, base, err, sizeof err)) {
            cli_error(cmd, "%s", err);
            goto done;
        }
    }
    if (calib > 0) {
        const size_t nc = (size_t)calib < nrun ? (size_t)calib : nrun;
        if (track_frames(&r, base, base + nc, pose, need_init, NULL, "calibration frames ") !=
                CLI_OK ||
            calibrate_on(&r, nc, out) != CLI_OK)
            goto done;
    }
    if (track_frames(&r, from, n, pose, need_init, &res, "") != CLI_OK)
        goto done;
    if (results_sync(&res, err, sizeof err)) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    /* times over the frames this run tracked; the counts over all */
    double ev = 0, tr = 0, tcs = 0, tv = 0, to = 0, time_sum = 0;
    size_t reinit = 0, lost = 0, failed = 0, coarse = 0;
    int step_max = 1;
    for (size_t i = 0; i < nrun; i++) {
        reinit += (size_t)r.rows[i].st.reinitialized;
        coarse += r.rows[i].st.pixel_step > 1;
        step_max = r.rows[i].st.pixel_step > step_max ? r.rows[i].st.pixel_step : step_max;
        lost += r.rows[i].status == HT_ERR_NO_HAND;
        failed += r.rows[i].status != HT_OK && r.rows[i].status != HT_ERR_NO_HAND;
        if (base + i < from)
            continue;
        ev += (double)(r.rows[i].st.evaluations_palm + r.rows[i].st.evaluations_fingers);
        tr += r.rows[i].st.time_render_s;
        tcs += r.rows[i].st.time_cost_s;
        tv += r.rows[i].st.time_volume_s;
        to += r.rows[i].st.time_optimizer_s;
        time_sum += r.rows[i].st.time_total_s;
    }
    const double nt = n > from ? (double)(n - from) : 1.0;
    char resumed[128] = "";
    size_t l = 0;
    if (base)
        l = (size_t)snprintf(resumed, sizeof resumed, " (%zu to %zu)", base, n - 1);
    if (from > base)
        snprintf(resumed + l, sizeof resumed - l, " (%zu resumed, %zu tracked now)",
                 from - base, n - from);
    /* a large hand's frames scored on a pixel grid (--score-pixels) */
    char grid[96] = "";
    if (coarse && step_max == 2)
        snprintf(grid, sizeof grid, "; %zu scored on every other pixel", coarse);
    else if (coarse)
        snprintf(grid, sizeof grid, "; %zu scored on every s-th pixel, s up to %d", coarse,
                 step_max);
    const char *renderer = ht_tracker_renderer(r.t);
    printf("track: %zu frames%s, %.3f s/frame (render %.3f, cost %.3f, volume %.3f, "
           "optimizer %.3f), %.0f evaluations/frame, %zu without hand, %zu failed, %zu "
           "re-initialised; cost %s; %s; renderer %s%s\n",
           nrun, resumed, time_sum / nt, tr / nt, tcs / nt, tv / nt, to / nt, ev / nt, lost, failed,
           reinit, track_cost_name(tc.opt.cost), device, renderer ? renderer : "none", grid);
    rc = failed ? CLI_FAIL : CLI_OK;
done:
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    results_close(&res);
    ht_tracker_destroy(r.t);
    seq_close(&seq);
    free(manifest);
    free(was);
    free(r.poses);
    free(r.kp);
    free(r.rows);
    free(r.depth);
    free(r.hand);
    free(r.mask);
    return rc;
}
