/* httrack calibrate: fit the hand model's size to the first frames of a
 * sequence and write it as a hand-shape JSON file. */
#define _GNU_SOURCE
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "seq.h"
#include "track_opts.h"
#include "util.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack calibrate SEQ_DIR -o SHAPE_JSON [OPTIONS]\n"
        "\n"
        "Fits the hand model's size to the first frames of SEQ_DIR: tracks frames\n"
        "0..N-1 with the start shape (the default hand, or --shape), or takes their\n"
        "poses from --poses, then alternates pose and shape (ht_calibrate_shape():\n"
        "Torczon's search over factors of the global scale, the palm's width,\n"
        "length and thickness, each finger's length and each finger's radii, with\n"
        "the two-sided cost FD, whatever --cost says: --cost is the first pass's\n"
        "tracking cost), writes the fitted shape to SHAPE_JSON (for --shape) and\n"
        "prints it beside the start shape.\n"
        "\n"
        "Options:\n"
        "  -o, --output JSON       the hand-shape file to write\n"
        "      --frames N          calibrate on frames 0..N-1 (default 10)\n"
        "      --poses CSV         the frames' poses (e.g. a track result) instead of\n"
        "                          tracking them first\n"
        "      --params LIST       what to fit, comma-separated: scale, palm, lengths,\n"
        "                          radii (default all four)\n"
        "      --rounds R          pose + shape alternations (default 3)\n"
        "      --max-evals N       evaluations per shape step (default 600)\n"
        "  -q, --quiet             only the summary\n"
        "  -h, --help              this text\n"
        "\n");
    track_opts_help(f);
    fprintf(f,
        "\n"
        "Example:\n"
        "  httrack synth -o big --shape large\n"
        "  httrack calibrate big -o big-shape.json --frames 10\n"
        "  httrack track big -o out --shape big-shape.json\n");
}

static int parse_params(const char *s, unsigned *out)
{
    static const struct {
        const char *name;
        unsigned bit;
    } names[] = {{"scale", HT_CALIB_SCALE},
                 {"palm", HT_CALIB_PALM},
                 {"lengths", HT_CALIB_LENGTHS},
                 {"radii", HT_CALIB_RADII}};
    char buf[256];
    if (strlen(s) >= sizeof buf)
        return -1;
    strcpy(buf, s);
    unsigned bits = 0;
    for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok;
         tok = strtok_r(NULL, ",", &save)) {
        size_t i;
        for (i = 0; i < sizeof names / sizeof names[0]; i++)
            if (!strcmp(tok, names[i].name))
                break;
        if (i == sizeof names / sizeof names[0])
            return -1;
        bits |= names[i].bit;
    }
    if (!bits)
        return -1;
    *out = bits;
    return 0;
}

/* Start and fitted dimensions, in mm after scale. */
static void print_shapes(const ht_hand_shape *a, const ht_hand_shape *b)
{
    static const char *const fingers[5] = {"thumb", "index", "middle", "ring", "little"};
    printf("  %-24s %8.4f -> %8.4f\n", "scale", a->scale, b->scale);
    printf("  %-24s %8.1f -> %8.1f mm\n", "palm width", a->scale * a->palm_width_mm,
           b->scale * b->palm_width_mm);
    printf("  %-24s %8.1f -> %8.1f mm\n", "palm length", a->scale * a->palm_length_mm,
           b->scale * b->palm_length_mm);
    printf("  %-24s %8.1f -> %8.1f mm\n", "palm thickness", a->scale * a->palm_thickness_mm,
           b->scale * b->palm_thickness_mm);
    for (int f = 0; f < 5; f++) {
        double la = 0, lb = 0, ra = 0, rb = 0;
        for (int k = 0; k < 3; k++) {
            la += a->scale * a->finger_length_mm[f][k];
            lb += b->scale * b->finger_length_mm[f][k];
        }
        for (int k = 0; k < 4; k++) {
            ra += a->scale * a->finger_radius_mm[f][k] / 4;
            rb += b->scale * b->finger_radius_mm[f][k] / 4;
        }
        char what[64];
        snprintf(what, sizeof what, "%s length", fingers[f]);
        printf("  %-24s %8.1f -> %8.1f mm\n", what, la, lb);
        snprintf(what, sizeof what, "%s mean radius", fingers[f]);
        printf("  %-24s %8.1f -> %8.1f mm\n", what, ra, rb);
    }
}

