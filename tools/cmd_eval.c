/* httrack eval: compare tracked poses with the ground truth. */
#define _GNU_SOURCE
#include <cjson/cJSON.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "image_io.h"
#include "seq.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack eval RESULT_DIR SEQ_DIR [--json] [--partial]\n"
        "\n"
        "Compares RESULT_DIR/poses.csv and keypoints.csv (from httrack track) with\n"
        "the ground truth of SEQ_DIR. Writes, in RESULT_DIR:\n"
        "  eval_angles.csv     per frame, the absolute error (rad) of the 20 finger\n"
        "                      angles\n"
        "  eval_keypoints.csv  per frame, the error (mm) of the 21 keypoints, their\n"
        "                      mean and their max\n"
        "  eval.json           the summary and the per-frame figures\n"
        "and prints a summary: the mean middle-PIP error (the paper's Figure 4), the\n"
        "mean error over all finger angles, the mean keypoint error, and the\n"
        "fraction of frames whose largest keypoint error is under 10, 20, 40, 80 mm.\n"
        "Frames that httrack track did not track (RESULT_DIR/stats.csv: a status\n"
        "other than HT_OK; their rows carry the pose before) are scored as they\n"
        "are and counted apart. Results and ground truth must cover the same\n"
        "frames: files of different lengths are an error unless --partial. A\n"
        "result of httrack track --frames A:B (rows for frames A..B-1) is compared\n"
        "with the ground truth's frames A..B-1, which it must lie within.\n"
        "\n"
        "Options:\n"
        "      --json     print the whole evaluation as JSON instead\n"
        "      --partial  compare the frames that all four files hold, with a warning\n"
        "  -h, --help     this text\n"
        "\n"
        "Example:\n"
        "  httrack synth -o seq -n 10 && httrack track seq -o out\n"
        "  httrack eval out seq              # out/eval.json, eval_*.csv\n"
        "  httrack eval out seq --json > eval-copy.json\n");
}

static const double thresholds_mm[4] = {10, 20, 40, 80};

