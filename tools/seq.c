#define _GNU_SOURCE
#include "seq.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int cmp_names(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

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
    size_t cap = 0;
    struct dirent *de;
    while ((de = readdir(d))) {
        if (!is_png_name(de->d_name))
            continue;
        if (s->frames == cap) {
            cap = cap ? 2 * cap : 128;
            char **nn = realloc(s->names, cap * sizeof *nn);
            if (!nn) {
                closedir(d);
                seq_close(s);
                snprintf(err, err_len, "out of memory");
                return -1;
            }
            s->names = nn;
        }
        s->names[s->frames] = strdup(de->d_name);
        if (!s->names[s->frames]) {
            closedir(d);
            seq_close(s);
            snprintf(err, err_len, "out of memory");
            return -1;
        }
        s->frames++;
    }
    closedir(d);
    if (s->frames == 0) {
        snprintf(err, err_len, "%s has no .png depth frames", path);
        seq_close(s);
        return -1;
    }
    qsort(s->names, s->frames, sizeof *s->names, cmp_names);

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
