#define _GNU_SOURCE
#include "seq.h"

#include "cli.h"
#include "image_io.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* A frame file's extension: ".png" or ".npy", else NULL. */
static const char *frame_ext(const char *n)
{
    size_t l = strlen(n);
    if (l <= 4 || n[0] == '.')
        return NULL;
    if (!strcmp(n + l - 4, ".png"))
        return ".png";
    if (!strcmp(n + l - 4, ".npy"))
        return ".npy";
    return NULL;
}

long seq_frame_number(const char *name)
{
    char *end;
    const char *ext = frame_ext(name);
    if (!ext)
        return -1;
    const long k = strtol(name, &end, 10);
    return end == name || strcmp(end, ext) != 0 || k < 0 || k > 9999999 ? -1 : k;
}

/* first NULL: the frames must start at 0; else at *first (any). */
static ht_status read_poses(const char *path, ht_pose *p, size_t cap, size_t *n, size_t *first,
                            char *err, size_t len)
{
    return first ? ht_poses_csv_read_frames(path, p, cap, n, first, err, len)
                 : ht_poses_csv_read(path, p, cap, n, err, len);
}

static ht_status read_keypoints(const char *path, double *k, size_t cap, size_t *n,
                                size_t *first, char *err, size_t len)
{
    return first ? ht_keypoints_csv_read_frames(path, k, cap, n, first, err, len)
                 : ht_keypoints_csv_read(path, k, cap, n, err, len);
}

int seq_read_poses(const char *path, ht_pose **out, size_t *count, size_t *first, char *err,
                   size_t len)
{
    size_t n = 0;
    *out = NULL;
    *count = 0;
    if (read_poses(path, NULL, 0, &n, first, err, len) != HT_OK)
        return -1;
    ht_pose *p = malloc((n ? n : 1) * sizeof *p);
    if (!p) {
        snprintf(err, len, "out of memory");
        return -1;
    }
    if (read_poses(path, p, n, &n, first, err, len) != HT_OK) {
        free(p);
        return -1;
    }
    *out = p;
    *count = n;
    return 0;
}

int seq_read_keypoints(const char *path, double **out, size_t *count, size_t *first,
                       char *err, size_t len)
{
    size_t n = 0;
    *out = NULL;
    *count = 0;
    if (read_keypoints(path, NULL, 0, &n, first, err, len) != HT_OK)
        return -1;
    double *k = malloc((n ? n : 1) * HT_NUM_KEYPOINTS * 3 * sizeof *k);
    if (!k) {
        snprintf(err, len, "out of memory");
        return -1;
    }
    if (read_keypoints(path, k, n, &n, first, err, len) != HT_OK) {
        free(k);
        return -1;
    }
    *out = k;
    *count = n;
    return 0;
}

int seq_source_option(const char *cmd, const char *opt, const char *arg, seq_source *src)
{
    if (!strcmp(opt, "camera")) {
        if (ht_camera_preset(arg, NULL, NULL, NULL, 0) != HT_OK)
            return cli_usage_error(cmd, "unknown --camera '%s' (kinect1, sr300, sr305, qvga, "
                                   "paper)", arg);
        src->preset = arg;
        return 0;
    }
    if (!strcmp(opt, "depth-scale")) {
        ht_depth_format f;
        ht_depth_format_default(&f);
        double v = 0;
        if (cli_parse_double(arg, &v) ||
            !((f.scale_mm = v), ht_depth_format_check(&f, NULL, 0) == HT_OK))
            return cli_usage_error(cmd, "--depth-scale wants mm per stored unit in 1e-6..1e6 "
                                   "(1 for mm, 0.125 for RealSense raw), not '%s'", arg);
        src->scale_mm = v;
        return 0;
    }
    if (!strcmp(opt, "depth-format")) {
        ht_depth_encoding e;
        if (ht_depth_encoding_from_name(arg, &e) != HT_OK)
            return cli_usage_error(cmd, "--depth-format is gray16 or nyu_rgb, not '%s'", arg);
        src->encoding = (int)e;
        return 0;
    }
    return -1;
}

