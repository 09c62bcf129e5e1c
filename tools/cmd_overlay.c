/* httrack overlay: the fitted model drawn on the frames it was fitted to,
 * so that a user can see whether tracking worked. */
#define _GNU_SOURCE
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "image_io.h"
#include "seq.h"
#include "video.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: httrack overlay SEQ_DIR RESULT_DIR -o OUT_DIR [OPTIONS]\n"
        "\n"
        "Draws the poses of RESULT_DIR/poses.csv (from httrack track) on the depth\n"
        "frames of SEQ_DIR they were fitted to, one PNG a frame: OUT_DIR/NNNNNN.png.\n"
        "Each picture is the frame cropped to the model with a margin, twice, side\n"
        "by side (4 dark pixels between):\n"
        "  left   the observed depth in false colour (yellow near, purple far, over\n"
        "         the model's depth range and 60 mm either side; grey beyond it,\n"
        "         black where the camera saw nothing)\n"
        "  right  the model's signed depth minus the frame's on the model's pixels:\n"
        "         blue where the model is in front of the data, white where they\n"
        "         agree, red where it is behind (hidden in the data), saturated at\n"
        "         --diff-range mm; yellow where the model covers no data; the frame\n"
        "         in grey elsewhere\n"
        "and on both: the model's silhouette outline in magenta, the 21 keypoints\n"
        "and bones in green, and the ground truth's (SEQ_DIR/keypoints.csv, when\n"
        "the sequence has it) in cyan.\n"
        "The hand shape is RESULT_DIR/shape.json when it is there (track\n"
        "--calibrate writes it), else --shape, else the default hand.\n"
        "\n"
        "Options:\n"
        "  -o, --output DIR        folder for the PNGs (created)\n"
        "      --frames A:B        frames A to B-1 (A: to the end, K one frame; several\n"
        "                          with commas, 0:3,50,99; default: every frame\n"
        "                          RESULT_DIR has)\n"
        "      --full              the whole frame, not a crop\n"
        "      --zoom K            each frame pixel becomes K x K (1..16; default: so\n"
        "                          that a crop is at least 360 pixels high, at most 8)\n"
        "      --diff-range MM     where the right panel saturates (default 25, the\n"
        "                          cost's fd_tau)\n"
        "      --shape SHAPE       hand shape (a JSON file, or a shipped shape's name:\n"
        "                          default, large), when RESULT_DIR has no shape.json\n"
        "      --camera NAME       a sensor preset, as for httrack track\n"
        "      --depth-scale MM    mm per stored depth unit, as for httrack track\n"
        "      --depth-format F    gray16 or nyu_rgb, as for httrack track\n"
        "      --video FILE        the pictures joined into a video as well, in the\n"
        "                          order drawn: FILE.mp4 (.mkv, .mov: H.264; other\n"
        "                          names: ffmpeg's choice for the container) through\n"
        "                          ffmpeg, found on PATH; FILE.gif, an animated GIF\n"
        "                          (256 colours a frame), without ffmpeg\n"
        "      --fps N             the video's frames a second (default 10; 30 plays\n"
        "                          a 30 Hz sensor's frames at their own speed; at\n"
        "                          most 50 for a GIF, whose delays are hundredths)\n"
        "  -q, --quiet             no line per frame\n"
        "  -h, --help              this text\n"
        "\n"
        "A frame whose depth file is missing or broken, or that RESULT_DIR has no\n"
        "pose for, is skipped with a message; the exit status is 1 when no picture\n"
        "was written.\n"
        "\n"
        "With --video every picture (the PNGs too) shows one crop for the whole\n"
        "run, the union of the frames' own crops, at one zoom chosen for it (or\n"
        "--zoom), so the video neither jumps nor rescales. For ffmpeg an odd width\n"
        "or height gains one column or row of the dark gap colour (H.264's\n"
        "yuv420p wants even sides). A skipped frame is left out of the video: it\n"
        "has one frame a picture. The file appears under its name only when it is\n"
        "complete. When the video cannot be made (no ffmpeg on PATH, a GIF from\n"
        "an httrack built without giflib, ffmpeg failing: its last lines are in\n"
        "the message), the PNGs are written all the same and the exit status is 1.\n"
        "\n"
        "Examples:\n"
        "  httrack track seq -o out && httrack overlay seq out -o out/overlay --frames 0:3\n"
        "  httrack overlay seq out -o out/overlay -q --video out/track.mp4 --fps 30\n");
}

