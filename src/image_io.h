/* File basics shared by every writer of the io module (atomic replacement),
 * and the depth PNG codec behind the public
 * ht_depth_png_*() calls. */
#ifndef HT_IMAGE_IO_H
#define HT_IMAGE_IO_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "handtrack.h"


/* A file being written under a temporary name in the folder of its final
 * path ("<dir>/.<name>.tmp-XXXXXXXX"), renamed over the final path by
 * io_atomic_commit(). A crash or an error leaves the old file, if any,
 * untouched, and never a half-written file under the final name.
 *
 *     io_atomic f;
 *     if ((s = io_atomic_open(&f, path, err, len)) != HT_OK) return s;
 *     fprintf(f.fp, ...);
 *     return io_atomic_commit(&f, err, len);   // or io_atomic_abort(&f)
 */
typedef struct io_atomic {
    FILE *fp;         /* write here; NULL once committed or aborted */
    char *path;       /* final path (owned copy) */
    char *tmp_path;   /* temporary path (owned) */
} io_atomic;

/* Creates the temporary file (mode 0666 less the umask). HT_ERR_IO naming
 * the path and the reason when the folder is not writable. On failure *f is
 * left so that io_atomic_abort() is a no-op. */
ht_status io_atomic_open(io_atomic *f, const char *path, char *err, size_t err_len);
/* Flushes, syncs and closes the file, then renames it over the final path.
 * On any failure (including an earlier write error on f->fp, seen through
 * ferror) the temporary file is removed and HT_ERR_IO returned. Frees f's
 * memory either way. */
ht_status io_atomic_commit(io_atomic *f, char *err, size_t err_len);
/* Closes and removes the temporary file and frees f's memory; the final path
 * is untouched. Safe after a failed open, after commit, and twice. */
void io_atomic_abort(io_atomic *f);

/* The values of a depth PNG as stored, for depth_format.c: a 16-bit
 * grayscale PNG's samples, or (rgb) an 8-bit RGB PNG's 256 G + B (the NYU
 * hand dataset's packing); out holds width * height values. The size
 * must match the file's (HT_ERR_SIZE). io_png_size() reads the header. */
ht_status io_png_read_values(const char *path, int rgb, uint16_t *out, int width, int height,
                             char *err, size_t err_len);
ht_status io_png_size(const char *path, int rgb, int *width, int *height, char *err,
                      size_t err_len); /* rgb as png_ctx: 0, 1, or 2 for a mask */

/* A hand mask: a grayscale PNG of any bit depth (1 to 16), the camera's
 * size (HT_ERR_SIZE otherwise), into one byte a pixel: 0 where the file
 * has 0 (not the hand), nonzero elsewhere. */
ht_status io_png_read_mask(const char *path, uint8_t *out, int width, int height, char *err,
                           size_t err_len);

/* An 8-bit RGB PNG (3 bytes a pixel, rows top to bottom), written through
 * io_atomic; for pictures such as httrack overlay's. */
ht_status io_png_write_rgb8(const char *path, const uint8_t *rgb, int width, int height,
                            char *err, size_t err_len);

#endif