int cmd_calibrate(int argc, char **argv)
{
    enum { O_FRAMES = 1, O_POSES, O_PARAMS, O_ROUNDS, O_MAX_EVALS };
    struct option longopts[TRACK_OPTS_COUNT + 9] = {
        {"output", required_argument, 0, 'o'},
        {"frames", required_argument, 0, O_FRAMES},
        {"poses", required_argument, 0, O_POSES},
        {"params", required_argument, 0, O_PARAMS},
        {"rounds", required_argument, 0, O_ROUNDS},
        {"max-evals", required_argument, 0, O_MAX_EVALS},
        {"quiet", no_argument, 0, 'q'},
        {"help", no_argument, 0, 'h'},
    };
    memcpy(longopts + 8, track_opts, sizeof track_opts);
    const char *cmd = "calibrate", *out = NULL, *poses_path = NULL;
    int frames = 10, quiet = 0, c;
    ht_calibrate_options co;
    ht_calibrate_options_default(&co);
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
        int iv;
        switch (c) {
        case 'o': out = optarg; break;
        case O_POSES: poses_path = optarg; break;
        case O_FRAMES:
            if (cli_parse_int(optarg, &frames) || frames < 1)
                return cli_usage_error(cmd, "--frames wants an integer >= 1, not '%s'", optarg);
            break;
        case O_PARAMS:
            if (parse_params(optarg, &co.params))
                return cli_usage_error(cmd, "--params is a comma-separated list of scale, "
                                       "palm, lengths and radii, not '%s'", optarg);
            break;
        case O_ROUNDS:
            if (cli_parse_int(optarg, &iv) || iv < 1 || iv > 100)
                return cli_usage_error(cmd, "--rounds wants an integer in 1..100, not '%s'",
                                       optarg);
            co.rounds = iv;
            break;
        case O_MAX_EVALS:
            if (cli_parse_int(optarg, &iv) || iv < 28)
                return cli_usage_error(cmd, "--max-evals wants an integer >= 28, not '%s'",
                                       optarg);
            co.max_evals = iv;
            break;
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_bad_option(cmd, argv);
        }
    }
    int arc = track_cli_check_args(cmd, argc, argv, out, "file (SHAPE_JSON)", &tc);
    if (arc != CLI_OK)
        return arc;
    char err[2048], path[4200];
    seq_dir seq;
    if (seq_open_source(&seq, argv[optind], &tc.src, err, sizeof err))
        return cli_error(cmd, "%s", err);
    int rc = CLI_FAIL;
    ht_tracker *t = NULL;
    ht_pose *poses = NULL, *given = NULL;
    uint16_t **depth = NULL;
    size_t n = (size_t)frames < seq.frames ? (size_t)frames : seq.frames, m = 0, ngiven = 0;
    ht_hand_shape start_shape, shape;
    ht_pose pose;
    const ht_pose *gt = seq.gt_poses && seq.gt_count > 0 ? seq.gt_poses : NULL;
    if (poses_path) {
        if (seq_read_poses(poses_path, &given, &ngiven, NULL, err, sizeof err)) {
            cli_error(cmd, "%s", err);
            goto done;
        }
        if (ngiven < n) {
            cli_usage_error(cmd, "%s has %zu poses, --frames asks for %zu", poses_path, ngiven,
                            n);
            goto done;
        }
        gt = given;
    }
    if ((rc = track_cli_finish(cmd, &tc, &seq, gt, &start_shape, &pose)) != CLI_OK)
        goto done;
    rc = CLI_FAIL;
    const size_t npix = (size_t)seq.cam.width * seq.cam.height;
    poses = calloc(n, sizeof *poses);
    depth = calloc(n, sizeof *depth);
    if (!poses || !depth) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    if (ht_tracker_create(&seq.cam, &start_shape, &tc.opt, &t) != HT_OK) {
        cli_error(cmd, "cannot create the tracker");
        goto done;
    }
    track_warn_fallbacks(cmd, t);
    /* the frames and their poses: given, or tracked with the start shape */
    for (size_t i = 0; i < n; i++) {
        if (!depth[m] && !(depth[m] = malloc(npix * sizeof **depth))) {
            cli_error(cmd, "out of memory");
            goto done;
        }
        if (seq_read_depth(&seq, i, depth[m], path, sizeof path, err, sizeof err) != HT_OK) {
            fprintf(stderr, "httrack calibrate: frame %zu skipped: %s\n", i, err);
            continue;
        }
        if (poses_path) {
            poses[m++] = given[i];
            continue;
        }
        ht_status s = ht_track_frame(t, depth[m], &pose, NULL);
        if (s == HT_OK) {
            poses[m++] = pose;
        } else if (s == HT_ERR_NO_HAND) {
            fprintf(stderr, "httrack calibrate: frame %zu has no hand near the pose: skipped\n",
                    i);
        } else {
            cli_error(cmd, "frame %zu: %s", i, ht_tracker_last_error(t));
            goto done;
        }
        if (!quiet)
            fprintf(stderr, "\rhttrack calibrate: tracked %zu/%zu frames", i + 1, n);
    }
    if (!quiet && !poses_path)
        fputc('\n', stderr);
    if (m == 0) {
        cli_error(cmd, "no frame to calibrate on");
        goto done;
    }
    ht_calibrate_stats cs;
    if (ht_calibrate_shape(t, (const uint16_t *const *)depth, m, poses, &co, &shape, &cs) !=
        HT_OK) {
        cli_error(cmd, "%s", ht_tracker_last_error(t));
        goto done;
    }
    if (ht_hand_shape_write_json(out, &shape, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    printf("calibrate: %zu frames, two-sided cost %.3f -> %.3f mm, %zu shapes scored, "
           "%d rounds, %.1f s; %s\n", m, cs.cost_start, cs.cost_end, cs.evaluations, cs.rounds,
           cs.time_s, out);
    print_shapes(&start_shape, &shape);
    rc = CLI_OK;
done:
    ht_tracker_destroy(t);
    seq_close(&seq);
    for (size_t i = 0; depth && i < n; i++)
        free(depth[i]);
    free(depth);
    free(poses);
    free(given);
    return rc;
}
