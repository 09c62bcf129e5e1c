/* Depth images: 16-bit grayscale PNG in millimetres through libpng (and the
 * 8-bit RGB PNGs of the NYU hand dataset, depth packed as 256 G + B), and
 * the atomic file writer that every writer of the io module goes through.
 *
 * libpng reports errors by calling an error function that must not return.
 * Ours stores the message in the per-call png_ctx and longjmps back to the
 * trap_*() function that armed the jump buffer; each trap function arms it
 * first and has no locals that change afterwards, so nothing is clobbered.
 * Nothing is printed: the warning function drops warnings. */
#include "image_io.h"

#include <errno.h>
#include <fcntl.h>
#include <png.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "util.h"

/* ------------------------------------------------------------------------ */
/* errno text and atomic writes                                             */
/* ------------------------------------------------------------------------ */

static uint64_t mix64(uint64_t x)
{
    /* splitmix64 finalizer: spreads pid, time and address over the name */
    x += 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}

static void atomic_free(io_atomic *f)
{
    free(f->path);
    free(f->tmp_path);
    f->path = NULL;
    f->tmp_path = NULL;
}

ht_status io_atomic_open(io_atomic *f, const char *path, char *err, size_t err_len)
{
    char eb[128];
    if (!f)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "atomic file handle is NULL");
    f->fp = NULL;
    f->path = NULL;
    f->tmp_path = NULL;
    if (!path || !*path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "output path is NULL or empty");

    const char *slash = strrchr(path, '/');
    size_t dir_len = slash ? (size_t)(slash - path) + 1 : 0;
    const char *base = path + dir_len;
    if (!*base)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "output path '%s' ends with '/', expected a file name", path);
    /* Keep the temporary name within NAME_MAX even for a long final name. */
    size_t base_len = strlen(base);
    if (base_len > 200)
        base_len = 200;

    size_t path_len = strlen(path);
    size_t tmp_cap = dir_len + 1 + base_len + 5 + 16 + 1;
    f->path = malloc(path_len + 1);
    f->tmp_path = malloc(tmp_cap);
    if (!f->path || !f->tmp_path) {
        atomic_free(f);
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory writing %s", path);
    }
    memcpy(f->path, path, path_len + 1);

    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    uint64_t seed = ((uint64_t)getpid() << 32) ^ (uint64_t)ts.tv_nsec ^
                    ((uint64_t)ts.tv_sec << 30) ^ (uint64_t)(uintptr_t)f;
    for (unsigned attempt = 0; attempt < 64; attempt++) {
        uint64_t r = mix64(seed + attempt);
        snprintf(f->tmp_path, tmp_cap, "%.*s.%.*s.tmp-%016llx", (int)dir_len, path,
                 (int)base_len, base, (unsigned long long)r);
        int fd = open(f->tmp_path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (fd >= 0) {
            f->fp = fdopen(fd, "wb");
            if (f->fp)
                return HT_OK;
            int e = errno;
            close(fd);
            unlink(f->tmp_path);
            atomic_free(f);
            return ht_fail(err, err_len, HT_ERR_IO, "cannot write %s: %s", path,
                           ht_strerror(e, eb, sizeof eb));
        }
        if (errno != EEXIST) {
            int e = errno;
            atomic_free(f);
            return ht_fail(err, err_len, HT_ERR_IO, "cannot write %s: %s", path,
                           ht_strerror(e, eb, sizeof eb));
        }
    }
    atomic_free(f);
    return ht_fail(err, err_len, HT_ERR_IO,
                   "cannot write %s: no free temporary name in its folder", path);
}

ht_status io_atomic_commit(io_atomic *f, char *err, size_t err_len)
{
    char eb[128];
    if (!f || !f->fp) {
        io_atomic_abort(f);
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "no file open for writing");
    }
    int e = 0;
    errno = 0;
    if (fflush(f->fp) != 0)
        e = errno ? errno : EIO;
    else if (ferror(f->fp))
        e = EIO;
    else if (fsync(fileno(f->fp)) != 0)
        e = errno;
    if (fclose(f->fp) != 0 && e == 0)
        e = errno ? errno : EIO;
    f->fp = NULL;
    if (e == 0 && rename(f->tmp_path, f->path) != 0)
        e = errno;
    if (e != 0) {
        unlink(f->tmp_path);
        ht_fail(err, err_len, HT_ERR_IO, "cannot write %s: %s", f->path,
                ht_strerror(e, eb, sizeof eb));
        atomic_free(f);
        return HT_ERR_IO;
    }
    atomic_free(f);
    return HT_OK;
}

