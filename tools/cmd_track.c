/* httrack track: track a sequence folder, frame after frame. */
#define _GNU_SOURCE
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "image_io.h"
#include "seq.h"
#include "util.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack track SEQ_DIR -o OUT_DIR [OPTIONS]\n"
        "\n"
        "Tracks the hand through the depth frames of SEQ_DIR (the sequence format\n"
        "of the README) and writes OUT_DIR/poses.csv, OUT_DIR/keypoints.csv and\n"
        "OUT_DIR/stats.csv (per frame: status, cost, evaluations, times). Results\n"
        "are rewritten after every frame, so a stopped run keeps what it tracked.\n"
        "Each frame starts from the previous frame's pose; the first starts from\n"
        "the ground truth's first pose (SEQ_DIR/poses.csv) or from --init.\n"
        "\n"
        "Options:\n"
        "  -o, --output DIR        output folder (created)\n"
        "      --init CSV          initial pose: first row of this poses.csv\n"
        "      --frames N          track only the first N frames\n"
        "      --cost NAME         f (F, trilinear lookups; default), f-nearest (F,\n"
        "                          nearest voxel), d1 (exact mean distance), d2 (exact\n"
        "                          directed Hausdorff), silhouette\n"
        "      --voxel MM          distance volume voxel side (default 2)\n"
        "      --alternations N    at most N rounds of palm step + finger step per\n"
        "                          frame (default 6); a round that lowers the cost by\n"
        "                          less than --alternation-tol (default 0.01, relative)\n"
        "                          is the last\n"
        "      --alternation-tol X\n"
        "      --step-shrink X     each round starts with the last one's simplex steps\n"
        "                          times X (default 0.5)\n"
        "      --max-evals-palm N  evaluation budget of each palm step (default 400)\n"
        "      --max-evals-fingers N  same for each finger step (default 1200)\n"
        "      --size-tol X        stop a step when the simplex is X times its start\n"
        "                          size (default 0.015625 = 1/64)\n"
        "      --speculative       Torczon's speculative batches of 3n points\n"
        "      --palm-first        only palm step then finger step in the first round\n"
        "                          (default: also the other order, keep the better)\n"
        "      --no-predict        start each frame from the previous pose, without the\n"
        "                          constant-velocity prediction\n"
        "      --restarts N        restart a converged step from its best point with\n"
        "                          the start steps, up to N times (default 0)\n"
        "      --shape JSON        hand-shape file of the tracker's model\n"
        "      --backend NAME      auto (default), opencl or c\n"
        "      --device SEL        OpenCL device: \"P:D\" or a name substring\n"
        "                          (default: $HT_OPENCL_DEVICE, then the first)\n"
        "  -q, --quiet             no progress, only the summary\n"
        "  -h, --help              this text\n"
        "\n"
        "Example:\n"
        "  httrack synth -o seq && httrack track seq -o out && httrack eval out seq\n");
}

static int parse_cost(const char *s, ht_cost *c)
{
    static const struct {
        const char *name;
        ht_cost cost;
    } names[] = {{"f", HT_COST_F_TRILINEAR},    {"f-trilinear", HT_COST_F_TRILINEAR},
                 {"f-nearest", HT_COST_F_NEAREST}, {"d1", HT_COST_D1},
                 {"d2", HT_COST_D2},               {"silhouette", HT_COST_SILHOUETTE}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!strcmp(s, names[i].name)) {
            *c = names[i].cost;
            return 0;
        }
    return -1;
}

/* One stats row per frame. */
typedef struct frame_row {
    ht_status status;
    ht_frame_stats st;
} frame_row;

static ht_status write_stats(const char *path, const frame_row *rows, size_t n, char *err,
                             size_t len)
{
    io_atomic f;
    ht_status s = io_atomic_open(&f, path, err, len);
    if (s != HT_OK)
        return s;
    fprintf(f.fp, "frame,status,points,cost,evals_palm,evals_fingers,iters_palm,"
                  "iters_fingers,batches,t_segment_s,t_volume_s,t_render_s,t_cost_s,"
                  "t_optimizer_s,t_total_s\n");
    for (size_t i = 0; i < n; i++) {
        const ht_frame_stats *st = &rows[i].st;
        fprintf(f.fp, "%zu,%s,%zu,%.6g,%zu,%zu,%zu,%zu,%zu,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", i,
                ht_status_name(rows[i].status), st->observed_points, st->cost,
                st->evaluations_palm, st->evaluations_fingers, st->iterations_palm,
                st->iterations_fingers, st->batches, st->time_segment_s, st->time_volume_s,
                st->time_render_s, st->time_cost_s, st->time_optimizer_s, st->time_total_s);
    }
    return io_atomic_commit(&f, err, len);
}

