/* httrack synth: the paper's synthetic benchmark sequence, and variants with
 * what real data has (noise, quantization, missing pixels, global motion, a
 * different hand shape). */
#define _GNU_SOURCE
#include <dirent.h>
#include <errno.h>
#include <unistd.h>
#include <getopt.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "seq.h"

#define PI 3.14159265358979323846

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack synth -o DIR [OPTIONS]\n"
        "\n"
        "Writes the synthetic benchmark sequence of Ben-Henia and Bouakaz: a right\n"
        "hand facing the camera about half a metre away, 320x240, in which every\n"
        "finger but the thumb and the index opens, closes and opens again, with\n"
        "abduction. DIR gets camera.json, depth/000000.png ..., and the ground\n"
        "truth poses.csv and keypoints.csv (see the README for the format).\n"
        "\n"
        "Options:\n"
        "  -o, --output DIR     output folder (created); one that holds anything is\n"
        "                       refused unless --force\n"
        "      --force          write into a folder that is not empty: its camera.json,\n"
        "                       poses.csv, keypoints.csv and numbered frames in depth/\n"
        "                       and mask/ are removed first, so that it holds exactly\n"
        "                       the new sequence\n"
        "  -n, --frames N       number of frames (default 100)\n"
        "      --distance MM    palm centre distance from the camera (default 600)\n"
        "      --camera NAME    a sensor's intrinsics and image size instead of the\n"
        "                       paper's 320x240: kinect1 (640x480, fx 588), sr300,\n"
        "                       sr305, qvga, paper; the depth is written in mm\n"
        "      --noise MM       Gaussian depth noise, standard deviation (default 0)\n"
        "      --quantize MM    round depth to multiples of MM (default 1: whole mm)\n"
        "      --missing FRAC   drop this fraction of hand pixels at random, and as\n"
        "                       much again along the silhouette (default 0)\n"
        "      --motion-mm MM   global palm motion: peak translation per frame (default 0)\n"
        "      --motion-deg DEG global palm motion: peak rotation per frame (default 0)\n"
        "      --shape SHAPE    hand shape of the synthesized hand: a JSON file, or a\n"
        "                       shipped shape's name, default or large (default: the\n"
        "                       library's default hand, which the tracker also uses)\n"
        "      --seed N         seed of the noise and dropout (default 1)\n"
        "  -q, --quiet          print only the summary line\n"
        "  -h, --help           this text\n"
        "\n"
        "Example, the paper's sequence and a harder one:\n"
        "  httrack synth -o out/paper\n"
        "  httrack synth -o out/real --noise 2.5 --missing 0.05 --motion-mm 10 \\\n"
        "      --motion-deg 5 --shape large\n");
}

static double rng_gauss(uint64_t *s)
{
    double u1 = cli_rng_uniform(s), u2 = cli_rng_uniform(s);
    if (u1 < 1e-300)
        u1 = 1e-300;
    return sqrt(-2.0 * log(u1)) * cos(2.0 * PI * u2);
}

typedef struct synth_opts {
    int frames;
    double distance_mm, noise_mm, quantize_mm, missing, motion_mm, motion_deg;
    uint64_t seed;
} synth_opts;

/* The ground-truth pose of frame i. The closing phase s goes 0 -> 1 -> 0;
 * the ring and little fingers lag the middle finger a little, so the fingers
 * are not one rigid unit, and they spread when open and close up when
 * flexed. The thumb and the index keep their pose. */