int cmd_eval(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"json", no_argument, 0, 'j'}, {"partial", no_argument, 0, 'p'},
        {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *cmd = "eval";
    int json = 0, partial = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (c) {
        case 'j': json = 1; break;
        case 'p': partial = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_bad_option(cmd, argv);
        }
    }
    if (optind + 2 != argc)
        return cli_usage_error(cmd, "want RESULT_DIR and SEQ_DIR");
    const char *res_dir = argv[optind], *seq_dir_path = argv[optind + 1];
    char err[2048], path[4200];
    ht_pose *gt = NULL, *tr = NULL;
    double *gk = NULL, *tk = NULL;
    size_t ngt = 0, ntr = 0, ngk = 0, ntk = 0, F = 0, kF = 0; /* F: the result's first frame */
    int rc = CLI_FAIL;
    cJSON *root = NULL;
    char *text = NULL;
    unsigned char *untracked = NULL; /* 1 where stats.csv says the frame was not tracked */
    io_atomic fa = {0}, fk = {0};

    snprintf(path, sizeof path, "%s/poses.csv", seq_dir_path);
    if (seq_read_poses(path, &gt, &ngt, NULL, err, sizeof err)) {
        cli_error(cmd, "ground truth: %s", err);
        goto done;
    }
    snprintf(path, sizeof path, "%s/keypoints.csv", seq_dir_path);
    if (seq_read_keypoints(path, &gk, &ngk, NULL, err, sizeof err)) {
        cli_error(cmd, "ground truth: %s", err);
        goto done;
    }
    snprintf(path, sizeof path, "%s/poses.csv", res_dir);
    if (seq_read_poses(path, &tr, &ntr, &F, err, sizeof err)) {
        cli_error(cmd, "result: %s", err);
        goto done;
    }
    snprintf(path, sizeof path, "%s/keypoints.csv", res_dir);
    if (seq_read_keypoints(path, &tk, &ntk, &kF, err, sizeof err)) {
        cli_error(cmd, "result: %s", err);
        goto done;
    }
    if (kF != F && ntr && ntk) {
        cli_error(cmd, "result: %s/poses.csv starts at frame %zu, keypoints.csv at %zu", res_dir,
                  F, kF);
        goto done;
    }
    /* the result's frames F .. F + n - 1 against the truth's rows F .. */
    size_t n = ntr;
    if (ntk < n) n = ntk;
    const size_t ng = ngt < ngk ? ngt : ngk;
    n = F >= ng ? 0 : F + n > ng ? ng - F : n;
    if (n == 0) {
        if (F > 0 && F >= ng)
            cli_error(cmd, "the result starts at frame %zu; the ground truth has %zu frames",
                      F, ng);
        else
            cli_error(cmd, "no frame to compare");
        goto done;
    }
    /* a result from frame 0 is the whole run: it must match the truth; one
     * from a later frame (track --frames A:B) must lie inside it */
    if (ntr != ntk || ngt != ngk || (F == 0 && ntr != ngt) || n != ntr) {
        char what[512];
        char since[48] = "";
        if (F)
            snprintf(since, sizeof since, " from frame %zu", F);
        snprintf(what, sizeof what, "%s holds %zu poses and %zu keypoint rows%s, the ground "
                 "truth %zu and %zu", res_dir, ntr, ntk, since, ngt, ngk);
        if (!partial) {
            cli_error(cmd, "%s: --partial compares the first %zu frames", what, n);
            goto done;
        }
        fprintf(stderr, "httrack eval: warning: %s; comparing the first %zu (--partial)\n",
                what, n);
    }
    /* the frames track did not track, from stats.csv's status column */
    untracked = calloc(n, 1);
    if (!untracked) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    size_t n_untracked = 0;
    snprintf(path, sizeof path, "%s/stats.csv", res_dir);
    FILE *sf = fopen(path, "r");
    if (sf) {
        char line[1024];
        size_t row = 0;
        while (fgets(line, sizeof line, sf)) {
            if (row++ == 0)
                continue; /* the header */
            char *comma = strchr(line, ',');
            const size_t fr = (size_t)strtoul(line, NULL, 10), f = fr - F;
            if (comma && fr >= F && f < n && strncmp(comma + 1, "HT_OK,", 6) != 0) {
                n_untracked += !untracked[f];
                untracked[f] = 1;
            }
        }
        fclose(sf);
    }

    snprintf(path, sizeof path, "%s/eval_angles.csv", res_dir);
    if (io_atomic_open(&fa, path, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    snprintf(path, sizeof path, "%s/eval_keypoints.csv", res_dir);
    if (io_atomic_open(&fk, path, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    fprintf(fa.fp, "frame");
    for (int i = HT_THUMB_CMC_FLEX; i < HT_POSE_DOF; i++)
        fprintf(fa.fp, ",%s", ht_pose_param_name(i));
    fprintf(fa.fp, ",mean\n");
    fprintf(fk.fp, "frame");
    for (int k = 0; k < HT_NUM_KEYPOINTS; k++)
        fprintf(fk.fp, ",%s", ht_keypoint_name(k));
    fprintf(fk.fp, ",mean,max\n");

    root = cJSON_CreateObject();
    cJSON *frames = cJSON_CreateArray();
    double sum_pip = 0, sum_angles = 0, sum_kp = 0, worst_kp = 0;
    double joint_sum[HT_NUM_KEYPOINTS] = {0};
    size_t under[4] = {0};
    for (size_t f = 0; f < n; f++) {
        const size_t g = F + f; /* the frame, and its truth's row */
        double fa_sum = 0;
        fprintf(fa.fp, "%zu", g);
        for (int i = HT_THUMB_CMC_FLEX; i < HT_POSE_DOF; i++) {
            double e = fabs(tr[f].p[i] - gt[g].p[i]);
            fa_sum += e;
            fprintf(fa.fp, ",%.6g", e);
        }
        fprintf(fa.fp, ",%.6g\n", fa_sum / 20);
        const double pip = fabs(tr[f].p[HT_MIDDLE_PIP_FLEX] - gt[g].p[HT_MIDDLE_PIP_FLEX]);
        sum_pip += pip;
        sum_angles += fa_sum / 20;

        double kmean = 0, kmax = 0;
        fprintf(fk.fp, "%zu", g);
        for (int k = 0; k < HT_NUM_KEYPOINTS; k++) {
            const double *a = tk + (f * HT_NUM_KEYPOINTS + k) * 3;
            const double *b = gk + (g * HT_NUM_KEYPOINTS + k) * 3;
            double d = sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                            (a[2] - b[2]) * (a[2] - b[2]));
            joint_sum[k] += d;
            kmean += d / HT_NUM_KEYPOINTS;
            kmax = fmax(kmax, d);
            fprintf(fk.fp, ",%.6g", d);
        }
        fprintf(fk.fp, ",%.6g,%.6g\n", kmean, kmax);
        sum_kp += kmean;
        worst_kp = fmax(worst_kp, kmax);
        for (int j = 0; j < 4; j++)
            under[j] += kmax < thresholds_mm[j];

        cJSON *fr = cJSON_CreateObject();
        cJSON_AddNumberToObject(fr, "frame", (double)g);
        cJSON_AddNumberToObject(fr, "middle_pip_true_rad", gt[g].p[HT_MIDDLE_PIP_FLEX]);
        cJSON_AddNumberToObject(fr, "middle_pip_tracked_rad", tr[f].p[HT_MIDDLE_PIP_FLEX]);
        cJSON_AddNumberToObject(fr, "middle_pip_error_rad", pip);
        cJSON_AddNumberToObject(fr, "finger_angle_error_rad", fa_sum / 20);
        cJSON_AddNumberToObject(fr, "keypoint_error_mean_mm", kmean);
        cJSON_AddNumberToObject(fr, "keypoint_error_max_mm", kmax);
        cJSON_AddBoolToObject(fr, "tracked", !untracked[f]);
        cJSON_AddItemToArray(frames, fr);
    }
    if (io_atomic_commit(&fa, err, sizeof err) != HT_OK ||
        io_atomic_commit(&fk, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    cJSON *sum = cJSON_AddObjectToObject(root, "summary");
    cJSON_AddNumberToObject(sum, "frames", (double)n);
    cJSON_AddNumberToObject(sum, "first_frame", (double)F);
    cJSON_AddNumberToObject(sum, "frames_not_tracked", (double)n_untracked);
    cJSON_AddNumberToObject(sum, "middle_pip_error_rad", sum_pip / n);
    cJSON_AddNumberToObject(sum, "finger_angle_error_rad", sum_angles / n);
    cJSON_AddNumberToObject(sum, "keypoint_error_mean_mm", sum_kp / n);
    cJSON_AddNumberToObject(sum, "keypoint_error_max_mm", worst_kp);
    cJSON *succ = cJSON_AddObjectToObject(sum, "frames_with_max_keypoint_error_under");
    for (int j = 0; j < 4; j++) {
        char key[16];
        snprintf(key, sizeof key, "%gmm", thresholds_mm[j]);
        cJSON_AddNumberToObject(succ, key, (double)under[j] / n);
    }
    cJSON *per_joint = cJSON_AddObjectToObject(sum, "keypoint_error_mean_mm_per_joint");
    for (int k = 0; k < HT_NUM_KEYPOINTS; k++)
        cJSON_AddNumberToObject(per_joint, ht_keypoint_name(k), joint_sum[k] / n);
    cJSON_AddItemToObject(root, "frames", frames);
    text = cJSON_Print(root);
    if (!text) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    snprintf(path, sizeof path, "%s/eval.json", res_dir);
    if (io_atomic_open(&fa, path, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    fprintf(fa.fp, "%s\n", text);
    if (io_atomic_commit(&fa, err, sizeof err) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    if (json) {
        printf("%s\n", text);
    } else {
        char from[64] = "";
        if (F)
            snprintf(from, sizeof from, " (%zu to %zu)", F, F + n - 1);
        printf("eval: %zu frames%s: middle PIP error %.4f rad, finger angles %.4f rad, "
               "keypoints %.2f mm mean, %.1f mm worst; frames under 10/20/40/80 mm: "
               "%.0f%% %.0f%% %.0f%% %.0f%%\n",
               n, from, sum_pip / n, sum_angles / n, sum_kp / n, worst_kp, 100.0 * under[0] / n,
               100.0 * under[1] / n, 100.0 * under[2] / n, 100.0 * under[3] / n);
        if (n_untracked)
            printf("eval: %zu of the %zu frames were not tracked (stats.csv), scored with the "
                   "pose carried over\n", n_untracked, n);
    }
    rc = CLI_OK;
done:
    io_atomic_abort(&fa);
    io_atomic_abort(&fk);
    cJSON_Delete(root);
    free(text);
    free(gt);
    free(tr);
    free(gk);
    free(tk);
    free(untracked);
    return rc;
}
