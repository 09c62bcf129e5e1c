/* The result folder of `httrack track`: poses.csv, keypoints.csv and
 * stats.csv, one row a frame, appended as frames are tracked, so the work
 * per frame does not grow with the sequence; run.json, what made them,
 * so that --resume can check it continues the same run.
 *
 * The three files always hold the same frames, as far as a process can
 * see to it: a frame's three rows are appended with one write() each, and
 * when one fails (a full disk) all three are cut back to the frame before.
 * A reader that finds them unequal (after SIGKILL or a power cut between
 * two of the writes) takes the frames that all three hold, and --resume
 * cuts the files back to those. */
#ifndef HT_CLI_RESULTS_H
#define HT_CLI_RESULTS_H

#include <stddef.h>
#include <sys/types.h>

#include "handtrack.h"

/* One stats row per frame. */
typedef struct frame_row {
    ht_status status;
    ht_frame_stats st;
} frame_row;

enum { RES_POSES, RES_KEYPOINTS, RES_STATS, RES_FILES };

typedef struct results {
    char path[RES_FILES][4200];
    int fd[RES_FILES];
    off_t len[RES_FILES];   /* the header and the rows of the frames written */
    size_t first;           /* the frame of the first row (track --frames A:B: A) */
    size_t rows;            /* frames written: first .. first + rows - 1 */
    size_t unsynced;        /* frames since the last fdatasync */
    double synced_at;       /* ht_now_s() of the last fdatasync */
} results;

/* The files of OUT_DIR that a run makes or that go stale with it (eval's,
 * shape.json, run.json), NULL-terminated. */
extern const char *const results_owned[];

/* Before a run: refuses an OUT_DIR that is SEQ_DIR or inside it (the
 * sequence's own poses.csv and keypoints.csv are its ground truth), and
 * one that holds results unless force (they are removed, with a line that
 * lists them) or resume (kept). Removes the temporary files an earlier,
 * killed run left. Creates OUT_DIR. CLI_OK, or CLI_USAGE / CLI_FAIL after
 * the message. *had_results tells whether OUT_DIR held any. */
int results_prepare(const char *cmd, const char *seq_dir, const char *out, int force,
                    int resume, int *had_results);

/* A new run whose first row will be frame `first`: the three files with
 * their headers only. */
int results_create(results *r, const char *out, size_t first, char *err, size_t len);

/* --resume: the frames that all three files hold (r->rows), the files cut
 * back to them and opened for appending; their poses and the stats'
 * status and reinitialized columns read back into poses[] and rows_out[]
 * (capacity entries; more frames than that is an error). Fails when a
 * file is missing or not ours. */
int results_reopen(results *r, const char *out, size_t first, ht_pose *poses,
                   frame_row *rows_out, size_t capacity, char *err, size_t len);

/* OUT_DIR/run.json, what made the results: written (atomically) before
 * frame 0; read back by --resume (malloc'd; NULL, with err, when it is
 * missing or empty). */
int results_write_manifest(const char *out, const char *text, char *err, size_t len);
char *results_read_manifest(const char *out, char *err, size_t len);

/* Appends frame r->first + r->rows (its pose, keypoints and stats); on a failed
 * write, cuts every file back to the frames before, and says which file
 * and why ("No space left on device"). fdatasync()s every 64 frames or
 * 5 s. 0 or -1. */
int results_append(results *r, const ht_pose *pose, const double *kp, const frame_row *row,
                   char *err, size_t len);

/* fdatasync()s the three files; 0 or -1. */
int results_sync(results *r, char *err, size_t len);
void results_close(results *r);

#endif