void io_atomic_abort(io_atomic *f)
{
    if (!f)
        return;
    if (f->fp) {
        fclose(f->fp);
        f->fp = NULL;
        if (f->tmp_path)
            unlink(f->tmp_path);
    }
    atomic_free(f);
}

/* ------------------------------------------------------------------------ */
/* libpng plumbing                                                          */
/* ------------------------------------------------------------------------ */

typedef struct png_ctx {
    FILE *fp;
    png_structp png;
    png_infop info;
    png_bytep *rows;
    png_uint_32 width, height;
    int bit_depth, color_type, interlace;
    int rgb;        /* what is read: 0 16-bit gray, 1 8-bit RGB (NYU packing),
                     * 2 a mask (gray of any bit depth, read as 8 bits) */
    int io_errno;   /* errno of a failed read or write, 0 if none */
    int no_memory;  /* a libpng struct could not be allocated */
    jmp_buf jmp;
    char msg[200];  /* libpng's error message */
} png_ctx;

static void png_on_error(png_structp png, png_const_charp msg)
{
    png_ctx *c = png_get_error_ptr(png);
    snprintf(c->msg, sizeof c->msg, "%s", msg ? msg : "libpng error");
    longjmp(c->jmp, 1);
}

static void png_on_warning(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

static void png_on_read(png_structp png, png_bytep data, size_t n)
{
    png_ctx *c = png_get_io_ptr(png);
    errno = 0;
    if (fread(data, 1, n, c->fp) == n)
        return;
    if (ferror(c->fp)) {
        c->io_errno = errno ? errno : EIO;
        png_error(png, "read error");
    }
    png_error(png, "the file ends early (truncated)");
}

static void png_on_write(png_structp png, png_bytep data, size_t n)
{
    png_ctx *c = png_get_io_ptr(png);
    errno = 0;
    if (fwrite(data, 1, n, c->fp) != n) {
        c->io_errno = errno ? errno : EIO;
        png_error(png, "write error");
    }
}

static void png_on_flush(png_structp png)
{
    png_ctx *c = png_get_io_ptr(png);
    errno = 0;
    if (fflush(c->fp) != 0) {
        c->io_errno = errno ? errno : EIO;
        png_error(png, "write error");
    }
}

static int host_is_little_endian(void)
{
    const uint16_t one = 1;
    unsigned char b;
    memcpy(&b, &one, 1);
    return b == 1;
}

static const char *color_type_name(int ct)
{
    switch (ct) {
    case PNG_COLOR_TYPE_GRAY:
        return "grayscale";
    case PNG_COLOR_TYPE_GRAY_ALPHA:
        return "grayscale+alpha";
    case PNG_COLOR_TYPE_RGB:
        return "RGB";
    case PNG_COLOR_TYPE_RGBA:
        return "RGBA";
    case PNG_COLOR_TYPE_PALETTE:
        return "palette";
    default:
        return "unknown color type";
    }
}

/* libpng calls under the error trap; each returns 0 on success, 1 when
 * libpng failed (c->msg, c->io_errno, c->no_memory say why). */
static int trap_read_info(png_ctx *c)
{
    if (setjmp(c->jmp))
        return 1;
    c->png = png_create_read_struct(PNG_LIBPNG_VER_STRING, c, png_on_error,
                                    png_on_warning);
    if (!c->png) {
        c->no_memory = 1;
        return 1;
    }
    c->info = png_create_info_struct(c->png);
    if (!c->info) {
        c->no_memory = 1;
        return 1;
    }
    png_set_read_fn(c->png, c, png_on_read);
    /* Let every well-formed size through to our own HT_MAX_IMAGE_SIDE check,
     * which reports HT_ERR_SIZE; rows are only allocated after it. */
    png_set_user_limits(c->png, PNG_UINT_31_MAX, PNG_UINT_31_MAX);
    png_set_sig_bytes(c->png, 8);
    png_read_info(c->png, c->info);
    png_get_IHDR(c->png, c->info, &c->width, &c->height, &c->bit_depth, &c->color_type,
                 &c->interlace, NULL, NULL);
    return 0;
}

static int trap_read_image(png_ctx *c)
{
    if (setjmp(c->jmp))
        return 1;
    if (!c->rgb && host_is_little_endian())
        png_set_swap(c->png);
    if (c->rgb == 2 && c->bit_depth < 8)
        png_set_expand_gray_1_2_4_to_8(c->png);
    png_set_interlace_handling(c->png);
    png_read_update_info(c->png, c->info);
    if (png_get_rowbytes(c->png, c->info) !=
        (size_t)c->width * (c->rgb == 1 ? 3 : c->rgb == 2 && c->bit_depth < 16 ? 1 : 2))
        png_error(c->png, "unexpected row size");
    png_read_image(c->png, c->rows);
    /* Reads up to IEND, so a file cut after its pixel data is caught too. */
    png_read_end(c->png, NULL);
    return 0;
}

/* Writes a PNG of width x height pixels from px: 16-bit grayscale
 * (uint16_t values) or, with rgb, 8-bit RGB (3 bytes a pixel). */
static int trap_write(png_ctx *c, const void *px, int rgb, int width, int height)
{
    if (setjmp(c->jmp))
        return 1;
    c->png = png_create_write_struct(PNG_LIBPNG_VER_STRING, c, png_on_error,
                                     png_on_warning);
    if (!c->png) {
        c->no_memory = 1;
        return 1;
    }
    c->info = png_create_info_struct(c->png);
    if (!c->info) {
        c->no_memory = 1;
        return 1;
    }
    png_set_write_fn(c->png, c, png_on_write, png_on_flush);
    png_set_IHDR(c->png, c->info, (png_uint_32)width, (png_uint_32)height, rgb ? 8 : 16,
                 rgb ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(c->png, c->info);
    /* PNG stores 16-bit samples big-endian; libpng swaps its copy of each
     * row, never the caller's buffer. */
    if (!rgb && host_is_little_endian())
        png_set_swap(c->png);
    const size_t row_bytes = (size_t)width * (rgb ? 3 : 2);
    for (int y = 0; y < height; y++)
        png_write_row(c->png, (png_const_bytep)px + (size_t)y * row_bytes);
    png_write_end(c->png, NULL);
    return 0;
}

static void read_close(png_ctx *c)
{
    if (c->png)
        png_destroy_read_struct(&c->png, c->info ? &c->info : NULL, NULL);
    free(c->rows);
    c->rows = NULL;
    if (c->fp)
        fclose(c->fp);
    c->fp = NULL;
}

/* Status and message for a failed trap_read_*(). */
static ht_status read_failure(const png_ctx *c, const char *path, char *err,
                              size_t err_len)
{
    char eb[128];
    if (c->no_memory || strcmp(c->msg, "Out of memory") == 0)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory reading %s", path);
    if (c->io_errno)
        return ht_fail(err, err_len, HT_ERR_IO, "cannot read %s: %s", path,
                       ht_strerror(c->io_errno, eb, sizeof eb));
    return ht_fail(err, err_len, HT_ERR_FORMAT, "%s: broken PNG: %s", path, c->msg);
}

/* Opens path and reads the PNG header into c; checks that it is a 16-bit
 * grayscale image (rgb: an 8-bit RGB one) within HT_MAX_IMAGE_SIDE. The
 * caller calls read_close() whatever this returns. */
static ht_status read_open(png_ctx *c, const char *path, int rgb, char *err, size_t err_len)
{
    char eb[128];
    unsigned char sig[8];
    memset(c, 0, sizeof *c);
    c->rgb = rgb;
    const char *want = rgb == 1   ? "8-bit RGB PNG (NYU packing)"
                       : rgb == 2 ? "grayscale mask PNG (0: not the hand)"
                                  : "16-bit grayscale PNG";
    c->fp = fopen(path, "rb");
    if (!c->fp)
        return ht_fail(err, err_len, HT_ERR_IO, "cannot open %s: %s", path,
                       ht_strerror(errno, eb, sizeof eb));
    errno = 0;
    size_t n = fread(sig, 1, sizeof sig, c->fp);
    if (n < sizeof sig && ferror(c->fp))
        return ht_fail(err, err_len, HT_ERR_IO, "cannot read %s: %s", path,
                       ht_strerror(errno ? errno : EIO, eb, sizeof eb));
    if (n == 0)
        return ht_fail(err, err_len, HT_ERR_FORMAT, "%s: the file is empty, expected a %s",
                       path, want);
    if (n < sizeof sig || png_sig_cmp(sig, 0, sizeof sig) != 0)
        return ht_fail(err, err_len, HT_ERR_FORMAT,
                       "%s: not a PNG file (bad signature), expected a %s", path, want);
    if (trap_read_info(c))
        return read_failure(c, path, err, err_len);
    if (rgb == 2 && c->color_type != PNG_COLOR_TYPE_GRAY)
        return ht_fail(err, err_len, HT_ERR_FORMAT, "%s: is %d-bit %s, expected a %s", path,
                       c->bit_depth, color_type_name(c->color_type), want);
    if (rgb == 1 && (c->color_type != PNG_COLOR_TYPE_RGB || c->bit_depth != 8))
        return ht_fail(err, err_len, HT_ERR_FORMAT, "%s: is %d-bit %s, expected 8-bit RGB",
                       path, c->bit_depth, color_type_name(c->color_type));
    if (rgb == 0 && (c->color_type != PNG_COLOR_TYPE_GRAY || c->bit_depth != 16))
        return ht_fail(err, err_len, HT_ERR_FORMAT,
                       "%s: is %d-bit %s, expected 16-bit grayscale%s", path, c->bit_depth,
                       color_type_name(c->color_type),
                       c->color_type == PNG_COLOR_TYPE_RGB && c->bit_depth == 8
                           ? " (for depth packed in RGB as the NYU hand dataset does, "
                             "say \"depth_format\": \"nyu_rgb\" in camera.json or "
                             "--depth-format nyu_rgb)"
                           : "");
    if (c->width > HT_MAX_IMAGE_SIDE || c->height > HT_MAX_IMAGE_SIDE)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "%s: depth image is %lux%lu, over the limit of %d pixels a side",
                       path, (unsigned long)c->width, (unsigned long)c->height,
                       HT_MAX_IMAGE_SIDE);
    return HT_OK;
}

/* ------------------------------------------------------------------------ */
/* Public calls                                                             */
/* ------------------------------------------------------------------------ */

ht_status ht_depth_png_size(const char *path, int *width, int *height, char *err,
                            size_t err_len)
{
    if (width)
        *width = 0;
    if (height)
        *height = 0;
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "depth PNG path is NULL");
    if (!width || !height)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "width or height output pointer is NULL");
    png_ctx c;
    ht_status s = read_open(&c, path, 0, err, err_len);
    if (s == HT_OK) {
        *width = (int)c.width;
        *height = (int)c.height;
    }
    read_close(&c);
    return s;
}