int cmd_track(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'},
        {"init", required_argument, 0, 'I'},
        {"frames", required_argument, 0, 'n'},
        {"cost", required_argument, 0, 'C'},
        {"voxel", required_argument, 0, 'V'},
        {"alternations", required_argument, 0, 'A'},
        {"alternation-tol", required_argument, 0, 'a'},
        {"step-shrink", required_argument, 0, 'k'},
        {"max-evals-palm", required_argument, 0, 'P'},
        {"max-evals-fingers", required_argument, 0, 'F'},
        {"size-tol", required_argument, 0, 'T'},
        {"speculative", no_argument, 0, 'S'},
        {"restarts", required_argument, 0, 'R'},
        {"no-predict", no_argument, 0, 'N'},
        {"palm-first", no_argument, 0, 'O'},
        {"shape", required_argument, 0, 'H'},
        {"backend", required_argument, 0, 'B'},
        {"device", required_argument, 0, 'D'},
        {"quiet", no_argument, 0, 'q'},
        {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    const char *cmd = "track", *out = NULL, *init = NULL, *shape_path = NULL;
    int max_frames = -1, quiet = 0, c;
    ht_options opt;
    ht_options_default(&opt);
    optind = 1;
    int li = 0;
    while ((c = getopt_long(argc, argv, "o:qh", longopts, &li)) != -1) {
        double v;
        int iv;
        switch (c) {
        case 'o': out = optarg; break;
        case 'I': init = optarg; break;
        case 'n':
            if (cli_parse_int(optarg, &max_frames) || max_frames < 1)
                return cli_usage_error(cmd, "--frames wants an integer >= 1, not '%s'", optarg);
            break;
        case 'C':
            if (parse_cost(optarg, &opt.cost))
                return cli_usage_error(cmd, "unknown --cost '%s'", optarg);
            break;
        case 'V':
            if (cli_parse_double(optarg, &v) || !(v > 0))
                return cli_usage_error(cmd, "--voxel wants a number > 0, not '%s'", optarg);
            opt.voxel_mm = v;
            break;
        case 'a':
            if (cli_parse_double(optarg, &v) || v < 0 || v >= 1)
                return cli_usage_error(cmd, "--alternation-tol wants a number in [0, 1), not '%s'", optarg);
            opt.alternation_tol = v;
            break;
        case 'k':
            if (cli_parse_double(optarg, &v) || !(v > 0) || v > 1)
                return cli_usage_error(cmd, "--step-shrink wants a number in (0, 1], not '%s'", optarg);
            opt.step_shrink = v;
            break;
        case 'T':
            if (cli_parse_double(optarg, &v) || !(v > 0) || v >= 1)
                return cli_usage_error(cmd, "--size-tol wants a number in (0, 1), not '%s'", optarg);
            opt.size_tol = v;
            break;
        case 'R':
            if (cli_parse_int(optarg, &iv) || iv < 0)
                return cli_usage_error(cmd, "--restarts wants an integer >= 0, not '%s'", optarg);
            opt.restarts = iv;
            break;
        case 'A': case 'P': case 'F':
            if (cli_parse_int(optarg, &iv) || iv < 1)
                return cli_usage_error(cmd, "--%s wants an integer >= 1, not '%s'",
                                       longopts[li].name, optarg);
            if (c == 'A') opt.alternations = iv;
            if (c == 'P') opt.max_evals_palm = iv;
            if (c == 'F') opt.max_evals_fingers = iv;
            break;
        case 'S': opt.speculative = 1; break;
        case 'N': opt.predict = 0; break;
        case 'O': opt.both_orders = 0; break;
        case 'H': shape_path = optarg; break;
        case 'B':
            if (!strcmp(optarg, "auto")) opt.backend = HT_BACKEND_AUTO;
            else if (!strcmp(optarg, "opencl")) opt.backend = HT_BACKEND_OPENCL;
            else if (!strcmp(optarg, "c")) opt.backend = HT_BACKEND_C;
            else return cli_usage_error(cmd, "--backend is auto, opencl or c, not '%s'", optarg);
            break;
        case 'D': opt.opencl_device = optarg; break;
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
    }
    if (optind + 1 != argc)
        return cli_usage_error(cmd, optind >= argc ? "the sequence folder is missing"
                                                   : "one sequence folder, please");
    if (!out)
        return cli_usage_error(cmd, "the output folder is missing (-o DIR)");
    char err[2048];
    if (ht_options_check(&opt, err, sizeof err) != HT_OK)
        return cli_usage_error(cmd, "%s", err);

    seq_dir seq;
    if (seq_open(&seq, argv[optind], err, sizeof err))
        return cli_error(cmd, "%s", err);
    int rc = CLI_FAIL;
    ht_tracker *t = NULL;
    ht_pose *poses = NULL, *init_poses = NULL;
    double *kp = NULL;
    frame_row *rows = NULL;
    uint16_t *depth = NULL;
    ht_hand_shape shape;
    ht_hand_shape_default(&shape);
    ht_pose pose;
    size_t n = seq.frames;
    if (max_frames > 0 && (size_t)max_frames < n)
        n = (size_t)max_frames;
    if (shape_path && ht_hand_shape_read_json(shape_path, &shape, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    if (init) {
        size_t ni;
        if (seq_read_poses(init, &init_poses, &ni, err, sizeof err)) {
            cli_error(cmd, "%s", err);
            goto done;
        }
        if (ni == 0) {
            cli_error(cmd, "%s has no pose", init);
            goto done;
        }
        pose = init_poses[0];
    } else if (seq.gt_poses && seq.gt_count > 0) {
        pose = seq.gt_poses[0];
    } else {
        cli_usage_error(cmd, "%s has no poses.csv: give the initial pose with --init",
                        seq.root);
        goto done;
    }
    if (cli_mkdir_p(out)) {
        cli_error(cmd, "cannot create folder '%s'", out);
        goto done;
    }
    const size_t npix = (size_t)seq.cam.width * seq.cam.height;
    poses = calloc(n, sizeof *poses);
    kp = calloc(n * HT_NUM_KEYPOINTS * 3, sizeof *kp);
    rows = calloc(n, sizeof *rows);
    depth = malloc(npix * sizeof *depth);
    if (!poses || !kp || !rows || !depth) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    ht_status s = ht_tracker_create(&seq.cam, &shape, &opt, &t);
    if (s != HT_OK) {
        cli_error(cmd, "cannot create the tracker: %s", ht_status_string(s));
        goto done;
    }
    const char *device = ht_tracker_device(t);
    if (!strncmp(device, "C (no OpenCL", 12))
        fprintf(stderr, "httrack track: warning: %s; using the plain-C fallback\n", device);

    const int tty = !quiet && isatty(2);
    char path[4200], pose_path[4200], kp_path[4200], stats_path[4200];
    snprintf(pose_path, sizeof pose_path, "%s/poses.csv", out);
    snprintf(kp_path, sizeof kp_path, "%s/keypoints.csv", out);
    snprintf(stats_path, sizeof stats_path, "%s/stats.csv", out);
    size_t failed = 0, lost = 0;
    double time_sum = 0, t0 = ht_now_s();
    for (size_t i = 0; i < n; i++) {
        seq_depth_path(&seq, i, path, sizeof path);
        s = ht_depth_png_read(path, depth, seq.cam.width, seq.cam.height, err, sizeof err);
        if (s != HT_OK) {
            fprintf(stderr, "%shttrack track: frame %zu (%s) skipped: %s\n", tty ? "\n" : "", i,
                    path, err);
            failed++;
        } else {
            s = ht_track_frame(t, depth, &pose, &rows[i].st);
            if (s == HT_ERR_NO_HAND) {
                lost++;
            } else if (s != HT_OK) {
                fprintf(stderr, "%shttrack track: frame %zu (%s): %s\n", tty ? "\n" : "", i,
                        path, ht_tracker_last_error(t));
                failed++;
            }
        }
        rows[i].status = s;
        time_sum += rows[i].st.time_total_s;
        poses[i] = pose;
        ht_pose_keypoints(&shape, &pose, kp + i * HT_NUM_KEYPOINTS * 3);
        if (ht_poses_csv_write(pose_path, poses, i + 1, err, sizeof err) != HT_OK ||
            ht_keypoints_csv_write(kp_path, kp, i + 1, err, sizeof err) != HT_OK ||
            write_stats(stats_path, rows, i + 1, err, sizeof err) != HT_OK) {
            cli_error(cmd, "%s", err);
            goto done;
        }
        if (tty) {
            const double el = ht_now_s() - t0;
            const int width = 30, filled = (int)((i + 1) * width / n);
            fprintf(stderr, "\r[%.*s%*s] %zu/%zu  %.2f frames/s  cost %.2f ", filled,
                    "##############################", width - filled, "", i + 1, n,
                    (double)(i + 1) / el, rows[i].st.cost);
        }
    }
    if (tty)
        fputc('\n', stderr);
    double ev = 0, tr = 0, tc = 0, tv = 0, to = 0;
    for (size_t i = 0; i < n; i++) {
        ev += (double)(rows[i].st.evaluations_palm + rows[i].st.evaluations_fingers);
        tr += rows[i].st.time_render_s;
        tc += rows[i].st.time_cost_s;
        tv += rows[i].st.time_volume_s;
        to += rows[i].st.time_optimizer_s;
    }
    printf("track: %zu frames, %.3f s/frame (render %.3f, cost %.3f, volume %.3f, "
           "optimizer %.3f), %.0f evaluations/frame, %zu without hand, %zu failed; %s\n",
           n, time_sum / n, tr / n, tc / n, tv / n, to / n, ev / n, lost, failed, device);
    rc = failed ? CLI_FAIL : CLI_OK;
done:
    ht_tracker_destroy(t);
    seq_close(&seq);
    free(poses);
    free(init_poses);
    free(kp);
    free(rows);
    free(depth);
    return rc;
}
