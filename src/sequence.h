/* Sequences on disk. A sequence is a folder:
 *
 *     camera.json         {"width":320,"height":240,"fx":285,"fy":285,"cx":160,"cy":120}
 *     depth/000000.png    16-bit grayscale PNG, mm, 0 = no data, one per frame,
 *     depth/000001.png    numbered from 0 without gaps (%06zu)
 *     ...
 *     poses.csv           optional ground truth: "frame,palm_tx,...", 26 values a row
 *     keypoints.csv       optional ground truth: "frame,wrist_x,wrist_y,wrist_z,...",
 *                         63 values a row, camera mm
 *
 * The public ht_camera_*_json() and ht_*_csv_*() calls read and write the
 * files; this header adds the path helpers that the CLI and the tracker use. */
#ifndef HT_SEQUENCE_H
#define HT_SEQUENCE_H

#include <stddef.h>

#include "handtrack.h"

#define IO_SEQ_CAMERA "camera.json"
#define IO_SEQ_DEPTH_DIR "depth"
#define IO_SEQ_POSES "poses.csv"
#define IO_SEQ_KEYPOINTS "keypoints.csv"

/* Longest line accepted in poses.csv / keypoints.csv, '\n' included. */
#define IO_CSV_MAX_LINE 8192

/* The lines of poses.csv (keypoints 0: 26 values a row) and keypoints.csv
 * (keypoints 1: 63 values) as ht_poses_csv_write() and
 * ht_keypoints_csv_write() write them, for writers that append a row at a
 * time (httrack track): the header "frame,<names>\n", and a row
 * "<frame>,<values with %.17g>\n". Numbers are formatted in the calling
 * thread's locale ("C" unless the program set another; the library's
 * writers switch to "C"). Each returns the line's length (snprintf's: a
 * buffer of IO_CSV_MAX_LINE always holds it). */
size_t io_csv_header(int keypoints, char *buf, size_t len);
size_t io_csv_row(int keypoints, size_t frame, const double *vals, char *buf, size_t len);

/* "<dir>/<name>" into buf; HT_ERR_SIZE when it does not fit in len bytes. */
ht_status io_path_join(char *buf, size_t len, const char *dir, const char *name,
                       char *err, size_t err_len);
/* "<dir>/depth/000042.png" for frame 42. */
ht_status io_sequence_frame_path(char *buf, size_t len, const char *dir, size_t frame,
                                 char *err, size_t err_len);
/* Creates dir and dir/depth where missing (the parent of dir must exist).
 * HT_ERR_IO when one of them cannot be made or is not a folder. */
ht_status io_sequence_create(const char *dir, char *err, size_t err_len);
/* Number of frames: depth/000000.png, 000001.png, ... up to the first that
 * does not exist. HT_ERR_IO when dir/depth is not a readable folder. */
/* A small JSON object file (camera.json and its like, at most 1 MiB) parsed
 * whole: *out receives the root object (cJSON_Delete() it). HT_ERR_IO and
 * HT_ERR_FORMAT name the file, and the line and column of a syntax error;
 * `what` says what the file should be, for the messages. */
typedef struct cJSON cJSON;
ht_status io_json_load(const char *path, const char *what, cJSON **out, char *err,
                       size_t err_len);

ht_status io_sequence_count_frames(const char *dir, size_t *count, char *err,
                                   size_t err_len);

#endif