/* Reads the PNG at path into out (width * height values): 16-bit gray as
 * it is, or (rgb) 8-bit RGB unpacked as 256 G + B. */
static ht_status png_read_values(const char *path, int rgb, uint16_t *out, int width,
                                 int height, char *err, size_t err_len)
{
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "depth PNG path is NULL");
    if (!out)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "depth buffer is NULL");
    if (width <= 0 || height <= 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "requested depth image size %dx%d is not positive", width, height);
    if (width > HT_MAX_IMAGE_SIDE || height > HT_MAX_IMAGE_SIDE)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "requested depth image size %dx%d is over the limit of %d pixels "
                       "a side",
                       width, height, HT_MAX_IMAGE_SIDE);

    png_ctx c;
    uint8_t *rgb_px = NULL;
    ht_status s = read_open(&c, path, rgb, err, err_len);
    if (s != HT_OK)
        goto done;
    if (c.width != (png_uint_32)width || c.height != (png_uint_32)height) {
        s = ht_fail(err, err_len, HT_ERR_SIZE, "%s: depth image is %lux%lu, caller expects %dx%d",
                    path, (unsigned long)c.width, (unsigned long)c.height, width, height);
        goto done;
    }
    c.rows = malloc((size_t)height * sizeof *c.rows);
    if (rgb)
        rgb_px = malloc((size_t)width * (size_t)height * 3);
    if (!c.rows || (rgb && !rgb_px)) {
        s = ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory reading %s", path);
        goto done;
    }
    for (int y = 0; y < height; y++)
        c.rows[y] = rgb ? rgb_px + (size_t)y * (size_t)width * 3
                        : (png_bytep)(out + (size_t)y * (size_t)width);
    if (trap_read_image(&c)) {
        s = read_failure(&c, path, err, err_len);
        goto done;
    }
    if (rgb) /* the NYU hand dataset: top 8 bits in green, low 8 in blue */
        for (size_t i = 0; i < (size_t)width * (size_t)height; i++)
            out[i] = (uint16_t)((rgb_px[3 * i + 1] << 8) | rgb_px[3 * i + 2]);
