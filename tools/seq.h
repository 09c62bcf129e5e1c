/* Sequence folders as the CLI walks them: camera.json, depth/NNNNNN.png,
 * and the optional ground truth poses.csv and keypoints.csv. */
#ifndef HT_CLI_SEQ_H
#define HT_CLI_SEQ_H

#include <stddef.h>
#include <stdint.h>

#include "handtrack.h"

typedef struct seq_dir {
    char root[2048];
    ht_camera cam;
    ht_depth_format fmt; /* how depth/ stores depth (camera.json's depth keys) */
    size_t frames;      /* largest frame number + 1 */
    char **names;       /* depth file names, "000000.png" ... (some may be missing) */
    unsigned char *present; /* 1 where depth/ holds frame i's file */
    int has_masks;      /* SEQ/mask/ exists: mask/NNNNNN.png, where there, is the hand */
    ht_pose *gt_poses;  /* NULL when poses.csv is absent */
    size_t gt_count;
    double *gt_kp;      /* 63 per frame; NULL when keypoints.csv is absent */
    size_t gt_kp_count;
} seq_dir;

/* What the command line says about a sequence's camera and depth, over
 * its camera.json: a preset (camera and depth format, and camera.json not
 * needed), then the depth scale and encoding when given. */
typedef struct seq_source {
    const char *preset;  /* NULL: camera.json's camera and depth keys */
    double scale_mm;     /* <= 0: not given */
    int encoding;        /* < 0: not given, else an ht_depth_encoding */
} seq_source;

/* The frame number of a depth/ (or mask/) file name, "000012.png" or
 * ".npy", as seq_open_source() counts frames; -1 for any other name. */
long seq_frame_number(const char *name);

/* Parses --camera (a preset's name), --depth-scale or --depth-format (opt,
 * without the dashes) into src: 0, or CLI_USAGE after the message, -1 when
 * opt is none of them. */
int seq_source_option(const char *cmd, const char *opt, const char *arg, seq_source *src);

/* Opens a sequence folder: reads camera.json (required unless src names a
 * preset) with its depth keys, lists the numbered .png and .npy files in
 * depth/ (one file a number), checks that the first frame has the
 * camera's size, reads the ground truth when present. src may be NULL.
 * Returns 0, or -1 with err filled. */
int seq_open_source(seq_dir *s, const char *root, const seq_source *src, char *err,
                    size_t err_len);
int seq_open(seq_dir *s, const char *root, char *err, size_t err_len);
/* Frame i in mm (s->cam's size), through the sequence's depth format. */
ht_status seq_read_depth(const seq_dir *s, size_t i, uint16_t *depth_mm, char *path,
                         size_t path_len, char *err, size_t err_len);
/* Frame i's hand mask from mask/NNNNNN.png (camera size, nonzero = hand):
 * HT_OK, HT_ERR_EMPTY when the sequence has no mask for frame i, or the
 * reader's error. */
ht_status seq_read_mask(const seq_dir *s, size_t i, uint8_t *mask, char *path, size_t path_len,
                        char *err, size_t err_len);
void seq_close(seq_dir *s);

/* Full path of frame i's depth file into buf. */
const char *seq_depth_path(const seq_dir *s, size_t i, char *buf, size_t len);

/* Reads a whole poses.csv into a new array (*out, *count); 0 or -1. first
 * NULL: its frames must be 0, 1, 2, ...; else they may start at any frame,
 * which goes to *first (a result of track --frames A:B). */
int seq_read_poses(const char *path, ht_pose **out, size_t *count, size_t *first, char *err,
                   size_t len);
/* Reads a whole keypoints.csv into a new array of 63 doubles per row. */
int seq_read_keypoints(const char *path, double **out, size_t *count, size_t *first,
                       char *err, size_t len);

#endif