static void pose_of_frame(const synth_opts *o, int i, ht_pose *p)
{
    ht_pose_default(p);
    const int n = o->frames;
    const double t = n > 1 ? (double)i / (n - 1) : 0.0;
    p->p[HT_PALM_TZ] = o->distance_mm;
    p->p[HT_PALM_RX] = 0.15; /* tilt the palm a little, fingers away */

    p->p[HT_INDEX_MCP_ABD] = 0.08;
    p->p[HT_INDEX_MCP_FLEX] = 0.1;
    p->p[HT_INDEX_PIP_FLEX] = 0.15;

    static const struct {
        int finger;
        double lag, abd_open;
    } moving[] = {{HT_MIDDLE, 0.0, 0.05}, {HT_RING, 0.04, -0.15}, {HT_LITTLE, 0.08, -0.30}};
    for (size_t k = 0; k < sizeof moving / sizeof moving[0]; k++) {
        double tt = t - moving[k].lag;
        double s = tt <= 0 ? 0 : 0.5 - 0.5 * cos(2.0 * PI * tt);
        int b = HT_FINGER_PARAM(moving[k].finger);
        p->p[b + 0] = 1.25 * s;                     /* MCP flexion */
        p->p[b + 1] = moving[k].abd_open * (1 - s); /* abduction   */
        p->p[b + 2] = 1.45 * s;                     /* PIP         */
        p->p[b + 3] = 0.95 * s;                     /* DIP         */
    }

    if (o->motion_mm > 0 || o->motion_deg > 0) {
        /* Smooth sinusoids whose speed never exceeds the peaks per frame:
         * per axis amplitude A, angular frequency w, |v| <= sqrt(3) A w. */
        const double w[3] = {2 * PI / 47.0, 2 * PI / 61.0, 2 * PI / 53.0};
        const double ph[3] = {0.3, 1.7, 2.9};
        for (int a = 0; a < 3; a++) {
            double at = o->motion_mm / (sqrt(3.0) * w[a]);
            double ar = o->motion_deg * PI / 180.0 / (sqrt(3.0) * w[a]);
            /* translation along z kept at half amplitude: depth moves less */
            p->p[HT_PALM_TX + a] += (a == 2 ? 0.5 : 1.0) * at * sin(w[a] * i + ph[a]);
            p->p[HT_PALM_RX + a] += ar * sin(w[a] * i + ph[(a + 1) % 3]);
        }
    }
}

/* Noise, quantization and dropout as a depth sensor would give them. */
static void degrade(const synth_opts *o, int w, int h, uint16_t *d, uint64_t *rng)
{
    if (o->missing > 0) {
        /* silhouette dropout first, on the clean image */
        uint8_t *edge = calloc((size_t)w * h, 1);
        if (edge) {
            for (int y = 1; y < h - 1; y++)
                for (int x = 1; x < w - 1; x++) {
                    size_t i = (size_t)y * w + x;
                    if (!d[i])
                        continue;
                    if (!d[i - 1] || !d[i + 1] || !d[i - w] || !d[i + w] ||
                        abs((int)d[i] - (int)d[i + 1]) > 20 || abs((int)d[i] - (int)d[i + w]) > 20)
                        edge[i] = 1;
                }
            size_t n_hand = 0, n_edge = 0;
            for (size_t i = 0; i < (size_t)w * h; i++) {
                n_hand += d[i] != 0;
                n_edge += edge[i];
            }
            double p_edge = n_edge ? fmin(1.0, o->missing * (double)n_hand / n_edge) : 0;
            for (size_t i = 0; i < (size_t)w * h; i++)
                if (edge[i] && cli_rng_uniform(rng) < p_edge)
                    d[i] = 0;
            free(edge);
        }
    }
    for (size_t i = 0; i < (size_t)w * h; i++) {
        if (!d[i])
            continue;
        if (o->missing > 0 && cli_rng_uniform(rng) < o->missing) {
            d[i] = 0;
            continue;
        }
        double z = d[i];
        if (o->noise_mm > 0)
            z += o->noise_mm * rng_gauss(rng);
        if (o->quantize_mm > 1)
            z = o->quantize_mm * floor(z / o->quantize_mm + 0.5);
        z = floor(z + 0.5);
        d[i] = z < 1 ? 1 : z > 65535 ? 65535 : (uint16_t)z;
    }
}

/* The output folder: refused when it holds anything, unless force; then
 * what a sequence is made of is removed, so that only the new one is left
 * (a 10-frame sequence over a 100-frame one must not keep frames 10..99). */
