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
#include "track_opts.h"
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
        "      --frames N          track only the first N frames\n"
        "      --calibrate N       first fit the hand's size: track frames 0..N-1,\n"
        "                          fit the shape to them (as `httrack calibrate`),\n"
        "                          write OUT_DIR/shape.json, then track the sequence\n"
        "                          from frame 0 again with that shape\n"
        "  -q, --quiet             no progress, only the summary\n"
        "  -h, --help              this text\n"
        "\n");
    track_opts_help(f);
    fprintf(f,
        "\n"
        "Example:\n"
        "  httrack synth -o seq && httrack track seq -o out && httrack eval out seq\n"
        "  httrack track seq -o out --calibrate 10     # a hand of unknown size\n");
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
                  "t_optimizer_s,t_total_s,coverage_data,coverage_model,reinitialized\n");
    for (size_t i = 0; i < n; i++) {
        const ht_frame_stats *st = &rows[i].st;
        fprintf(f.fp, "%zu,%s,%zu,%.6g,%zu,%zu,%zu,%zu,%zu,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.4f,%.4f,%d\n", i,
                ht_status_name(rows[i].status), st->observed_points, st->cost,
                st->evaluations_palm, st->evaluations_fingers, st->iterations_palm,
                st->iterations_fingers, st->batches, st->time_segment_s, st->time_volume_s,
                st->time_render_s, st->time_cost_s, st->time_optimizer_s, st->time_total_s,
                st->coverage_data, st->coverage_model, st->reinitialized);
    }
    return io_atomic_commit(&f, err, len);
}

/* Tracks frames [0, n) from *pose with the tracker's shape. Results go to
 * rows/poses/kp (n entries) and, when write is set, to the output files
 * after every frame. Counts the failed and lost frames. */
typedef struct track_run {
    const char *cmd;
    seq_dir *seq;
    ht_tracker *t;
    const track_cli *tc;
    uint16_t *depth, *hand; /* the frame, and its hand when --segment */
    ht_pose *poses;
    double *kp;
    frame_row *rows;
    int tty;
    char pose_path[4200], kp_path[4200], stats_path[4200];
    size_t failed, lost;
} track_run;

static int track_frames(track_run *r, size_t n, ht_pose pose, int write, const char *label)
{
    char path[4200], err[2048];
    ht_hand_shape shape;
    ht_tracker_get_shape(r->t, &shape);
    r->failed = r->lost = 0;
    const double t0 = ht_now_s();
    int need_init = r->tc->auto_init;
    for (size_t i = 0; i < n; i++) {
        ht_status s = seq_read_depth(r->seq, i, r->depth, path, sizeof path, err, sizeof err);
        memset(&r->rows[i].st, 0, sizeof r->rows[i].st);
        if (s != HT_OK) {
            fprintf(stderr, "%shttrack track: frame %zu (%s) skipped: %s\n", r->tty ? "\n" : "",
                    i, path, err);
            r->failed++;
            goto row;
        }
        const uint16_t *frame = r->depth;
        if (r->tc->segment) {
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
            if (s == HT_ERR_NO_HAND) {
                r->lost++;
                goto row;
            }
            if (s != HT_OK) {
                fprintf(stderr, "%shttrack track: frame %zu (%s): %s\n", r->tty ? "\n" : "", i,
                        path, ht_tracker_last_error(r->t));
                r->failed++;
                goto row;
            }
            need_init = 0;
            fprintf(stderr, "%shttrack track: frame %zu: start pose found from the frame alone "
                    "(%zu hand pixels, cost %.2f mm, %.1f s)\n", r->tty ? "\n" : "", i,
                    is.hand_pixels, is.cost, is.time_s);
        }
        s = ht_track_frame(r->t, frame, &pose, &r->rows[i].st);
        if (s == HT_ERR_NO_HAND) {
            r->lost++;
        } else if (s != HT_OK) {
            fprintf(stderr, "%shttrack track: frame %zu (%s): %s\n", r->tty ? "\n" : "", i, path,
                    ht_tracker_last_error(r->t));
            r->failed++;
        }
    row:
        r->rows[i].status = s;
        r->poses[i] = pose;
        ht_pose_keypoints(&shape, &pose, r->kp + i * HT_NUM_KEYPOINTS * 3);
        if (write && (ht_poses_csv_write(r->pose_path, r->poses, i + 1, err, sizeof err) != HT_OK ||
                      ht_keypoints_csv_write(r->kp_path, r->kp, i + 1, err, sizeof err) != HT_OK ||
                      write_stats(r->stats_path, r->rows, i + 1, err, sizeof err) != HT_OK))
            return cli_error(r->cmd, "%s", err);
        if (r->tty) {
            const double el = ht_now_s() - t0;
            const int width = 30, filled = (int)((i + 1) * width / n);
            fprintf(stderr, "\r%s[%.*s%*s] %zu/%zu  %.2f frames/s  cost %.2f ", label, filled,
                    "##############################", width - filled, "", i + 1, n,
                    (double)(i + 1) / el, r->rows[i].st.cost);
        }
    }
    if (r->tty)
        fputc('\n', stderr);
    return CLI_OK;
}