enum { GAP = 4 };
static const uint8_t C_OUTLINE[3] = {255, 0, 255}, C_KP[3] = {0, 220, 0},
                     C_TRUTH[3] = {0, 255, 255}, C_NO_DATA[3] = {255, 210, 0},
                     C_GAP[3] = {32, 32, 32};

/* One item of --frames: A:B, A: or K into [*a, *b); b = 0 for "to the
 * end". */
static int parse_range(const char *s, size_t *a, size_t *b)
{
    char buf[64];
    int x, y;
    if (strlen(s) >= sizeof buf)
        return -1;
    snprintf(buf, sizeof buf, "%s", s);
    char *colon = strchr(buf, ':');
    if (!colon) {
        if (cli_parse_int(buf, &x) || x < 0)
            return -1;
        *a = (size_t)x;
        *b = (size_t)x + 1;
        return 0;
    }
    *colon = 0;
    if (cli_parse_int(buf, &x) || x < 0)
        return -1;
    *a = (size_t)x;
    *b = 0;
    if (colon[1]) {
        if (cli_parse_int(colon + 1, &y) || y <= x)
            return -1;
        *b = (size_t)y;
    }
    return 0;
}

/* --frames: ranges separated by commas ("0:3,50,99:"), at most MAX_RANGES. */
enum { MAX_RANGES = 64 };
static int parse_ranges(const char *s, size_t *a, size_t *b, int *n)
{
    char buf[1024];
    if (strlen(s) >= sizeof buf)
        return -1;
    snprintf(buf, sizeof buf, "%s", s);
    *n = 0;
    for (char *tok = buf;;) {
        char *comma = strchr(tok, ',');
        if (comma)
            *comma = 0;
        if (*n == MAX_RANGES || parse_range(tok, &a[*n], &b[*n]))
            return -1; /* an empty item too: "0,", ",0", "0,,1" */
        (*n)++;
        if (!comma)
            break;
        tok = comma + 1;
    }
    return *n ? 0 : -1;
}