static int clear_output(const char *cmd, const char *out, int force)
{
    static const char *const files[] = {"camera.json", "poses.csv", "keypoints.csv"};
    static const char *const dirs[] = {"depth", "mask"};
    char path[4300];
    DIR *d = opendir(out);
    if (!d)
        return errno == ENOENT || errno == ENOTDIR
                   ? CLI_OK /* not there: cli_mkdir_p() makes it, or says why not */
                   : cli_error(cmd, "cannot open %s: %s", out, strerror(errno));
    int empty = 1;
    struct dirent *de;
    while ((de = readdir(d)))
        if (strcmp(de->d_name, ".") && strcmp(de->d_name, ".."))
            empty = 0;
    closedir(d);
    if (empty)
        return CLI_OK;
    if (!force)
        return cli_usage_error(cmd, "%s is not empty: --force replaces the sequence in it", out);
    size_t removed = 0;
    for (size_t i = 0; i < sizeof files / sizeof *files; i++) {
        snprintf(path, sizeof path, "%s/%s", out, files[i]);
        if (unlink(path) == 0)
            removed++;
        else if (errno != ENOENT)
            return cli_error(cmd, "cannot remove %s: %s", path, strerror(errno));
    }
    for (size_t i = 0; i < sizeof dirs / sizeof *dirs; i++) {
        snprintf(path, sizeof path, "%s/%s", out, dirs[i]);
        if (!(d = opendir(path)))
            continue;
        while ((de = readdir(d))) {
            if (seq_frame_number(de->d_name) < 0)
                continue;
            snprintf(path, sizeof path, "%s/%s/%s", out, dirs[i], de->d_name);
            if (unlink(path) != 0) {
                const int e = errno;
                closedir(d);
                return cli_error(cmd, "cannot remove %s: %s", path, strerror(e));
            }
            removed++;
        }
        closedir(d);
    }
    if (removed)
        fprintf(stderr, "httrack synth: --force: removed %zu files of the sequence in %s\n",
                removed, out);
    return CLI_OK;
}

