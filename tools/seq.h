/* Sequence folders as the CLI walks them: camera.json, depth/NNNNNN.png,
 * and the optional ground truth poses.csv and keypoints.csv. */
#ifndef HT_CLI_SEQ_H
#define HT_CLI_SEQ_H

#include <stddef.h>

#include "handtrack.h"

typedef struct seq_dir {
    char root[2048];
    ht_camera cam;
    size_t frames;      /* largest frame number + 1 */
    char **names;       /* depth file names, "000000.png" ... (some may be missing) */
    ht_pose *gt_poses;  /* NULL when poses.csv is absent */
    size_t gt_count;
    double *gt_kp;      /* 63 per frame; NULL when keypoints.csv is absent */
    size_t gt_kp_count;
} seq_dir;

/* Opens a sequence folder: reads camera.json (required), lists the .png files in depth/,
 * reads the ground truth when present. Returns 0, or -1 with err filled. */
int seq_open(seq_dir *s, const char *root, char *err, size_t err_len);
void seq_close(seq_dir *s);

/* Full path of frame i's depth file into buf. */
const char *seq_depth_path(const seq_dir *s, size_t i, char *buf, size_t len);

/* Reads a whole poses.csv into a new array (*out, *count); 0 or -1. */
int seq_read_poses(const char *path, ht_pose **out, size_t *count, char *err, size_t len);
/* Reads a whole keypoints.csv into a new array of 63 doubles per row. */
int seq_read_keypoints(const char *path, double **out, size_t *count, char *err, size_t len);

#endif