/* A few stops of matplotlib's viridis, t in [0, 1]. */
static void viridis(double t, uint8_t *rgb)
{
    static const uint8_t stops[5][3] = {
        {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    const double x = t * 4;
    int i = (int)x;
    if (i > 3)
        i = 3;
    const double f = x - i;
    for (int c = 0; c < 3; c++)
        rgb[c] = (uint8_t)lround(stops[i][c] + f * (stops[i + 1][c] - stops[i][c]));
}

/* Blue (d = -1) - white (0) - red (+1), ColorBrewer's RdBu ends. */
static void diverging(double d, uint8_t *rgb)
{
    static const uint8_t lo[3] = {33, 102, 172}, mid[3] = {247, 247, 247}, hi[3] = {178, 24, 43};
    d = d < -1 ? -1 : d > 1 ? 1 : d;
    const uint8_t *end = d < 0 ? lo : hi;
    const double f = fabs(d);
    for (int c = 0; c < 3; c++)
        rgb[c] = (uint8_t)lround(mid[c] + f * (end[c] - mid[c]));
}

typedef struct canvas {
    uint8_t *px;
    int w, h;
} canvas;

static void put(canvas *cv, int x, int y, const uint8_t *rgb)
{
    if (x < 0 || y < 0 || x >= cv->w || y >= cv->h)
        return;
    memcpy(cv->px + 3 * ((size_t)y * (size_t)cv->w + (size_t)x), rgb, 3);
}

/* A one-pixel line from (x0, y0) to (x1, y1), clipped to [lo, hi) in x. */
static void line(canvas *cv, double x0, double y0, double x1, double y1, int lo, int hi,
                 const uint8_t *rgb)
{
    const double n = fmax(fabs(x1 - x0), fabs(y1 - y0));
    if (!(n < 1e5))
        return;
    for (int s = 0; s <= (int)ceil(n); s++) {
        const double f = n > 0 ? s / ceil(n) : 0;
        const int x = (int)floor(x0 + f * (x1 - x0)), y = (int)floor(y0 + f * (y1 - y0));
        if (x >= lo && x < hi)
            put(cv, x, y, rgb);
    }
}

static void disc(canvas *cv, double cx, double cy, double r, int lo, int hi,
                 const uint8_t *rgb)
{
    for (int y = (int)floor(cy - r); y <= (int)ceil(cy + r); y++)
        for (int x = (int)floor(cx - r); x <= (int)ceil(cx + r); x++)
            if (x >= lo && x < hi && (x + .5 - cx) * (x + .5 - cx) + (y + .5 - cy) * (y + .5 - cy) <= r * r)
                put(cv, x, y, rgb);
}

/* The part of the frame a picture shows, and its zoom. */
typedef struct view {
    int x0, y0, w, h, zoom;
} view;

/* --zoom, or by default so that a crop h pixels high is at least 360
 * pixels high, at most 8. */
static int pick_zoom(int h, int zoom)
{
    if (zoom > 0)
        return zoom;
    const int z = (360 + h - 1) / h;
    return z < 1 ? 1 : z > 8 ? 8 : z;
}

/* The crop: the model's pixels (else its keypoints in the image, else the
 * whole frame) with a margin of a quarter of its larger side, at least 16
 * pixels. */
static view choose_view(const ht_camera *cam, const uint16_t *model, const double *kp, int full,
                        int zoom)
{
    view v = {0, 0, cam->width, cam->height, 1};
    int x0 = cam->width, y0 = cam->height, x1 = -1, y1 = -1;
    for (int y = 0; y < cam->height; y++)
        for (int x = 0; x < cam->width; x++)
            if (model[(size_t)y * (size_t)cam->width + (size_t)x]) {
                x0 = x < x0 ? x : x0;
                x1 = x > x1 ? x : x1;
                y0 = y < y0 ? y : y0;
                y1 = y > y1 ? y : y1;
            }
    for (int k = 0; x1 < 0 && k < HT_NUM_KEYPOINTS; k++) {
        const double *p = kp + 3 * k;
        if (!(p[2] > 0))
            continue;
        const double u = cam->fx * p[0] / p[2] + cam->cx, w = cam->fy * p[1] / p[2] + cam->cy;
        if (u >= 0 && w >= 0 && u < cam->width && w < cam->height) {
            x0 = x1 = (int)u;
            y0 = y1 = (int)w;
        }
    }
    if (!full && x1 >= 0) {
        const int side = (x1 - x0 > y1 - y0 ? x1 - x0 : y1 - y0) + 1;
        const int m = side / 4 > 16 ? side / 4 : 16;
        v.x0 = x0 - m > 0 ? x0 - m : 0;
        v.y0 = y0 - m > 0 ? y0 - m : 0;
        v.w = (x1 + m < cam->width ? x1 + m : cam->width - 1) - v.x0 + 1;
        v.h = (y1 + m < cam->height ? y1 + m : cam->height - 1) - v.y0 + 1;
    }
    v.zoom = pick_zoom(v.h, zoom);
    return v;
}

/* The smallest view holding a and b, at the zoom for its height. */
static view union_view(const view *a, const view *b, int zoom)
{
    view u;
    u.x0 = a->x0 < b->x0 ? a->x0 : b->x0;
    u.y0 = a->y0 < b->y0 ? a->y0 : b->y0;
    const int x1 = a->x0 + a->w > b->x0 + b->w ? a->x0 + a->w : b->x0 + b->w;
    const int y1 = a->y0 + a->h > b->y0 + b->h ? a->y0 + a->h : b->y0 + b->h;
    u.w = x1 - u.x0;
    u.h = y1 - u.y0;
    u.zoom = pick_zoom(u.h, zoom);
    return u;
}

/* The range of the nonzero depths of img within v, into *lo..*hi; 0 when
 * there is none. */
static int depth_range(const ht_camera *cam, const view *v, const uint16_t *img, double *lo,
                       double *hi)
{
    *lo = 1e9;
    *hi = -1e9;
    for (int y = v->y0; y < v->y0 + v->h; y++)
        for (int x = v->x0; x < v->x0 + v->w; x++) {
            const double z = img[(size_t)y * (size_t)cam->width + (size_t)x];
            if (z > 0) {
                *lo = fmin(*lo, z);
                *hi = fmax(*hi, z);
            }
        }
    return *hi > 0;
}

/* Draws one frame's picture into cv (already sized for v). */
static void draw(canvas *cv, const ht_camera *cam, const view *v, const uint16_t *obs,
                 const uint16_t *model, const double *kp, const double *truth,
                 double diff_range)
{
    const int k = v->zoom, pw = v->w * k;
    /* the false-colour range: the model's depth and 60 mm either side, or
     * with no model in view the frame's own range */
    double zlo, zhi;
    if (depth_range(cam, v, model, &zlo, &zhi)) {
        zlo -= 60;
        zhi += 60;
    } else {
        depth_range(cam, v, obs, &zlo, &zhi);
    }
    const double span = zhi > zlo ? zhi - zlo : 1;
    for (int i = 0; i < cv->w * cv->h; i++)
        memcpy(cv->px + 3 * (size_t)i, C_GAP, 3);

    for (int Y = 0; Y < v->h * k; Y++)
        for (int X = 0; X < pw; X++) {
            const int x = v->x0 + X / k, y = v->y0 + Y / k;
            const size_t i = (size_t)y * (size_t)cam->width + (size_t)x;
            const double zo = obs[i], zm = model[i];
            uint8_t left[3] = {0, 0, 0}, right[3] = {0, 0, 0};
            if (zo > 0) {
                const double t = (zhi - zo) / span; /* 1 near, 0 far */
                if (t >= 0 && t <= 1) {
                    viridis(t, left);
                } else {
                    const uint8_t g = t > 1 ? 200 : 90;
                    left[0] = left[1] = left[2] = g;
                }
                const double tg = t < 0 ? 0 : t > 1 ? 1 : t;
                right[0] = right[1] = right[2] = (uint8_t)lround(50 + 150 * tg);
            }
            if (zm > 0) {
                if (zo > 0)
                    diverging((zm - zo) / diff_range, right);
                else
                    memcpy(right, C_NO_DATA, 3);
            }
            put(cv, X, Y, left);
            put(cv, pw + GAP + X, Y, right);
            /* the outline: a model pixel's block side that borders a
             * non-model pixel (or the image's edge), one output pixel wide */
            if (zm > 0) {
#define M(xx, yy) ((xx) >= 0 && (yy) >= 0 && (xx) < cam->width && (yy) < cam->height && \
                   model[(size_t)(yy) * (size_t)cam->width + (size_t)(xx)] > 0)
                const int edge = (X % k == 0 && !M(x - 1, y)) || (X % k == k - 1 && !M(x + 1, y)) ||
                                 (Y % k == 0 && !M(x, y - 1)) || (Y % k == k - 1 && !M(x, y + 1));
#undef M
                if (edge) {
                    put(cv, X, Y, C_OUTLINE);
                    put(cv, pw + GAP + X, Y, C_OUTLINE);
                }
            }
        }

    /* keypoints and bones: each finger's chain from the wrist; the truth
     * over the track, smaller, so that both show where they agree */
    const double *sets[2] = {kp, truth};
    const uint8_t *colours[2] = {C_KP, C_TRUTH};
    for (int s = 0; s < 2; s++) {
        if (!sets[s])
            continue;
        double px[HT_NUM_KEYPOINTS][2];
        int ok[HT_NUM_KEYPOINTS];
        for (int j = 0; j < HT_NUM_KEYPOINTS; j++) {
            const double *p = sets[s] + 3 * j;
            ok[j] = p[2] > 1;
            if (ok[j]) {
                px[j][0] = (cam->fx * p[0] / p[2] + cam->cx - v->x0 + .5) * k;
                px[j][1] = (cam->fy * p[1] / p[2] + cam->cy - v->y0 + .5) * k;
            }
        }
        for (int panel = 0; panel < 2; panel++) {
            const int off = panel * (pw + GAP);
            for (int j = 1; j < HT_NUM_KEYPOINTS; j++) {
                const int parent = (j - 1) % 4 == 0 ? HT_KP_WRIST : j - 1;
                if (ok[j] && ok[parent])
                    line(cv, px[parent][0] + off, px[parent][1], px[j][0] + off, px[j][1], off,
                         off + pw, colours[s]);
            }
            for (int j = 0; j < HT_NUM_KEYPOINTS; j++)
                if (ok[j])
                    disc(cv, px[j][0] + off, px[j][1], s ? 1.5 : 3, off, off + pw, colours[s]);
        }
    }
}

/* What every frame's picture needs. */
typedef struct overlay_job {
    const char *cmd, *out;
    seq_dir *seq;
    ht_tracker *t; /* the renderer, with the result's hand shape */
    ht_hand_shape shape;
    const ht_pose *poses; /* frame i's at i - first */
    size_t first;
    uint16_t *obs, *model;
    canvas cv;
    size_t cap; /* pixels cv.px holds */
    int full, zoom, quiet;
    double diff_range;
    int steady;        /* every picture shows steady_view (--video) */
    view steady_view;
    video *vid;        /* --video's file while it is being written */
    const char *video_path;
    int video_failed;  /* the video could not be made: exit 1 */
} overlay_job;

/* Frame i's depth into j->obs, its pose's rendering into j->model and
 * keypoints into kp: 1, 0 when its depth could not be read (skipped
 * after a message), -1 on an error that ends the run (after the
 * message). */
static int load_frame(overlay_job *j, size_t i, double *kp)
{
    char err[2048], path[4200];
    if (seq_read_depth(j->seq, i, j->obs, path, sizeof path, err, sizeof err) != HT_OK) {
        fprintf(stderr, "httrack overlay: frame %zu skipped: %s\n", i, err);
        return 0;
    }
    const ht_pose *pose = &j->poses[i - j->first];
    if (ht_render_depth(j->t, pose, 1, j->model) != HT_OK) {
        cli_error(j->cmd, "frame %zu: %s", i, ht_tracker_last_error(j->t));
        return -1;
    }
    ht_pose_keypoints(&j->shape, pose, kp);
    return 1;
}

/* The video could not be made: the message, once; the PNGs go on. */
static void video_failed(overlay_job *j, const char *why)
{
    cli_error(j->cmd, "cannot make the video %s: %s; the PNGs are written all the same",
              j->video_path, why);
    j->video_failed = 1;
}

/* Frame i's picture (and video frame): 1 when written, 0 when skipped
 * (after a message), -1 on an error that ends the run (after the
 * message). */
static int overlay_frame(overlay_job *j, size_t i)
{
    char err[2048], path[4200];
    const ht_camera *cam = &j->seq->cam;
    double kp[HT_NUM_KEYPOINTS * 3];
    const int r = load_frame(j, i, kp);
    if (r <= 0)
        return r;
    const double *truth = j->seq->gt_kp && i < j->seq->gt_kp_count
                              ? j->seq->gt_kp + i * HT_NUM_KEYPOINTS * 3 : NULL;
    const view v = j->steady ? j->steady_view : choose_view(cam, j->model, kp, j->full, j->zoom);
    const int w = 2 * v.w * v.zoom + GAP, h = v.h * v.zoom;
    if ((size_t)w * (size_t)h > j->cap) {
        uint8_t *p = realloc(j->cv.px, (size_t)w * (size_t)h * 3);
        if (!p) {
            cli_error(j->cmd, "out of memory");
            return -1;
        }
        j->cv.px = p;
        j->cap = (size_t)w * (size_t)h;
    }
    j->cv.w = w;
    j->cv.h = h;
    draw(&j->cv, cam, &v, j->obs, j->model, kp, truth, j->diff_range);
    snprintf(path, sizeof path, "%s/%06zu.png", j->out, i);
    if (io_png_write_rgb8(path, j->cv.px, w, h, err, sizeof err) != HT_OK) {
        cli_error(j->cmd, "%s", err);
        return -1;
    }
    if (j->vid && video_add(j->vid, j->cv.px, err, sizeof err)) {
        video_abort(j->vid);
        j->vid = NULL;
        video_failed(j, err);
    }
    if (!j->quiet)
        printf("%s  %dx%d, frame pixels %d..%d x %d..%d, zoom %d\n", path, w, h, v.x0,
               v.x0 + v.w - 1, v.y0, v.y0 + v.h - 1, v.zoom);
    return 1;
}

int cmd_overlay(int argc, char **argv)
{
    enum { O_FRAMES = 256, O_FULL, O_ZOOM, O_DIFF, O_SHAPE, O_CAMERA, O_DSCALE, O_DFORMAT,
           O_VIDEO, O_FPS };
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'},       {"frames", required_argument, 0, O_FRAMES},
        {"full", no_argument, 0, O_FULL},            {"zoom", required_argument, 0, O_ZOOM},
        {"diff-range", required_argument, 0, O_DIFF}, {"shape", required_argument, 0, O_SHAPE},
        {"camera", required_argument, 0, O_CAMERA},
        {"depth-scale", required_argument, 0, O_DSCALE},
        {"depth-format", required_argument, 0, O_DFORMAT},
        {"video", required_argument, 0, O_VIDEO},    {"fps", required_argument, 0, O_FPS},
        {"quiet", no_argument, 0, 'q'},              {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    const char *cmd = "overlay", *out = NULL, *shape_path = NULL, *video_path = NULL;
    seq_source src = {NULL, 0, -1};
    size_t ra[MAX_RANGES] = {0}, rb[MAX_RANGES] = {0};
    int nr = 1, full = 0, zoom = 0, quiet = 0, c, idx = 0, frames_given = 0;
    double diff_range = 25, fps = 10;
    int fps_given = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qh", longopts, &idx)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case O_FRAMES:
            if (parse_ranges(optarg, ra, rb, &nr))
                return cli_usage_error(cmd, "--frames wants A:B (B > A >= 0), A: or K, or "
                                       "several with commas, not '%s'", optarg);
            frames_given = 1;
            break;
        case O_FULL: full = 1; break;
        case O_ZOOM:
            if (cli_parse_int(optarg, &zoom) || zoom < 1 || zoom > 16)
                return cli_usage_error(cmd, "--zoom wants an integer in 1..16, not '%s'", optarg);
            break;
        case O_DIFF:
            if (cli_parse_double(optarg, &diff_range) || !(diff_range > 0))
                return cli_usage_error(cmd, "--diff-range wants a number of mm > 0, not '%s'",
                                       optarg);
            break;
        case O_SHAPE: shape_path = optarg; break;
        case O_VIDEO: {
            const char *base = strrchr(optarg, '/'), *dot = strrchr(optarg, '.');
            base = base ? base + 1 : optarg;
            if (!dot || dot <= base || !dot[1])
                return cli_usage_error(cmd, "--video wants a file name with an extension that "
                                       "says its format (out.mp4, out.gif), not '%s'", optarg);
            video_path = optarg;
            break;
        }
        case O_FPS:
            if (cli_parse_double(optarg, &fps) || !(fps > 0) || fps > 120)
                return cli_usage_error(cmd, "--fps wants a number of frames a second in (0, "
                                       "120], not '%s'", optarg);
            fps_given = 1;
            break;
        case O_CAMERA: case O_DSCALE: case O_DFORMAT: {
            const int r = seq_source_option(cmd, longopts[idx].name, optarg, &src);
            if (r)
                return r;
            break;
        }
        case 'q': quiet = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_bad_option(cmd, argv);
        }
        idx = 0;
    }
    if (optind + 2 != argc)
        return cli_usage_error(cmd, "want SEQ_DIR and RESULT_DIR");
    if (!out)
        return cli_usage_error(cmd, "give the output folder with -o DIR");
    if (fps_given && !video_path)
        return cli_usage_error(cmd, "--fps is the video's: give --video FILE too");
    if (video_path && video_is_gif(video_path) && fps > 50)
        return cli_usage_error(cmd, "a GIF's frames last whole hundredths of a second, and "
                               "viewers slow down those under 2: --fps at most 50 for a GIF, "
                               "not %g", fps);
    const char *seq_path = argv[optind], *res_path = argv[optind + 1];
    char err[2048], path[4200];
    struct stat st;

    seq_dir seq;
    if (seq_open_source(&seq, seq_path, &src, err, sizeof err))
        return cli_error(cmd, "%s", err);
    int rc = CLI_FAIL;
    ht_pose *poses = NULL;
    size_t npose = 0, first = 0; /* the result's frames: first .. first + npose - 1 */
    overlay_job j;
    memset(&j, 0, sizeof j);
    j.cmd = cmd;
    j.out = out;
    j.seq = &seq;
    j.full = full;
    j.zoom = zoom;
    j.quiet = quiet;
    j.diff_range = diff_range;
    j.video_path = video_path;
    size_t *todo = NULL, ntodo = 0, cap_todo = 0;
    ht_hand_shape_default(&j.shape);
    snprintf(path, sizeof path, "%s/poses.csv", res_path);
    if (seq_read_poses(path, &poses, &npose, &first, err, sizeof err)) {
        cli_error(cmd, "%s", err);
        goto done;
    }
    j.poses = poses;
    j.first = first;
    if (!frames_given) /* all of the result's frames */
        ra[0] = first;
    snprintf(path, sizeof path, "%s/shape.json", res_path);
    if (stat(path, &st) == 0 || shape_path) {
        const char *sp = stat(path, &st) == 0 ? path : shape_path;
        if (cli_read_shape(sp, &j.shape, err, sizeof err) != HT_OK) {
            cli_error(cmd, "%s", err);
            goto done;
        }
    }
    if (ra[0] >= first + npose) {
        cli_error(cmd, "%s has %zu poses (frames %zu to %zu): none for frame %zu", res_path,
                  npose, first, first + npose - (npose > 0), ra[0]);
        goto done;
    }
    if (cli_mkdir_p(out)) {
        cli_error(cmd, "cannot create folder '%s': %s", out, strerror(errno));
        goto done;
    }
    const size_t npix = (size_t)seq.cam.width * seq.cam.height;
    j.obs = malloc(npix * sizeof *j.obs);
    j.model = malloc(npix * sizeof *j.model);
    if (!j.obs || !j.model) {
        cli_error(cmd, "out of memory");
        goto done;
    }
    ht_status s = ht_tracker_create(&seq.cam, &j.shape, NULL, &j.t);
    if (s != HT_OK) {
        cli_error(cmd, "cannot create the renderer: %s", ht_status_string(s));
        goto done;
    }
    size_t written = 0, skipped = 0;
    /* the frames to draw, in the order asked */
    for (int r = 0; r < nr; r++) {
        const size_t end = first + npose, last = rb[r] ? rb[r] : (end > seq.frames ? end
                                                                                 : seq.frames);
        for (size_t i = ra[r]; i < last; i++) {
            if (i < first) {
                const size_t to = first < last ? first : last;
                fprintf(stderr, "httrack overlay: frames %zu to %zu skipped: the result starts "
                        "at frame %zu\n", i, to - 1, first);
                skipped += to - i;
                i = to - 1;
                continue;
            }
            if (i >= end || i >= seq.frames) {
                fprintf(stderr, "httrack overlay: frames %zu to %zu skipped: %s\n", i, last - 1,
                        i >= end ? "the result has no poses for them"
                                 : "the sequence has no depth files for them");
                skipped += last - i;
                break;
            }
            if (ntodo == cap_todo) {
                cap_todo = cap_todo ? 2 * cap_todo : 64;
                size_t *p = realloc(todo, cap_todo * sizeof *todo);
                if (!p) {
                    cli_error(cmd, "out of memory");
                    goto done;
                }
                todo = p;
            }
            todo[ntodo++] = i;
        }
    }
    if (video_path) {
        /* one view for the whole run: the union of the frames' crops,
         * over the frames that can be drawn (the others are dropped
         * here, with their message) */
        size_t kept = 0;
        for (size_t k = 0; k < ntodo; k++) {
            double kp[HT_NUM_KEYPOINTS * 3];
            const int r = load_frame(&j, todo[k], kp);
            if (r < 0)
                goto done;
            if (r == 0) {
                skipped++;
                continue;
            }
            const view v = choose_view(&seq.cam, j.model, kp, full, zoom);
            j.steady_view = kept ? union_view(&j.steady_view, &v, zoom) : v;
            todo[kept++] = todo[k];
        }
        ntodo = kept;
        j.steady = 1;
        if (ntodo) {
            const view *v = &j.steady_view;
            /* its folder, as -o's (a failure is video_open's to report) */
            snprintf(path, sizeof path, "%s", video_path);
            char *slash = strrchr(path, '/');
            if (slash && slash != path) {
                *slash = 0;
                cli_mkdir_p(path);
            }
            if (video_open(&j.vid, video_path, 2 * v->w * v->zoom + GAP, v->h * v->zoom, fps,
                           C_GAP, err, sizeof err))
                video_failed(&j, err);
        }
    }
    for (size_t k = 0; k < ntodo; k++) {
        const int w = overlay_frame(&j, todo[k]);
        if (w < 0)
            goto done;
        written += (size_t)w;
        skipped += (size_t)!w;
    }
    printf("overlay: %zu picture%s in %s", written, written == 1 ? "" : "s", out);
    if (skipped)
        printf(", %zu frame%s skipped", skipped, skipped == 1 ? "" : "s");
    printf("\n");
    if (j.vid) {
        int vw, vh;
        video_size(j.vid, &vw, &vh);
        const size_t n = video_frames(j.vid);
        if (video_finish(j.vid, err, sizeof err))
            video_failed(&j, err);
        else
            printf("video: %s, %zu frame%s of %dx%d at %g fps\n", video_path, n,
                   n == 1 ? "" : "s", vw, vh, fps);
        j.vid = NULL;
    } else if (video_path && !j.video_failed) {
        cli_error(cmd, "no video: no frame was drawn");
        j.video_failed = 1;
    }
    rc = written && !j.video_failed ? CLI_OK : CLI_FAIL;
done:
    video_abort(j.vid);
    free(todo);
    ht_tracker_destroy(j.t);
    free(j.cv.px);
    free(j.obs);
    free(j.model);
    free(poses);
    seq_close(&seq);
    return rc;
}