done:
    free(rgb_px);
    read_close(&c);
    return s;
}

ht_status ht_depth_png_read(const char *path, uint16_t *depth_mm, int width, int height,
                            char *err, size_t err_len)
{
    return png_read_values(path, 0, depth_mm, width, height, err, err_len);
}

ht_status io_png_read_values(const char *path, int rgb, uint16_t *out, int width, int height,
                             char *err, size_t err_len)
{
    return png_read_values(path, rgb, out, width, height, err, err_len);
}

ht_status io_png_read_mask(const char *path, uint8_t *out, int width, int height, char *err,
                           size_t err_len)
{
    png_ctx c;
    uint8_t *px16 = NULL;
    ht_status s = read_open(&c, path, 2, err, err_len);
    if (s != HT_OK)
        goto done;
    if (c.width != (png_uint_32)width || c.height != (png_uint_32)height) {
        s = ht_fail(err, err_len, HT_ERR_SIZE, "%s: mask is %lux%lu, the camera says %dx%d",
                    path, (unsigned long)c.width, (unsigned long)c.height, width, height);
        goto done;
    }
    const int wide = c.bit_depth == 16; /* two bytes a pixel, either nonzero */
    c.rows = malloc((size_t)height * sizeof *c.rows);
    if (wide)
        px16 = malloc((size_t)width * (size_t)height * 2);
    if (!c.rows || (wide && !px16)) {
        s = ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory reading %s", path);
        goto done;
    }
    for (int y = 0; y < height; y++)
        c.rows[y] = wide ? px16 + (size_t)y * (size_t)width * 2 : out + (size_t)y * (size_t)width;
    if (trap_read_image(&c)) {
        s = read_failure(&c, path, err, err_len);
        goto done;
    }
    if (wide)
        for (size_t i = 0; i < (size_t)width * (size_t)height; i++)
            out[i] = (px16[2 * i] | px16[2 * i + 1]) ? 255 : 0;
done:
    free(px16);
    read_close(&c);
    return s;
}