/* --calibrate N: the shape fitted to frames [0, n) as the first pass
 * tracked them; the frames that could not be read or had no hand are left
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
        if (seq_read_depth(r->seq, i, frames[m], path, sizeof path, err, sizeof err) != HT_OK) {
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

int cmd_track(int argc, char **argv)
{
    enum { O_FRAMES = 1, O_CALIBRATE };
    struct option longopts[TRACK_OPTS_COUNT + 6] = {
        {"output", required_argument, 0, 'o'},
        {"frames", required_argument, 0, O_FRAMES},
        {"calibrate", required_argument, 0, O_CALIBRATE},
        {"quiet", no_argument, 0, 'q'},
        {"help", no_argument, 0, 'h'},
    };
    memcpy(longopts + 5, track_opts, sizeof track_opts);
    const char *cmd = "track", *out = NULL;
    int max_frames = -1, calib = 0, quiet = 0, c;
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
            if (cli_parse_int(optarg, &max_frames) || max_frames < 1)
                return cli_usage_error(cmd, "--frames wants an integer >= 1, not '%s'", optarg);
            break;
        case O_CALIBRATE:
            if (cli_parse_int(optarg, &calib) || calib < 1)
                return cli_usage_error(cmd, "--calibrate wants an integer >= 1, not '%s'",
                                       optarg);
            break;
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
    }
    int arc = track_cli_check_args(cmd, argc, argv, out, "folder (DIR)", &tc);
    if (arc != CLI_OK)
        return arc;
    char err[2048];

    seq_dir seq;
    if (seq_open_source(&seq, argv[optind], &tc.src, err, sizeof err))
        return cli_error(cmd, "%s", err);
    int rc = CLI_FAIL;
    track_run r;
    memset(&r, 0, sizeof r);
    r.cmd = cmd;
    r.seq = &seq;
    ht_hand_shape shape;
    ht_pose pose;
    size_t n = seq.frames;
    if (max_frames > 0 && (size_t)max_frames < n)
        n = (size_t)max_frames;
    rc = track_cli_finish(cmd, &tc, &seq, seq.gt_poses && seq.gt_count > 0 ? seq.gt_poses : NULL,
                          &shape, &pose);
    if (rc != CLI_OK)
        goto done;
    rc = CLI_FAIL;
    if (cli_mkdir_p(out)) {
        cli_error(cmd, "cannot create folder '%s'", out);
        goto done;
    }
    const size_t npix = (size_t)seq.cam.width * seq.cam.height;
    r.poses = calloc(n, sizeof *r.poses);
    r.kp = calloc(n * HT_NUM_KEYPOINTS * 3, sizeof *r.kp);
    r.rows = calloc(n, sizeof *r.rows);
    r.depth = malloc(npix * sizeof *r.depth);
    r.hand = malloc(npix * sizeof *r.hand);
    r.tc = &tc;
    if (!r.poses || !r.kp || !r.rows || !r.depth || !r.hand) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    ht_status s = ht_tracker_create(&seq.cam, &shape, &tc.opt, &r.t);
    if (s != HT_OK) {
        cli_error(cmd, "cannot create the tracker: %s", ht_status_string(s));
        goto done;
    }
    const char *device = ht_tracker_device(r.t);
    if (!strncmp(device, "C (no OpenCL", 12))
        fprintf(stderr, "httrack track: warning: %s; using the plain-C fallback\n", device);

    r.tty = !quiet && isatty(2);
    snprintf(r.pose_path, sizeof r.pose_path, "%s/poses.csv", out);
    snprintf(r.kp_path, sizeof r.kp_path, "%s/keypoints.csv", out);
    snprintf(r.stats_path, sizeof r.stats_path, "%s/stats.csv", out);
    if (calib > 0) {
        const size_t nc = (size_t)calib < n ? (size_t)calib : n;
        if (track_frames(&r, nc, pose, 0, "calibration frames ") != CLI_OK ||
            calibrate_on(&r, nc, out) != CLI_OK)
            goto done;
    }
    if (track_frames(&r, n, pose, 1, "") != CLI_OK)
        goto done;
    double ev = 0, tr = 0, tcs = 0, tv = 0, to = 0, time_sum = 0;
    size_t reinit = 0;
    for (size_t i = 0; i < n; i++) {
        ev += (double)(r.rows[i].st.evaluations_palm + r.rows[i].st.evaluations_fingers);
        tr += r.rows[i].st.time_render_s;
        tcs += r.rows[i].st.time_cost_s;
        tv += r.rows[i].st.time_volume_s;
        to += r.rows[i].st.time_optimizer_s;
        time_sum += r.rows[i].st.time_total_s;
        reinit += (size_t)r.rows[i].st.reinitialized;
    }
    printf("track: %zu frames, %.3f s/frame (render %.3f, cost %.3f, volume %.3f, "
           "optimizer %.3f), %.0f evaluations/frame, %zu without hand, %zu failed, %zu "
           "re-initialised; cost %s; %s\n",
           n, time_sum / n, tr / n, tcs / n, tv / n, to / n, ev / n, r.lost, r.failed, reinit,
           track_cost_name(tc.opt.cost), device);
    rc = r.failed ? CLI_FAIL : CLI_OK;
done:
    ht_tracker_destroy(r.t);
    seq_close(&seq);
    free(r.poses);
    free(r.kp);
    free(r.rows);
    free(r.depth);
    free(r.hand);
    return rc;
}