int cmd_synth(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'},  {"frames", required_argument, 0, 'n'},
        {"distance", required_argument, 0, 'D'}, {"noise", required_argument, 0, 'N'},
        {"quantize", required_argument, 0, 'Q'}, {"missing", required_argument, 0, 'M'},
        {"motion-mm", required_argument, 0, 'T'}, {"motion-deg", required_argument, 0, 'R'},
        {"shape", required_argument, 0, 'S'},    {"seed", required_argument, 0, 's'},
        {"quiet", no_argument, 0, 'q'},          {"help", no_argument, 0, 'h'},
        {"force", no_argument, 0, 'F'},          {"camera", required_argument, 0, 'C'},
        {0, 0, 0, 0}};
    const char *cmd = "synth", *out = NULL, *shape_path = NULL, *camera = NULL;
    int force = 0;
    synth_opts o = {100, 600.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1};
    int quiet = 0, c, seed = 1;
    optind = 1;
    int li = 0;
    while ((c = getopt_long(argc, argv, "o:n:qh", longopts, &li)) != -1) {
        double v;
        switch (c) {
        case 'o': out = optarg; break;
        case 'n':
            if (cli_parse_int(optarg, &o.frames) || o.frames < 1 || o.frames > 100000)
                return cli_usage_error(cmd, "--frames wants an integer in 1..100000, not '%s'", optarg);
            break;
        case 'D': case 'N': case 'Q': case 'M': case 'T': case 'R':
            if (cli_parse_double(optarg, &v) || v < 0)
                return cli_usage_error(cmd, "--%s wants a number >= 0, not '%s'",
                                       longopts[li].name, optarg);
            if (c == 'D') o.distance_mm = v;
            if (c == 'N') o.noise_mm = v;
            if (c == 'Q') o.quantize_mm = v;
            if (c == 'M') o.missing = v;
            if (c == 'T') o.motion_mm = v;
            if (c == 'R') o.motion_deg = v;
            break;
        case 'S': shape_path = optarg; break;
        case 'C':
            if (ht_camera_preset(optarg, NULL, NULL, NULL, 0) != HT_OK)
                return cli_usage_error(cmd, "unknown --camera '%s' (kinect1, sr300, sr305, "
                                       "qvga, paper)", optarg);
            camera = optarg;
            break;
        case 's':
            if (cli_parse_int(optarg, &seed))
                return cli_usage_error(cmd, "--seed wants an integer, not '%s'", optarg);
            o.seed = (uint64_t)(int64_t)seed;
            break;
        case 'q': quiet = 1; break;
        case 'F': force = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_bad_option(cmd, argv);
        }
    }
    if (optind < argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (out) {
        const int r = clear_output(cmd, out, force);
        if (r != CLI_OK)
            return r;
    }
    if (!out)
        return cli_usage_error(cmd, "the output folder is missing (-o DIR)");
    if (o.missing >= 1)
        return cli_usage_error(cmd, "--missing must be below 1");
    if (o.distance_mm < 150 || o.distance_mm > 5000)
        return cli_usage_error(cmd, "--distance must be within 150..5000 mm");

    char err[1024], path[4200];
    ht_status s;
    ht_hand_shape shape;
    ht_hand_shape_default(&shape);
    if (shape_path && (s = cli_read_shape(shape_path, &shape, err, sizeof err)) != HT_OK)
        return cli_error(cmd, "%s", err);
    ht_camera cam;
    ht_camera_default(&cam);
    if (camera && (s = ht_camera_preset(camera, &cam, NULL, err, sizeof err)) != HT_OK)
        return cli_error(cmd, "%s", err);

    snprintf(path, sizeof path, "%s/depth", out);
    if (cli_mkdir_p(path))
        return cli_error(cmd, "cannot create folder '%s': %s", path, strerror(errno));

    const size_t npix = (size_t)cam.width * cam.height;
    ht_pose *poses = malloc((size_t)o.frames * sizeof *poses);
    double *kp = malloc((size_t)o.frames * HT_NUM_KEYPOINTS * 3 * sizeof *kp);
    uint16_t *depth = malloc((size_t)o.frames * npix * sizeof *depth);
    ht_tracker *t = NULL;
    int rc = CLI_FAIL;
    if (!poses || !kp || !depth) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    for (int i = 0; i < o.frames; i++) {
        pose_of_frame(&o, i, &poses[i]);
        ht_pose_keypoints(&shape, &poses[i], kp + (size_t)i * HT_NUM_KEYPOINTS * 3);
    }
    if ((s = ht_tracker_create(&cam, &shape, NULL, &t)) != HT_OK) {
        cli_error(cmd, "cannot create the renderer: %s", ht_status_string(s));
        goto done;
    }
    if ((s = ht_render_depth(t, poses, (size_t)o.frames, depth)) != HT_OK) {
        cli_error(cmd, "rendering failed: %s", ht_tracker_last_error(t));
        goto done;
    }

    snprintf(path, sizeof path, "%s/camera.json", out);
    if ((s = ht_camera_write_json(path, &cam, err, sizeof err)) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    uint64_t rng = o.seed;
    size_t total = 0, lo = (size_t)-1, hi = 0;
    for (int i = 0; i < o.frames; i++) {
        uint16_t *d = depth + (size_t)i * npix;
        degrade(&o, cam.width, cam.height, d, &rng);
        size_t count = 0;
        ht_depth_to_points(&cam, d, 1, 0, NULL, 0, &count);
        total += count;
        lo = count < lo ? count : lo;
        hi = count > hi ? count : hi;
        snprintf(path, sizeof path, "%s/depth/%06d.png", out, i);
        if ((s = ht_depth_png_write(path, d, cam.width, cam.height, err, sizeof err)) != HT_OK) {
            cli_error(cmd, "%s", err);
            goto done;
        }
        if (!quiet)
            printf("frame %3d: %5zu points, middle PIP %.3f rad\n", i, count,
                   poses[i].p[HT_MIDDLE_PIP_FLEX]);
    }
    snprintf(path, sizeof path, "%s/poses.csv", out);
    if ((s = ht_poses_csv_write(path, poses, (size_t)o.frames, err, sizeof err)) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    snprintf(path, sizeof path, "%s/keypoints.csv", out);
    if ((s = ht_keypoints_csv_write(path, kp, (size_t)o.frames, err, sizeof err)) != HT_OK) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    printf("synth: %d frames of %dx%d in %s, %.0f points a frame on average (%zu..%zu)\n",
           o.frames, cam.width, cam.height, out, (double)total / o.frames, lo, hi);
    rc = CLI_OK;
done:
    ht_tracker_destroy(t);
    free(poses);
    free(kp);
    free(depth);
    return rc;
}
