/* A complete program that tracks a sequence folder with libhandtrack's
 * public API alone (the same steps as `httrack track`, without its
 * bookkeeping):
 *
 *     track_sequence SEQ_DIR OUT_POSES.csv [FRAMES]
 *
 * SEQ_DIR holds camera.json (with its optional depth keys) and
 * depth/000000.png, ...; the start pose is SEQ_DIR/poses.csv's first row
 * when there is one, else the pose ht_initialize() finds in frame 0. Each
 * frame's pose goes to OUT_POSES.csv, and a line per frame to stdout.
 *
 * Build it against an installed libhandtrack:
 *     cc -std=c11 track_sequence.c -o track_sequence $(pkg-config --cflags --libs handtrack)
 */
#include <handtrack.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    if (argc < 3 || argc > 4) {
        fprintf(stderr, "usage: %s SEQ_DIR OUT_POSES.csv [FRAMES]\n", argv[0]);
        return 2;
    }
    const char *seq = argv[1], *out = argv[2];
    const long frames = argc == 4 ? strtol(argv[3], NULL, 10) : 1000000;
    char path[4096], err[1024];
    int rc = 1;
    ht_camera cam;
    ht_depth_format fmt;
    ht_tracker *t = NULL;
    ht_pose *poses = NULL;
    uint16_t *depth = NULL;

    /* 1. the camera and how its frames store depth */
    snprintf(path, sizeof path, "%s/camera.json", seq);
    ht_depth_format_default(&fmt);
    if (ht_camera_read_json(path, &cam, err, sizeof err) != HT_OK ||
        ht_depth_format_read_json(path, &fmt, err, sizeof err) != HT_OK) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }
    /* 2. a tracker with the default hand and options (the two-sided cost) */
    ht_options opt;
    ht_options_default(&opt);
    if (fmt.max_mm > 0) { /* the sensor's depth range, when camera.json gives one */
        opt.depth_min_mm = fmt.min_mm;
        opt.depth_max_mm = fmt.max_mm;
    }
    ht_status s = ht_tracker_create(&cam, NULL, &opt, &t);
    if (s != HT_OK) {
        fprintf(stderr, "ht_tracker_create: %s\n", ht_status_string(s));
        return 1;
    }
    depth = malloc((size_t)cam.width * (size_t)cam.height * sizeof *depth);
    poses = malloc(100000 * sizeof *poses);
    if (!depth || !poses)
        goto done;

    /* 3. the start pose: the ground truth's first row, else frame 0 alone */
    const size_t cap = (size_t)(frames > 0 && frames < 100000 ? frames : 100000);
    ht_pose pose;
    size_t got = 0;
    snprintf(path, sizeof path, "%s/poses.csv", seq);
    /* (the whole file is read: a capacity below its rows is an error) */
    int have_start = ht_poses_csv_read(path, poses, 100000, &got, NULL, 0) == HT_OK && got > 0;
    if (have_start)
        pose = poses[0];
    else
        ht_pose_default(&pose);

    /* 4. frame after frame, each from the last pose */
    size_t n = 0;
    for (long k = 0; k < frames && (size_t)k < cap; k++) {
        snprintf(path, sizeof path, "%s/depth/%06ld.png", seq, k);
        if (ht_depth_read(path, &fmt, depth, cam.width, cam.height, err, sizeof err) != HT_OK) {
            if (k == 0)
                fprintf(stderr, "%s\n", err);
            break; /* the end of the sequence (or a frame it cannot read) */
        }
        if (!have_start) {
            ht_init_stats is;
            if ((s = ht_initialize(t, depth, &pose, &is)) != HT_OK) {
                fprintf(stderr, "frame %ld: %s\n", k, ht_tracker_last_error(t));
                goto done;
            }
            have_start = 1;
        }
        ht_frame_stats st;
        s = ht_track_frame(t, depth, &pose, &st);
        if (s != HT_OK && s != HT_ERR_NO_HAND) { /* no hand: the pose is kept */
            fprintf(stderr, "frame %ld: %s\n", k, ht_tracker_last_error(t));
            goto done;
        }
        printf("frame %ld: %s, cost %.3f mm, coverage %.2f / %.2f, palm at %.1f %.1f %.1f mm\n",
               k, ht_status_name(s), st.cost, st.coverage_data, st.coverage_model,
               pose.p[HT_PALM_TX], pose.p[HT_PALM_TY], pose.p[HT_PALM_TZ]);
        poses[n++] = pose;
    }
    if (n == 0)
        goto done;
    /* 5. the poses, in the format httrack and the Python binding read */
    if (ht_poses_csv_write(out, poses, n, err, sizeof err) != HT_OK) {
        fprintf(stderr, "%s\n", err);
        goto done;
    }
    printf("%zu frames tracked on %s; poses in %s\n", n, ht_tracker_device(t), out);
    rc = 0;
done:
    free(depth);
    free(poses);
    ht_tracker_destroy(t);
    return rc;
}