int seq_open_source(seq_dir *s, const char *root, const seq_source *src, char *err,
                    size_t err_len)
{
    char path[4200];
    struct stat st;
    memset(s, 0, sizeof *s);
    if (strlen(root) >= sizeof s->root) {
        snprintf(err, err_len, "path too long: %s", root);
        return -1;
    }
    snprintf(s->root, sizeof s->root, "%s", root);
    ht_depth_format_default(&s->fmt);
    snprintf(path, sizeof path, "%s/camera.json", root);
    if (src && src->preset) {
        if (ht_camera_preset(src->preset, &s->cam, &s->fmt, err, err_len) != HT_OK)
            return -1;
    } else if (ht_camera_read_json(path, &s->cam, err, err_len) != HT_OK ||
               ht_depth_format_read_json(path, &s->fmt, err, err_len) != HT_OK) {
        return -1;
    }
    if (src && src->scale_mm > 0)
        s->fmt.scale_mm = src->scale_mm;
    if (src && src->encoding >= 0)
        s->fmt.encoding = (ht_depth_encoding)src->encoding;
    if (ht_depth_format_check(&s->fmt, err, err_len) != HT_OK)
        return -1;

    snprintf(path, sizeof path, "%s/depth", root);
    DIR *d = opendir(path);
    if (!d) {
        snprintf(err, err_len, "cannot open %s: %s", path, strerror(errno));
        return -1;
    }
    /* Frames are numbered by their file names, 000000.png (or .npy) on: the
     * count is the largest number + 1, so a missing file in the middle is a
     * missing frame (reported when it is read), not a shift of the ones
     * after it. */
    long last = -1;
    struct dirent *de;
    while ((de = readdir(d))) {
        const long k = seq_frame_number(de->d_name);
        if (k > last)
            last = k;
    }
    closedir(d);
    if (last < 0) {
        snprintf(err, err_len, "%s has no numbered depth frames (000000.png or .npy, ...)",
                 path);
        seq_close(s);
        return -1;
    }
    s->frames = (size_t)last + 1;
    s->names = calloc(s->frames, sizeof *s->names);
    s->present = calloc(s->frames, 1);
    if (!s->names || !s->present) {
        snprintf(err, err_len, "out of memory");
        s->frames = 0;
        seq_close(s);
        return -1;
    }
    size_t first = s->frames;
    for (size_t i = 0; i < s->frames; i++) {
        char png[32], npy[32], p2[4300];
        snprintf(png, sizeof png, "%06zu.png", i);
        snprintf(npy, sizeof npy, "%06zu.npy", i);
        snprintf(p2, sizeof p2, "%s/depth/%s", root, npy);
        const int has_npy = stat(p2, &st) == 0;
        snprintf(p2, sizeof p2, "%s/depth/%s", root, png);
        const int has_png = stat(p2, &st) == 0;
        if (has_png && has_npy) {
            snprintf(err, err_len, "%s/depth holds both %s and %s: one file a frame, please",
                     root, png, npy);
            seq_close(s);
            return -1;
        }
        if ((has_png || has_npy) && first == s->frames)
            first = i;
        s->present[i] = (unsigned char)(has_png || has_npy);
        /* a missing frame keeps the .png name, for the message */
        if (!(s->names[i] = strdup(has_npy ? npy : png))) {
            seq_close(s);
            snprintf(err, err_len, "out of memory");
            return -1;
        }
    }
    /* a camera that does not fit the frames is one error, before frame 0 */
    if (first < s->frames) {
        int w = 0, h = 0;
        seq_depth_path(s, first, path, sizeof path);
        if (ht_depth_size(path, &s->fmt, &w, &h, err, err_len) == HT_OK &&
            (w != s->cam.width || h != s->cam.height)) {
            snprintf(err, err_len, "%s is %dx%d, the camera says %dx%d%s", path, w, h,
                     s->cam.width, s->cam.height,
                     src && src->preset ? " (the --camera preset's size)" : "");
            seq_close(s);
            return -1;
        }
    }

    /* hand masks: the first one's size is checked here, before frame 0 */
    snprintf(path, sizeof path, "%s/mask", root);
    s->has_masks = stat(path, &st) == 0 && S_ISDIR(st.st_mode);
    for (size_t i = 0; s->has_masks && i < s->frames; i++) {
        int w = 0, h = 0;
        snprintf(path, sizeof path, "%s/mask/%06zu.png", root, i);
        if (stat(path, &st) != 0)
            continue;
        if (io_png_size(path, 2, &w, &h, err, err_len) != HT_OK ||
            w != s->cam.width || h != s->cam.height) {
            if (w > 0)
                snprintf(err, err_len, "%s: mask is %dx%d, the camera says %dx%d", path, w, h,
                         s->cam.width, s->cam.height);
            seq_close(s);
            return -1;
        }
        break;
    }

    snprintf(path, sizeof path, "%s/poses.csv", root);
    if (stat(path, &st) == 0 &&
        seq_read_poses(path, &s->gt_poses, &s->gt_count, NULL, err, err_len) != 0) {
        seq_close(s);
        return -1;
    }
    snprintf(path, sizeof path, "%s/keypoints.csv", root);
    if (stat(path, &st) == 0 &&
        seq_read_keypoints(path, &s->gt_kp, &s->gt_kp_count, NULL, err, err_len) != 0) {
        seq_close(s);
        return -1;
    }
    return 0;
}

int seq_open(seq_dir *s, const char *root, char *err, size_t err_len)
{
    return seq_open_source(s, root, NULL, err, err_len);
}

ht_status seq_read_depth(const seq_dir *s, size_t i, uint16_t *depth_mm, char *path,
                         size_t path_len, char *err, size_t err_len)
{
    seq_depth_path(s, i, path, path_len);
    return ht_depth_read(path, &s->fmt, depth_mm, s->cam.width, s->cam.height, err, err_len);
}

ht_status seq_read_mask(const seq_dir *s, size_t i, uint8_t *mask, char *path, size_t path_len,
                        char *err, size_t err_len)
{
    struct stat st;
    snprintf(path, path_len, "%s/mask/%06zu.png", s->root, i);
    if (!s->has_masks || stat(path, &st) != 0)
        return HT_ERR_EMPTY;
    return io_png_read_mask(path, mask, s->cam.width, s->cam.height, err, err_len);
}

void seq_close(seq_dir *s)
{
    for (size_t i = 0; i < s->frames; i++)
        free(s->names[i]);
    free(s->names);
    free(s->present);
    free(s->gt_poses);
    free(s->gt_kp);
    memset(s, 0, sizeof *s);
}

const char *seq_depth_path(const seq_dir *s, size_t i, char *buf, size_t len)
{
    snprintf(buf, len, "%s/depth/%s", s->root, s->names[i]);
    return buf;
}
