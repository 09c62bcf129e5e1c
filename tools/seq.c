#define _GNU_SOURCE
#include "seq.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int is_png_name(const char *n)
{
    size_t l = strlen(n);
    return l > 4 && n[0] != '.' && !strcmp(n + l - 4, ".png");
}

int seq_read_poses(const char *path, ht_pose **out, size_t *count, char *err, size_t len)
{
    size_t n = 0;
    *out = NULL;
    *count = 0;
    if (ht_poses_csv_read(path, NULL, 0, &n, err, len) != HT_OK)
        return -1;
    ht_pose *p = malloc((n ? n : 1) * sizeof *p);
    if (!p) {
        snprintf(err, len, "out of memory");
        return -1;
    }
    if (ht_poses_csv_read(path, p, n, &n, err, len) != HT_OK) {
        free(p);
        return -1;
    }
    *out = p;
    *count = n;
    return 0;
}

int seq_read_keypoints(const char *path, double **out, size_t *count, char *err, size_t len)
{
    size_t n = 0;
    *out = NULL;
    *count = 0;
    if (ht_keypoints_csv_read(path, NULL, 0, &n, err, len) != HT_OK)
        return -1;
    double *k = malloc((n ? n : 1) * HT_NUM_KEYPOINTS * 3 * sizeof *k);
    if (!k) {
        snprintf(err, len, "out of memory");
        return -1;
    }
    if (ht_keypoints_csv_read(path, k, n, &n, err, len) != HT_OK) {
        free(k);
        return -1;
    }
    *out = k;
    *count = n;
    return 0;
}

int seq_open(seq_dir *s, const char *root, char *err, size_t err_len)
{
    char path[4200];
    struct stat st;
    memset(s, 0, sizeof *s);
    if (strlen(root) >= sizeof s->root) {
        snprintf(err, err_len, "path too long: %s", root);
        return -1;
    }
    snprintf(s->root, sizeof s->root, "%s", root);
    snprintf(path, sizeof path, "%s/camera.json", root);
    if (ht_camera_read_json(path, &s->cam, err, err_len) != HT_OK)
        return -1;

    snprintf(path, sizeof path, "%s/depth", root);
    DIR *d = opendir(path);
    if (!d) {
        snprintf(err, err_len, "cannot open %s: %s", path, strerror(errno));
        return -1;
    }
    /* Frames are numbered by their file names, 000000.png on: the count is
     * the largest number + 1, so a missing file in the middle is a missing
     * frame (reported when it is read), not a shift of the ones after it. */
    long last = -1;
    struct dirent *de;
    while ((de = readdir(d))) {
        char *end;
        if (!is_png_name(de->d_name))
            continue;
        long k = strtol(de->d_name, &end, 10);
        if (end == de->d_name || strcmp(end, ".png") != 0 || k < 0 || k > 9999999)
            continue;
        if (k > last)
            last = k;
    }
    closedir(d);
    if (last < 0) {
        snprintf(err, err_len, "%s has no numbered .png depth frames (000000.png, ...)", path);
        seq_close(s);
        return -1;
    }
    s->frames = (size_t)last + 1;
    s->names = calloc(s->frames, sizeof *s->names);
    if (!s->names) {
        snprintf(err, err_len, "out of memory");
        s->frames = 0;
        return -1;
    }
    for (size_t i = 0; i < s->frames; i++) {
        char name[32];
        snprintf(name, sizeof name, "%06zu.png", i);
        if (!(s->names[i] = strdup(name))) {
            seq_close(s);
            snprintf(err, err_len, "out of memory");
            return -1;
        }
    }

    snprintf(path, sizeof path, "%s/poses.csv", root);
    if (stat(path, &st) == 0 &&
        seq_read_poses(path, &s->gt_poses, &s->gt_count, err, err_len) != 0) {
        seq_close(s);
        return -1;
    }
    snprintf(path, sizeof path, "%s/keypoints.csv", root);
    if (stat(path, &st) == 0 &&
        seq_read_keypoints(path, &s->gt_kp, &s->gt_kp_count, err, err_len) != 0) {
        seq_close(s);
        return -1;
    }
    return 0;
}

void seq_close(seq_dir *s)
{
    for (size_t i = 0; i < s->frames; i++)
        free(s->names[i]);
    free(s->names);
    free(s->gt_poses);
    free(s->gt_kp);
    memset(s, 0, sizeof *s);
}

const char *seq_depth_path(const seq_dir *s, size_t i, char *buf, size_t len)
{
    snprintf(buf, len, "%s/depth/%s", s->root, s->names[i]);
    return buf;
}