ht_status io_png_size(const char *path, int rgb, int *width, int *height, char *err,
                      size_t err_len)
{
    png_ctx c;
    *width = *height = 0;
    ht_status s = read_open(&c, path, rgb, err, err_len);
    if (s == HT_OK) {
        *width = (int)c.width;
        *height = (int)c.height;
    }
    read_close(&c);
    return s;
}

/* Writes px (16-bit gray, or rgb: 8-bit RGB) to path through io_atomic. */
static ht_status png_write_px(const char *path, const void *px, int rgb, int width,
                              int height, char *err, size_t err_len)
{
    char eb[128];
    const char *what = rgb ? "image" : "depth image";
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "PNG path is NULL");
    if (!px)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "%s buffer is NULL", what);
    if (width <= 0 || height <= 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "%s size %dx%d is not positive",
                       what, width, height);
    if (width > HT_MAX_IMAGE_SIDE || height > HT_MAX_IMAGE_SIDE)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "%s size %dx%d is over the limit of %d pixels a side", what, width,
                       height, HT_MAX_IMAGE_SIDE);

    io_atomic f;
    ht_status s = io_atomic_open(&f, path, err, err_len);
    if (s != HT_OK)
        return s;
    png_ctx c;
    memset(&c, 0, sizeof c);
    c.fp = f.fp;
    int failed = trap_write(&c, px, rgb, width, height);
    if (c.png)
        png_destroy_write_struct(&c.png, c.info ? &c.info : NULL);
    if (failed) {
        io_atomic_abort(&f);
        if (c.no_memory || strcmp(c.msg, "Out of memory") == 0)
            return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory writing %s",
                           path);
        if (c.io_errno)
            return ht_fail(err, err_len, HT_ERR_IO, "cannot write %s: %s", path,
                           ht_strerror(c.io_errno, eb, sizeof eb));
        return ht_fail(err, err_len, HT_ERR_IO, "cannot write %s: libpng: %s", path,
                       c.msg);
    }
    return io_atomic_commit(&f, err, err_len);
}

ht_status ht_depth_png_write(const char *path, const uint16_t *depth_mm, int width,
                             int height, char *err, size_t err_len)
{
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "depth PNG path is NULL");
    if (!depth_mm)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "depth buffer is NULL");
    return png_write_px(path, depth_mm, 0, width, height, err, err_len);
}

ht_status io_png_write_rgb8(const char *path, const uint8_t *rgb, int width, int height,
                            char *err, size_t err_len)
{
    return png_write_px(path, rgb, 1, width, height, err, err_len);
}
