/* Depth PNGs, camera.json, poses/keypoints CSV, the sequence layout and the
 * atomic writer. Every test works in its own temporary folder, made by the
 * setup and removed by the teardown. Foreign PNGs (8-bit, RGB, palette,
 * interlaced, raw big-endian samples) are written here with libpng directly,
 * so the reader is checked against files it did not write itself. */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <dirent.h>
#include <unistd.h>

#include <cmocka.h>
#include <png.h>

#include "handtrack.h"
#include "image_io.h"
#include "sequence.h"

/* ------------------------------------------------------------------------ */
/* Fixtures and helpers                                                     */
/* ------------------------------------------------------------------------ */

#include "tmpdir_fixture.h"

static int setup(void **state)
{
    return tmp_setup(state, "ht_test_io");
}

static int teardown(void **state)
{
    return tmp_teardown(state);
}

static uint64_t rng_next(uint64_t *s)
{
    /* xorshift64* */
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ull;
}

static void write_all(const char *path, const void *data, size_t len)
{
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    if (len)
        assert_int_equal(fwrite(data, 1, len, fp), len);
    assert_int_equal(fclose(fp), 0);
}

static void write_text(const char *path, const char *text)
{
    write_all(path, text, strlen(text));
}

/* A PNG written with libpng from rows of raw file bytes (16-bit samples
 * big-endian, as PNG stores them): no transformation at all. */
static void write_raw_png(const char *path, int w, int h, int bit_depth, int color_type,
                          int interlace, const unsigned char *bytes, size_t row_bytes)
{
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    assert_non_null(png);
    png_infop info = png_create_info_struct(png);
    assert_non_null(info);
    png_bytep *rows = malloc(sizeof *rows * (size_t)h);
    assert_non_null(rows);
    for (int y = 0; y < h; y++)
        rows[y] = (png_bytep)(bytes + (size_t)y * row_bytes);
    if (setjmp(png_jmpbuf(png)))
        fail_msg("libpng failed writing the test file %s", path);
    png_init_io(png, fp);
    png_set_IHDR(png, info, (png_uint_32)w, (png_uint_32)h, bit_depth, color_type, interlace,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (color_type == PNG_COLOR_TYPE_PALETTE) {
        png_color pal[4] = {{0, 0, 0}, {255, 0, 0}, {0, 255, 0}, {0, 0, 255}};
        png_set_PLTE(png, info, pal, 4);
    }
    png_write_info(png, info);
    png_write_image(png, rows);
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    free(rows);
    assert_int_equal(fclose(fp), 0);
}

/* Random 16-bit depth with 0 and 65535 present. */
static uint16_t *random_depth(int w, int h, uint64_t seed)
{
    size_t n = (size_t)w * (size_t)h;
    uint16_t *d = malloc(n * sizeof *d);
    assert_non_null(d);
    uint64_t s = seed * 0x9e3779b97f4a7c15ull + 1;
    for (size_t i = 0; i < n; i++)
        d[i] = (uint16_t)(rng_next(&s) >> 48);
    d[0] = 0;
    d[n - 1] = 65535;
    return d;
}

/* ------------------------------------------------------------------------ */
/* Depth PNG                                                                */
/* ------------------------------------------------------------------------ */

static void test_png_roundtrip_is_exact_at_odd_sizes(void **state)
{
    fixture *f = *state;
    static const int sizes[][2] = {{1, 1}, {2, 1}, {1, 2}, {317, 239}, {64, 3}, {320, 240}};
    char err[256];
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        uint16_t *d = random_depth(w, h, k + 1);
        if (w * h == 1)
            d[0] = 65535;
        size_t n = (size_t)w * (size_t)h;
        uint16_t *back = calloc(n, sizeof *back);
        assert_non_null(back);
        const char *path = in_dir(f, "rt.png");
        assert_int_equal(ht_depth_png_write(path, d, w, h, err, sizeof err), HT_OK);
        int rw = -1, rh = -1;
        assert_int_equal(ht_depth_png_size(path, &rw, &rh, err, sizeof err), HT_OK);
        assert_int_equal(rw, w);
        assert_int_equal(rh, h);
        assert_int_equal(ht_depth_png_read(path, back, w, h, err, sizeof err), HT_OK);
        assert_memory_equal(back, d, n * sizeof *d);
        free(d);
        free(back);
    }
    /* only rt.png: no temporary file left behind */
    assert_int_equal(count_entries(f->dir), 1);
}

static void test_png_samples_are_big_endian_in_the_file(void **state)
{
    fixture *f = *state;
    char err[256];
    /* A file written with libpng from raw bytes: 0x1234, 0xff00, 0x0001. */
    const unsigned char raw[6] = {0x12, 0x34, 0xff, 0x00, 0x00, 0x01};
    const char *path = in_dir(f, "be.png");
    write_raw_png(path, 3, 1, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE, raw, 6);
    uint16_t d[3] = {0};
    assert_int_equal(ht_depth_png_read(path, d, 3, 1, err, sizeof err), HT_OK);
    assert_int_equal(d[0], 0x1234);
    assert_int_equal(d[1], 0xff00);
    assert_int_equal(d[2], 0x0001);

    /* And ours, read back by libpng with no transformation. */
    const uint16_t ours[3] = {0xabcd, 0x0102, 65535};
    assert_int_equal(ht_depth_png_write(path, ours, 3, 1, err, sizeof err), HT_OK);
    FILE *fp = fopen(path, "rb");
    assert_non_null(fp);
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    unsigned char row[6];
    if (setjmp(png_jmpbuf(png)))
        fail_msg("libpng could not read our file");
    png_init_io(png, fp);
    png_read_info(png, info);
    assert_int_equal(png_get_bit_depth(png, info), 16);
    assert_int_equal(png_get_color_type(png, info), PNG_COLOR_TYPE_GRAY);
    png_read_row(png, row, NULL);
    png_destroy_read_struct(&png, &info, NULL);
    fclose(fp);
    const unsigned char want[6] = {0xab, 0xcd, 0x01, 0x02, 0xff, 0xff};
    assert_memory_equal(row, want, 6);
}

static void test_png_interlaced_16bit_gray_reads(void **state)
{
    fixture *f = *state;
    char err[256];
    const int w = 37, h = 23;
    uint16_t *d = random_depth(w, h, 99);
    unsigned char *raw = malloc((size_t)w * h * 2);
    assert_non_null(raw);
    for (int i = 0; i < w * h; i++) {
        raw[2 * i] = (unsigned char)(d[i] >> 8);
        raw[2 * i + 1] = (unsigned char)(d[i] & 0xff);
    }
    const char *path = in_dir(f, "adam7.png");
    write_raw_png(path, w, h, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_ADAM7, raw,
                  (size_t)w * 2);
    uint16_t *back = calloc((size_t)w * h, sizeof *back);
    assert_non_null(back);
    assert_int_equal(ht_depth_png_read(path, back, w, h, err, sizeof err), HT_OK);
    assert_memory_equal(back, d, (size_t)w * h * sizeof *d);
    free(d);
    free(raw);
    free(back);
}

static void test_png_missing_file_is_io_error_with_reason(void **state)
{
    fixture *f = *state;
    char err[512];
    uint16_t d[4];
    int w = 7, h = 7;
    const char *path = in_dir(f, "nope.png");
    assert_int_equal(ht_depth_png_read(path, d, 2, 2, err, sizeof err), HT_ERR_IO);
    assert_non_null(strstr(err, path));
    assert_non_null(strstr(err, strerror(ENOENT)));
    assert_int_equal(ht_depth_png_size(path, &w, &h, err, sizeof err), HT_ERR_IO);
    assert_int_equal(w, 0);
    assert_int_equal(h, 0);
    /* a folder opens but does not read */
    assert_int_equal(ht_depth_png_read(f->dir, d, 2, 2, err, sizeof err), HT_ERR_IO);
}

static void test_png_empty_and_garbage_are_format_errors(void **state)
{
    fixture *f = *state;
    char err[512];
    uint16_t d[64];
    int w, h;
    const char *path = in_dir(f, "bad.png");

    write_all(path, "", 0);
    assert_int_equal(ht_depth_png_read(path, d, 8, 8, err, sizeof err), HT_ERR_FORMAT);
    assert_non_null(strstr(err, "empty"));
    assert_int_equal(ht_depth_png_size(path, &w, &h, err, sizeof err), HT_ERR_FORMAT);

    uint64_t s = 12345;
    unsigned char junk[2000];
    for (size_t i = 0; i < sizeof junk; i++)
        junk[i] = (unsigned char)(rng_next(&s) >> 56);
    write_all(path, junk, sizeof junk);
    assert_int_equal(ht_depth_png_read(path, d, 8, 8, err, sizeof err), HT_ERR_FORMAT);
    assert_non_null(strstr(err, "not a PNG"));

    /* a PNG signature followed by random bytes, many times */
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    for (int trial = 0; trial < 50; trial++) {
        memcpy(junk, sig, 8);
        for (size_t i = 8; i < sizeof junk; i++)
            junk[i] = (unsigned char)(rng_next(&s) >> 56);
        write_all(path, junk, 8 + (size_t)trial * 37);
        assert_int_equal(ht_depth_png_read(path, d, 8, 8, err, sizeof err), HT_ERR_FORMAT);
        assert_int_equal(ht_depth_png_size(path, &w, &h, err, sizeof err), HT_ERR_FORMAT);
    }
}

/* A valid PNG of random depth written to good.png, its bytes, and a
 * buffer of the same size to read damaged copies into. */
typedef struct good_png {
    uint16_t *depth, *back;
    unsigned char *bytes;
    size_t len;
} good_png;

static good_png good_png_make(fixture *f, int w, int h, uint64_t seed)
{
    char err[512];
    good_png g;
    g.depth = random_depth(w, h, seed);
    g.back = malloc((size_t)w * h * sizeof *g.back);
    assert_non_null(g.back);
    const char *path = in_dir(f, "good.png");
    assert_int_equal(ht_depth_png_write(path, g.depth, w, h, err, sizeof err), HT_OK);
    g.bytes = read_all(path, &g.len);
    return g;
}

static void good_png_free(good_png *g)
{
    free(g->bytes);
    free(g->depth);
    free(g->back);
}

static void test_png_truncated_or_corrupted_is_format_error(void **state)
{
    fixture *f = *state;
    char err[512];
    const int w = 317, h = 239;
    good_png g = good_png_make(f, w, h, 7);
    uint16_t *back = g.back;
    unsigned char *bytes = g.bytes;
    const size_t len = g.len;
    assert_true(len > 1000);

    const char *path = in_dir(f, "cut.png");
    size_t offsets[80];
    size_t n_off = 0;
    static const size_t fixed[] = {1, 7, 8, 9, 16, 29, 32, 33, 40, 41, 60};
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++)
        offsets[n_off++] = fixed[i];
    for (size_t i = 1; i < 50; i++)
        offsets[n_off++] = len * i / 50;
    static const size_t from_end[] = {13, 12, 11, 8, 4, 1};
    for (size_t i = 0; i < sizeof from_end / sizeof from_end[0]; i++)
        offsets[n_off++] = len - from_end[i];
    for (size_t i = 0; i < n_off; i++) {
        write_all(path, bytes, offsets[i]);
        ht_status s = ht_depth_png_read(path, back, w, h, err, sizeof err);
        if (s != HT_ERR_FORMAT)
            fail_msg("cut at %zu of %zu: %s (%s)", offsets[i], len, ht_status_name(s), err);
        int rw, rh;
        s = ht_depth_png_size(path, &rw, &rh, err, sizeof err);
        /* the header is complete once IHDR (33 bytes) and the next chunk's
         * start are there; before that the size cannot be known */
        if (offsets[i] < 33)
            assert_int_equal(s, HT_ERR_FORMAT);
        else
            assert_true(s == HT_OK || s == HT_ERR_FORMAT);
    }

    /* one flipped bit in the pixel data: the chunk CRC catches it */
    unsigned char *bad = malloc(len);
    assert_non_null(bad);
    memcpy(bad, bytes, len);
    bad[len / 2] ^= 0x10;
    write_all(path, bad, len);
    assert_int_equal(ht_depth_png_read(path, back, w, h, err, sizeof err), HT_ERR_FORMAT);
    assert_non_null(strstr(err, "broken PNG"));
    free(bad);
    good_png_free(&g);
}

static uint32_t crc32_png(const unsigned char *p, size_t n)
{
    /* CRC-32 as in the PNG spec, bit by bit: an independent oracle */
    uint32_t c = 0xffffffffu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
}

static uint32_t get_be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

/* Bytes changed inside chunks whose CRC is then fixed, so that the damage
 * gets past the CRC check into IHDR validation and zlib: every outcome must
 * be a clean status. */
static void test_png_damage_behind_valid_crcs_never_crashes(void **state)
{
    fixture *f = *state;
    char err[512];
    const int w = 37, h = 23;
    good_png g = good_png_make(f, w, h, 11);
    uint16_t *back = g.back;
    unsigned char *bytes = g.bytes;
    const size_t len = g.len;
    size_t chunk_at[16], n_chunks = 0;
    for (size_t at = 8; at + 12 <= len && n_chunks < 16; n_chunks++) {
        chunk_at[n_chunks] = at;
        at += 12 + get_be32(bytes + at);
    }
    assert_true(n_chunks >= 3); /* IHDR, IDAT..., IEND */
    unsigned char *bad = malloc(len);
    assert_non_null(bad);
    const char *path = in_dir(f, "bad.png");
    uint64_t s = 2024;
    int outcomes[3] = {0, 0, 0};
    for (int trial = 0; trial < 400; trial++) {
        memcpy(bad, bytes, len);
        size_t c = chunk_at[rng_next(&s) % (n_chunks - 1)]; /* not IEND */
        uint32_t clen = get_be32(bad + c);
        int hits = 1 + (int)(rng_next(&s) % 3);
        for (int k = 0; k < hits; k++)
            bad[c + 8 + rng_next(&s) % clen] = (unsigned char)(rng_next(&s) >> 56);
        uint32_t crc = crc32_png(bad + c + 4, 4 + clen);
        bad[c + 8 + clen] = (unsigned char)(crc >> 24);
        bad[c + 9 + clen] = (unsigned char)(crc >> 16);
        bad[c + 10 + clen] = (unsigned char)(crc >> 8);
        bad[c + 11 + clen] = (unsigned char)crc;
        write_all(path, bad, len);
        ht_status st = ht_depth_png_read(path, back, w, h, err, sizeof err);
        int rw, rh;
        ht_status sz = ht_depth_png_size(path, &rw, &rh, err, sizeof err);
        if (st == HT_OK)
            outcomes[0]++;
        else if (st == HT_ERR_FORMAT)
            outcomes[1]++;
        else if (st == HT_ERR_SIZE)
            outcomes[2]++;
        else
            fail_msg("trial %d: %s (%s)", trial, ht_status_name(st), err);
        assert_true(sz == HT_OK || sz == HT_ERR_FORMAT || sz == HT_ERR_SIZE);
    }
    print_message("damaged PNGs: %d read, %d HT_ERR_FORMAT, %d HT_ERR_SIZE\n", outcomes[0],
                  outcomes[1], outcomes[2]);
    /* the damage reached the decoder: some files were refused */
    assert_true(outcomes[1] > 0);
    free(bad);
    good_png_free(&g);
}

static void test_png_other_color_types_are_format_errors(void **state)
{
    fixture *f = *state;
    char err[512];
    unsigned char raw[8 * 8 * 8] = {0};
    uint16_t d[64];
    int w, h;
    struct {
        int depth, type;
        const char *what;
    } cases[] = {
        {8, PNG_COLOR_TYPE_GRAY, "is 8-bit grayscale, expected 16-bit grayscale"},
        {8, PNG_COLOR_TYPE_RGB, "is 8-bit RGB, expected 16-bit grayscale"},
        {16, PNG_COLOR_TYPE_RGB, "is 16-bit RGB, expected 16-bit grayscale"},
        {8, PNG_COLOR_TYPE_RGBA, "is 8-bit RGBA, expected 16-bit grayscale"},
        {16, PNG_COLOR_TYPE_GRAY_ALPHA, "is 16-bit grayscale+alpha, expected"},
        {8, PNG_COLOR_TYPE_PALETTE, "is 8-bit palette, expected 16-bit grayscale"},
        {1, PNG_COLOR_TYPE_GRAY, "is 1-bit grayscale"},
    };
    const char *path = in_dir(f, "color.png");
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        write_raw_png(path, 8, 8, cases[i].depth, cases[i].type, PNG_INTERLACE_NONE, raw, 64);
        assert_int_equal(ht_depth_png_read(path, d, 8, 8, err, sizeof err), HT_ERR_FORMAT);
        if (!strstr(err, cases[i].what))
            fail_msg("message '%s' lacks '%s'", err, cases[i].what);
        assert_non_null(strstr(err, path));
        assert_int_equal(ht_depth_png_size(path, &w, &h, err, sizeof err), HT_ERR_FORMAT);
        assert_non_null(strstr(err, cases[i].what));
    }
}

static void test_png_wrong_size_is_size_error(void **state)
{
    fixture *f = *state;
    char err[512];
    uint16_t *d = random_depth(64, 48, 3);
    const char *path = in_dir(f, "d.png");
    assert_int_equal(ht_depth_png_write(path, d, 64, 48, err, sizeof err), HT_OK);
    assert_int_equal(ht_depth_png_read(path, d, 32, 24, err, sizeof err), HT_ERR_SIZE);
    assert_non_null(strstr(err, "depth image is 64x48, caller expects 32x24"));
    assert_int_equal(ht_depth_png_read(path, d, 48, 64, err, sizeof err), HT_ERR_SIZE);
    free(d);
}

static void test_png_over_the_side_limit_is_size_error(void **state)
{
    fixture *f = *state;
    char err[512];
    const int w = HT_MAX_IMAGE_SIDE + 1;
    unsigned char *raw = calloc((size_t)w, 2);
    assert_non_null(raw);
    const char *path = in_dir(f, "wide.png");
    write_raw_png(path, w, 1, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE, raw, (size_t)w * 2);
    int rw = 1, rh = 1;
    assert_int_equal(ht_depth_png_size(path, &rw, &rh, err, sizeof err), HT_ERR_SIZE);
    assert_non_null(strstr(err, "8193x1"));
    assert_int_equal(rw, 0);
    uint16_t px[4];
    /* a caller asking for what the file says still gets SIZE, not a read */
    assert_int_equal(ht_depth_png_read(path, px, HT_MAX_IMAGE_SIDE, 1, err, sizeof err),
                     HT_ERR_SIZE);
    assert_int_equal(ht_depth_png_read(path, px, w, 1, err, sizeof err), HT_ERR_SIZE);
    free(raw);
}

static void test_png_misuse_gets_exact_statuses(void **state)
{
    fixture *f = *state;
    char err[256];
    uint16_t d[4] = {1, 2, 3, 4};
    int w, h;
    const char *path = in_dir(f, "m.png");
    assert_int_equal(ht_depth_png_write(NULL, d, 2, 2, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_png_write(path, NULL, 2, 2, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_png_write(path, d, 0, 2, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_png_write(path, d, 2, -1, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_png_write(path, d, HT_MAX_IMAGE_SIDE + 1, 1, err, sizeof err),
                     HT_ERR_SIZE);
    assert_int_equal(ht_depth_png_write("", d, 2, 2, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(count_entries(f->dir), 0);

    assert_int_equal(ht_depth_png_write(path, d, 2, 2, NULL, 0), HT_OK);
    assert_int_equal(ht_depth_png_read(NULL, d, 2, 2, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_png_read(path, NULL, 2, 2, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_png_read(path, d, 0, 0, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_png_read(path, d, 2, HT_MAX_IMAGE_SIDE + 1, err, sizeof err),
                     HT_ERR_SIZE);
    assert_int_equal(ht_depth_png_size(NULL, &w, &h, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_png_size(path, NULL, &h, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_depth_png_size(path, &w, NULL, err, sizeof err), HT_ERR_INVALID_ARG);
    /* a NULL or tiny error buffer is fine */
    assert_int_equal(ht_depth_png_read(path, d, 3, 3, NULL, 0), HT_ERR_SIZE);
    char tiny[4];
    assert_int_equal(ht_depth_png_read(path, d, 3, 3, tiny, sizeof tiny), HT_ERR_SIZE);
    assert_int_equal(strlen(tiny), 3);
    uint16_t back[4];
    assert_int_equal(ht_depth_png_read(path, back, 2, 2, NULL, 0), HT_OK);
    assert_memory_equal(back, d, sizeof d);
}

/* ------------------------------------------------------------------------ */
/* Atomic writes                                                            */
/* ------------------------------------------------------------------------ */

static void test_atomic_abort_leaves_nothing_and_keeps_old_file(void **state)
{
    fixture *f = *state;
    char err[256];
    const char *path = in_dir(f, "a.txt");
    io_atomic a;
    assert_int_equal(io_atomic_open(&a, path, err, sizeof err), HT_OK);
    fputs("half", a.fp);
    assert_int_equal(count_entries(f->dir), 1); /* the temporary */
    io_atomic_abort(&a);
    io_atomic_abort(&a); /* twice is fine */
    assert_int_equal(count_entries(f->dir), 0);

    write_text(path, "old");
    assert_int_equal(io_atomic_open(&a, path, err, sizeof err), HT_OK);
    fputs("new but abandoned", a.fp);
    io_atomic_abort(&a);
    size_t len;
    unsigned char *b = read_all(path, &len);
    assert_string_equal((char *)b, "old");
    free(b);
    assert_int_equal(count_entries(f->dir), 1);

    assert_int_equal(io_atomic_open(&a, path, err, sizeof err), HT_OK);
    fputs("new", a.fp);
    assert_int_equal(io_atomic_commit(&a, err, sizeof err), HT_OK);
    b = read_all(path, &len);
    assert_string_equal((char *)b, "new");
    free(b);
    assert_int_equal(count_entries(f->dir), 1);

    /* commit fails when the final name is a non-empty folder: IO, and the
     * temporary is gone */
    const char *sub = in_dir(f, "sub");
    assert_int_equal(mkdir(sub, 0777), 0);
    write_text(in_dir(f, "sub/x"), "x");
    assert_int_equal(io_atomic_open(&a, sub, err, sizeof err), HT_OK);
    fputs("data", a.fp);
    assert_int_equal(io_atomic_commit(&a, err, sizeof err), HT_ERR_IO);
    assert_non_null(strstr(err, sub));
    assert_int_equal(count_entries(f->dir), 2); /* a.txt and sub */
    assert_int_equal(count_entries(sub), 1);

    /* a missing folder: IO with the reason */
    char missing[600];
    snprintf(missing, sizeof missing, "%s/no/such/dir/file", f->dir);
    assert_int_equal(io_atomic_open(&a, missing, err, sizeof err), HT_ERR_IO);
    assert_non_null(strstr(err, strerror(ENOENT)));
    io_atomic_abort(&a);
    assert_int_equal(io_atomic_open(&a, "dir/", err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(io_atomic_commit(&a, err, sizeof err), HT_ERR_INVALID_ARG);
}

/* Writes that fail half-way (the file size limit makes write() fail with
 * EFBIG) report HT_ERR_IO, leave no temporary behind and keep the old file. */
static void test_failed_writes_leave_no_file_and_keep_old_one(void **state)
{
    fixture *f = *state;
    char err[256];
    char png[600], csv[600];
    snprintf(png, sizeof png, "%s", in_dir(f, "d.png"));
    snprintf(csv, sizeof csv, "%s", in_dir(f, "poses.csv"));
    const uint16_t small[4] = {1, 2, 3, 4};
    assert_int_equal(ht_depth_png_write(png, small, 2, 2, err, sizeof err), HT_OK);
    size_t old_len;
    unsigned char *old = read_all(png, &old_len);
    assert_true(old_len < 4096);
    uint16_t *big = random_depth(317, 239, 5);
    ht_pose *poses = calloc(2000, sizeof *poses);
    assert_non_null(poses);
    assert_int_equal(ht_poses_csv_write(csv, poses, 1, err, sizeof err), HT_OK);
    size_t old_csv_len;
    unsigned char *old_csv = read_all(csv, &old_csv_len);
    for (int i = 0; i < 2000; i++)
        for (int k = 0; k < HT_POSE_DOF; k++)
            poses[i].p[k] = 1.0 / (i + k + 3);

    struct rlimit saved, lim;
    assert_int_equal(getrlimit(RLIMIT_FSIZE, &saved), 0);
    lim = saved;
    lim.rlim_cur = 8192;
    void (*old_handler)(int) = signal(SIGXFSZ, SIG_IGN);
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
    ht_status s_png = ht_depth_png_write(png, big, 317, 239, err, sizeof err);
    char png_err[256];
    snprintf(png_err, sizeof png_err, "%s", err);
    ht_status s_csv = ht_poses_csv_write(csv, poses, 2000, err, sizeof err);
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &saved), 0);
    signal(SIGXFSZ, old_handler);

    assert_int_equal(s_png, HT_ERR_IO);
    assert_non_null(strstr(png_err, strerror(EFBIG)));
    assert_int_equal(s_csv, HT_ERR_IO);
    assert_int_equal(count_entries(f->dir), 2);
    size_t len;
    unsigned char *now = read_all(png, &len);
    assert_int_equal(len, old_len);
    assert_memory_equal(now, old, len);
    free(now);
    now = read_all(csv, &len);
    assert_int_equal(len, old_csv_len);
    assert_memory_equal(now, old_csv, len);
    free(now);

    /* writing into a missing folder */
    char missing[600];
    snprintf(missing, sizeof missing, "%s/none/d.png", f->dir);
    assert_int_equal(ht_depth_png_write(missing, small, 2, 2, err, sizeof err), HT_ERR_IO);
    assert_non_null(strstr(err, missing));
    assert_non_null(strstr(err, strerror(ENOENT)));
    free(old);
    free(old_csv);
    free(big);
    free(poses);
}

/* ------------------------------------------------------------------------ */
/* camera.json                                                              */
/* ------------------------------------------------------------------------ */

static void test_camera_json_roundtrip_is_exact(void **state)
{
    fixture *f = *state;
    char err[256];
    ht_camera c = {317, 239, 285.123456789012345, 0.1, 159.5, 1.0 / 3.0};
    const char *path = in_dir(f, "camera.json");
    assert_int_equal(ht_camera_write_json(path, &c, err, sizeof err), HT_OK);
    ht_camera r;
    memset(&r, 0, sizeof r);
    assert_int_equal(ht_camera_read_json(path, &r, err, sizeof err), HT_OK);
    assert_int_equal(r.width, c.width);
    assert_int_equal(r.height, c.height);
    assert_memory_equal(&r.fx, &c.fx, sizeof c.fx);
    assert_memory_equal(&r.fy, &c.fy, sizeof c.fy);
    assert_memory_equal(&r.cx, &c.cx, sizeof c.cx);
    assert_memory_equal(&r.cy, &c.cy, sizeof c.cy);

    /* the documented one-liner reads, keys in any order, extra keys ignored */
    write_text(path, "{\"cy\":120,\"width\":320,\"height\":240,\"fx\":285,\"fy\":285,"
                     "\"cx\":160,\"comment\":\"kinect-like\"}");
    assert_int_equal(ht_camera_read_json(path, &r, err, sizeof err), HT_OK);
    ht_camera def;
    ht_camera_default(&def);
    assert_memory_equal(&r, &def, sizeof r);
}

static void test_camera_json_rejects_bad_files(void **state)
{
    fixture *f = *state;
    char err[512];
    const char *path = in_dir(f, "camera.json");
    static const char *const keys[6] = {"width", "height", "fx", "fy", "cx", "cy"};
    static const char *const vals[6] = {"320", "240", "285", "285", "160", "120"};
    ht_camera c, sentinel;
    memset(&sentinel, 0x5a, sizeof sentinel);

    /* each key missing in turn */
    for (int miss = 0; miss < 6; miss++) {
        char text[256] = "{";
        for (int i = 0; i < 6; i++) {
            if (i == miss)
                continue;
            char kv[40];
            snprintf(kv, sizeof kv, "%s\"%s\":%s", strlen(text) > 1 ? "," : "", keys[i],
                     vals[i]);
            strcat(text, kv);
        }
        strcat(text, "}");
        write_text(path, text);
        c = sentinel;
        assert_int_equal(ht_camera_read_json(path, &c, err, sizeof err), HT_ERR_FORMAT);
        char want[64];
        snprintf(want, sizeof want, "missing key \"%s\"", keys[miss]);
        assert_non_null(strstr(err, want));
        assert_memory_equal(&c, &sentinel, sizeof c);
    }

    struct {
        const char *text, *what;
    } bad[] = {
        {"{\"width\":320,\"height\":240,\"fx\":\"285\",\"fy\":285,\"cx\":160,\"cy\":120}",
         "\"fx\" must be a number"},
        {"{\"width\":320,\"height\":240,\"fx\":285,\"fy\":null,\"cx\":160,\"cy\":120}",
         "\"fy\" must be a number"},
        {"{\"width\":320,\"height\":240,\"fx\":-285,\"fy\":285,\"cx\":160,\"cy\":120}", "fx"},
        {"{\"width\":320,\"height\":240,\"fx\":0,\"fy\":285,\"cx\":160,\"cy\":120}", "fx"},
        {"{\"width\":320,\"height\":240,\"fx\":1e999,\"fy\":285,\"cx\":160,\"cy\":120}", "fx"},
        {"{\"width\":320,\"height\":240,\"fx\":285,\"fy\":285,\"cx\":-1e999,\"cy\":120}", "cx"},
        {"{\"width\":0,\"height\":240,\"fx\":285,\"fy\":285,\"cx\":160,\"cy\":120}", "width"},
        {"{\"width\":320.5,\"height\":240,\"fx\":285,\"fy\":285,\"cx\":160,\"cy\":120}",
         "\"width\" is 320.5"},
        {"{\"width\":320,\"height\":1e10,\"fx\":285,\"fy\":285,\"cx\":160,\"cy\":120}",
         "height"},
        {"{\"width\":320,\"height\":240,\"fx\":NaN,\"fy\":285,\"cx\":160,\"cy\":120}",
         "not valid JSON"},
        {"[320,240,285,285,160,120]", "expected a JSON object"},
        {"{\"width\":320,\n\"height\":240,", "not valid JSON (line 2"},
        {"", "empty"},
        {"\x89PNG\r\n", "not valid JSON"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        write_text(path, bad[i].text);
        c = sentinel;
        ht_status s = ht_camera_read_json(path, &c, err, sizeof err);
        if (s != HT_ERR_FORMAT || !strstr(err, bad[i].what))
            fail_msg("case %zu: %s '%s', expected HT_ERR_FORMAT '%s'", i, ht_status_name(s),
                     err, bad[i].what);
        assert_memory_equal(&c, &sentinel, sizeof c);
    }

    assert_int_equal(ht_camera_read_json(in_dir(f, "none.json"), &c, err, sizeof err),
                     HT_ERR_IO);
    assert_non_null(strstr(err, strerror(ENOENT)));
    assert_int_equal(ht_camera_read_json(NULL, &c, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_camera_read_json(path, NULL, err, sizeof err), HT_ERR_INVALID_ARG);
}

static void test_camera_json_write_refuses_bad_camera(void **state)
{
    fixture *f = *state;
    char err[256];
    const char *path = in_dir(f, "camera.json");
    ht_camera c;
    ht_camera_default(&c);
    assert_int_equal(ht_camera_write_json(NULL, &c, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_camera_write_json(path, NULL, err, sizeof err), HT_ERR_INVALID_ARG);
    c.fx = NAN;
    assert_int_equal(ht_camera_write_json(path, &c, err, sizeof err), HT_ERR_INVALID_ARG);
    ht_camera_default(&c);
    c.fy = -1;
    assert_int_equal(ht_camera_write_json(path, &c, err, sizeof err), HT_ERR_INVALID_ARG);
    ht_camera_default(&c);
    c.height = 0;
    assert_int_equal(ht_camera_write_json(path, &c, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(count_entries(f->dir), 0);
}

/* ------------------------------------------------------------------------ */
/* poses.csv and keypoints.csv                                              */
/* ------------------------------------------------------------------------ */

/* Doubles that print and parse awkwardly. */
static double awkward(uint64_t *s, int i)
{
    static const double special[] = {0.0,   -0.0,     0.1,   1e-300, 4.9e-324, -1e300,
                                     1.0 / 3, 450.0,  -2.5,  1e21,   123456789.125};
    if (i % 3 == 0)
        return special[(size_t)i / 3 % (sizeof special / sizeof special[0])];
    double v;
    do {
        uint64_t bits = rng_next(s);
        memcpy(&v, &bits, sizeof v);
    } while (!isfinite(v));
    return v;
}

static void test_poses_csv_roundtrip_is_bit_exact(void **state)
{
    fixture *f = *state;
    char err[256];
    enum { N = 9 };
    ht_pose poses[N], back[N];
    uint64_t s = 77;
    for (int i = 0; i < N; i++)
        for (int k = 0; k < HT_POSE_DOF; k++)
            poses[i].p[k] = awkward(&s, i * HT_POSE_DOF + k);
    const char *path = in_dir(f, "poses.csv");
    assert_int_equal(ht_poses_csv_write(path, poses, N, err, sizeof err), HT_OK);
    size_t count = 0;
    memset(back, 0, sizeof back);
    assert_int_equal(ht_poses_csv_read(path, back, N, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, N);
    assert_memory_equal(back, poses, sizeof poses);

    /* header: frame and the 26 names, exactly */
    size_t len;
    char *text = (char *)read_all(path, &len);
    const char *want =
        "frame,palm_tx,palm_ty,palm_tz,palm_rx,palm_ry,palm_rz,thumb_cmc_flex,"
        "thumb_cmc_abd,thumb_mcp_flex,thumb_ip_flex,index_mcp_flex,index_mcp_abd,"
        "index_pip_flex,index_dip_flex,middle_mcp_flex,middle_mcp_abd,middle_pip_flex,"
        "middle_dip_flex,ring_mcp_flex,ring_mcp_abd,ring_pip_flex,ring_dip_flex,"
        "little_mcp_flex,little_mcp_abd,little_pip_flex,little_dip_flex\n0,";
    assert_memory_equal(text, want, strlen(want));
    free(text);

    /* no rows: a header-only file, read back as zero rows */
    assert_int_equal(ht_poses_csv_write(path, NULL, 0, err, sizeof err), HT_OK);
    count = 99;
    assert_int_equal(ht_poses_csv_read(path, NULL, 0, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, 0);
}

static void test_keypoints_csv_roundtrip_is_bit_exact(void **state)
{
    fixture *f = *state;
    char err[256];
    enum { N = 5, K = HT_NUM_KEYPOINTS * 3 };
    double kp[N * K], back[N * K];
    uint64_t s = 78;
    for (int i = 0; i < N * K; i++)
        kp[i] = awkward(&s, i);
    const char *path = in_dir(f, "keypoints.csv");
    assert_int_equal(ht_keypoints_csv_write(path, kp, N, err, sizeof err), HT_OK);
    size_t count = 0;
    assert_int_equal(ht_keypoints_csv_read(path, back, N, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, N);
    assert_memory_equal(back, kp, sizeof kp);

    size_t len;
    char *text = (char *)read_all(path, &len);
    const char *want = "frame,wrist_x,wrist_y,wrist_z,thumb_cmc_x,thumb_cmc_y,thumb_cmc_z,"
                       "thumb_mcp_x,";
    assert_memory_equal(text, want, strlen(want));
    assert_non_null(strstr(text, ",little_tip_x,little_tip_y,little_tip_z\n0,"));
    free(text);
}

/* Builds a poses.csv text: the header, then rows 0..rows-1 of "i.25". */
static char *poses_text(int rows)
{
    size_t cap = 1024 + (size_t)rows * 27 * 16;
    char *t = malloc(cap);
    assert_non_null(t);
    strcpy(t, "frame");
    for (int k = 0; k < HT_POSE_DOF; k++) {
        strcat(t, ",");
        strcat(t, ht_pose_param_name(k));
    }
    strcat(t, "\n");
    for (int r = 0; r < rows; r++) {
        char row[27 * 16] = "";
        int n = snprintf(row, sizeof row, "%d", r);
        for (int k = 0; k < HT_POSE_DOF; k++)
            n += snprintf(row + n, sizeof row - (size_t)n, ",%d.25", r * 100 + k);
        strcat(row, "\n");
        strcat(t, row);
    }
    return t;
}

/* Replaces the first occurrence of `from` in text by `to` (in a copy). */
static char *replace(const char *text, const char *from, const char *to)
{
    const char *at = strstr(text, from);
    assert_non_null(at);
    size_t n = strlen(text) - strlen(from) + strlen(to) + 1;
    char *out = malloc(n);
    assert_non_null(out);
    memcpy(out, text, (size_t)(at - text));
    strcpy(out + (at - text), to);
    strcat(out, at + strlen(from));
    return out;
}

static void test_poses_csv_reads_hand_written_text(void **state)
{
    fixture *f = *state;
    char err[256];
    const char *path = in_dir(f, "poses.csv");
    char *t = poses_text(3);
    ht_pose p[3];
    size_t count;
    write_text(path, t);
    assert_int_equal(ht_poses_csv_read(path, p, 3, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, 3);
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < HT_POSE_DOF; k++)
            assert_true(p[r].p[k] == r * 100 + k + 0.25);

    /* CRLF line ends and a missing final newline are fine */
    char *crlf = malloc(strlen(t) * 2 + 1);
    assert_non_null(crlf);
    size_t j = 0;
    for (size_t i = 0; t[i]; i++) {
        if (t[i] == '\n')
            crlf[j++] = '\r';
        crlf[j++] = t[i];
    }
    crlf[j] = 0;
    write_text(path, crlf);
    memset(p, 0, sizeof p);
    assert_int_equal(ht_poses_csv_read(path, p, 3, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, 3);
    assert_true(p[2].p[25] == 225.25);
    t[strlen(t) - 1] = 0;
    write_text(path, t);
    assert_int_equal(ht_poses_csv_read(path, p, 3, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, 3);
    assert_true(p[2].p[25] == 225.25);
    free(crlf);
    free(t);
}

static void test_poses_csv_rejects_bad_text_naming_line_and_column(void **state)
{
    fixture *f = *state;
    char err[512];
    const char *path = in_dir(f, "poses.csv");
    char *good = poses_text(3);
    struct {
        const char *from, *to, *what;
    } cases[] = {
        {"palm_tx", "palm_x", "line 1, column 2: header says 'palm_x', expected 'palm_tx'"},
        {"frame,", "", "header has 26 columns, expected 27"},
        {"frame,", "Frame,", "line 1, column 1"},
        {",little_dip_flex", ",little_dip_flex,extra", "header has more than 27 columns"},
        {",125.25\n", "\n", "line 3: 26 columns, expected 27"},
        {",125.25\n", ",125.25,1\n", "line 3: more than 27 columns, expected 27"},
        {",103.25,", ",abc,", "line 3, column 5 (palm_rx): 'abc' is not a number"},
        {",103.25,", ",103.25x,", "line 3, column 5 (palm_rx): '103.25x' is not a number"},
        {",103.25,", ",,", "line 3, column 5 (palm_rx): '' is not a number"},
        {",103.25,", ", 103.25,", "line 3, column 5 (palm_rx): ' 103.25' is not a number"},
        {",103.25,", ",nan,", "line 3, column 5 (palm_rx): 'nan' is not finite"},
        {",103.25,", ",-inf,", "line 3, column 5 (palm_rx): '-inf' is not finite"},
        {",103.25,", ",1e999,", "line 3, column 5 (palm_rx): '1e999' is not finite"},
        {"\n1,", "\n2,", "line 3: frame is 2, expected 1"},
        {"\n1,", "\n-1,", "line 3, column 1 (frame): '-1' is not a frame number"},
        {"\n1,", "\n1.0,", "'1.0' is not a frame number"},
        {"\n1,", "\n\n1,", "line 3: empty line"},
    };
    ht_pose p[3];
    size_t count;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *bad = replace(good, cases[i].from, cases[i].to);
        write_text(path, bad);
        count = 77;
        ht_status s = ht_poses_csv_read(path, p, 3, &count, err, sizeof err);
        if (s != HT_ERR_FORMAT || !strstr(err, cases[i].what))
            fail_msg("case %zu: %s '%s', expected HT_ERR_FORMAT '%s'", i, ht_status_name(s),
                     err, cases[i].what);
        assert_non_null(strstr(err, path));
        assert_int_equal(count, 0);
        /* counting runs the same checks */
        assert_int_equal(ht_poses_csv_read(path, NULL, 0, &count, err, sizeof err),
                         HT_ERR_FORMAT);
        free(bad);
    }

    /* empty, NUL byte, overlong line, missing file */
    write_text(path, "");
    assert_int_equal(ht_poses_csv_read(path, p, 3, &count, err, sizeof err), HT_ERR_FORMAT);
    assert_non_null(strstr(err, "empty"));
    write_all(path, "frame\0,palm_tx\n", 15);
    assert_int_equal(ht_poses_csv_read(path, p, 3, &count, err, sizeof err), HT_ERR_FORMAT);
    assert_non_null(strstr(err, "NUL"));
    char *longline = malloc(IO_CSV_MAX_LINE + 10);
    assert_non_null(longline);
    memset(longline, '1', IO_CSV_MAX_LINE + 8);
    longline[IO_CSV_MAX_LINE + 8] = '\n';
    longline[IO_CSV_MAX_LINE + 9] = 0;
    char *withlong = malloc(strlen(good) + IO_CSV_MAX_LINE + 10);
    assert_non_null(withlong);
    strcpy(withlong, good);
    strcat(withlong, longline);
    write_text(path, withlong);
    assert_int_equal(ht_poses_csv_read(path, p, 3, &count, err, sizeof err), HT_ERR_FORMAT);
    assert_non_null(strstr(err, "line 5: longer than"));
    free(longline);
    free(withlong);
    assert_int_equal(ht_poses_csv_read(in_dir(f, "none.csv"), p, 3, &count, err, sizeof err),
                     HT_ERR_IO);
    assert_non_null(strstr(err, strerror(ENOENT)));
    free(good);
}

static void test_keypoints_csv_rejects_bad_text(void **state)
{
    fixture *f = *state;
    char err[512];
    const char *path = in_dir(f, "keypoints.csv");
    double kp[2 * 63];
    for (int i = 0; i < 2 * 63; i++)
        kp[i] = i * 0.5;
    assert_int_equal(ht_keypoints_csv_write(path, kp, 2, err, sizeof err), HT_OK);
    size_t len, count;
    char *good = (char *)read_all(path, &len);
    char *bad = replace(good, "wrist_y", "wrist_Y");
    write_text(path, bad);
    assert_int_equal(ht_keypoints_csv_read(path, kp, 2, &count, err, sizeof err),
                     HT_ERR_FORMAT);
    assert_non_null(strstr(err, "column 3: header says 'wrist_Y', expected 'wrist_y'"));
    free(bad);
    /* row 1 value 4 is 63 + 3 = 66 * 0.5 = 33: column 5 (thumb_cmc_x) */
    bad = replace(good, ",33,", ",3e3q,");
    write_text(path, bad);
    assert_int_equal(ht_keypoints_csv_read(path, kp, 2, &count, err, sizeof err),
                     HT_ERR_FORMAT);
    assert_non_null(strstr(err, "line 3, column 5 (thumb_cmc_x): '3e3q' is not a number"));
    free(bad);
    free(good);
}

static void test_csv_count_and_capacity_contract(void **state)
{
    fixture *f = *state;
    char err[256];
    const char *path = in_dir(f, "poses.csv");
    char *t = poses_text(5);
    write_text(path, t);
    free(t);
    size_t count = 0;
    assert_int_equal(ht_poses_csv_read(path, NULL, 0, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, 5);

    ht_pose p[5];
    memset(p, 0x7f, sizeof p);
    ht_pose untouched = p[3];
    count = 0;
    assert_int_equal(ht_poses_csv_read(path, p, 3, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, 5);
    assert_true(p[2].p[0] == 200.25);
    assert_memory_equal(&p[3], &untouched, sizeof untouched);

    ht_pose big[8];
    assert_int_equal(ht_poses_csv_read(path, big, 8, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, 5);
    assert_true(big[4].p[25] == 425.25);

    assert_int_equal(ht_poses_csv_read(path, p, 3, NULL, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_poses_csv_read(path, NULL, 3, &count, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(ht_poses_csv_read(NULL, p, 3, &count, err, sizeof err),
                     HT_ERR_INVALID_ARG);

    /* the same for keypoints */
    double kp[4 * 63];
    for (int i = 0; i < 4 * 63; i++)
        kp[i] = i;
    const char *kpath = in_dir(f, "keypoints.csv");
    assert_int_equal(ht_keypoints_csv_write(kpath, kp, 4, err, sizeof err), HT_OK);
    assert_int_equal(ht_keypoints_csv_read(kpath, NULL, 0, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, 4);
    double small[63 + 1];
    small[63] = -7;
    assert_int_equal(ht_keypoints_csv_read(kpath, small, 1, &count, err, sizeof err), HT_OK);
    assert_int_equal(count, 4);
    assert_true(small[62] == 62);
    assert_true(small[63] == -7);
    assert_int_equal(ht_keypoints_csv_read(kpath, NULL, 1, &count, err, sizeof err),
                     HT_ERR_INVALID_ARG);
}

static void test_csv_writers_refuse_what_cannot_be_read_back(void **state)
{
    fixture *f = *state;
    char err[256];
    const char *path = in_dir(f, "poses.csv");
    ht_pose p[3];
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < HT_POSE_DOF; k++)
            p[i].p[k] = 0.5 * k;
    p[2].p[HT_INDEX_PIP_FLEX] = NAN;
    assert_int_equal(ht_poses_csv_write(path, p, 3, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_non_null(strstr(err, "row 2, index_pip_flex"));
    p[2].p[HT_INDEX_PIP_FLEX] = INFINITY;
    assert_int_equal(ht_poses_csv_write(path, p, 3, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_poses_csv_write(NULL, p, 3, err, sizeof err), HT_ERR_INVALID_ARG);
    assert_int_equal(ht_poses_csv_write(path, NULL, 3, err, sizeof err), HT_ERR_INVALID_ARG);
    double kp[63] = {0};
    kp[3 * HT_KP_MIDDLE_PIP + 1] = -INFINITY;
    assert_int_equal(ht_keypoints_csv_write(path, kp, 1, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_non_null(strstr(err, "row 0, middle_pip_y"));
    assert_int_equal(ht_keypoints_csv_write(path, NULL, 1, err, sizeof err),
                     HT_ERR_INVALID_ARG);
    assert_int_equal(count_entries(f->dir), 0);
}

/* ------------------------------------------------------------------------ */
/* Sequence folder                                                          */
/* ------------------------------------------------------------------------ */

static void test_sequence_layout_and_frame_count(void **state)
{
    fixture *f = *state;
    char err[256], path[1024], want[1024];
    char seq[600];
    snprintf(seq, sizeof seq, "%s/seq", f->dir);
    size_t n = 9;
    assert_int_equal(io_sequence_count_frames(seq, &n, err, sizeof err), HT_ERR_IO);
    assert_int_equal(n, 0);
    assert_int_equal(io_sequence_create(seq, err, sizeof err), HT_OK);
    assert_int_equal(io_sequence_create(seq, err, sizeof err), HT_OK); /* again */
    assert_int_equal(io_sequence_count_frames(seq, &n, err, sizeof err), HT_OK);
    assert_int_equal(n, 0);

    const uint16_t d[4] = {500, 0, 501, 502};
    for (size_t i = 0; i < 3; i++) {
        assert_int_equal(io_sequence_frame_path(path, sizeof path, seq, i, err, sizeof err),
                         HT_OK);
        assert_int_equal(ht_depth_png_write(path, d, 2, 2, err, sizeof err), HT_OK);
    }
    snprintf(want, sizeof want, "%s/depth/000002.png", seq);
    assert_string_equal(path, want);
    /* a gap ends the sequence */
    assert_int_equal(io_sequence_frame_path(path, sizeof path, seq, 4, err, sizeof err), HT_OK);
    assert_int_equal(ht_depth_png_write(path, d, 2, 2, err, sizeof err), HT_OK);
    assert_int_equal(io_sequence_count_frames(seq, &n, err, sizeof err), HT_OK);
    assert_int_equal(n, 3);

    char small[8];
    assert_int_equal(io_sequence_frame_path(small, sizeof small, seq, 0, err, sizeof err),
                     HT_ERR_SIZE);
    assert_int_equal(io_path_join(path, sizeof path, "a/", "b", err, sizeof err), HT_OK);
    assert_string_equal(path, "a/b");
    assert_int_equal(io_path_join(path, sizeof path, "a", "b", err, sizeof err), HT_OK);
    assert_string_equal(path, "a/b");

    /* a file where the folder should be */
    char file[700];
    snprintf(file, sizeof file, "%s/plain", f->dir);
    write_text(file, "x");
    assert_int_equal(io_sequence_create(file, err, sizeof err), HT_ERR_IO);
    assert_non_null(strstr(err, "a file is in the way"));
    assert_int_equal(io_sequence_create(NULL, err, sizeof err), HT_ERR_INVALID_ARG);
}

/* ---- depth formats (src/depth_format.c) ---------------------------------- */

/* A .npy file: version `major`, a dict header as numpy writes it (padded
 * with spaces, ending in a newline), then `nbytes` of data. */
static void write_npy(const char *path, int major, const char *descr, const char *fortran,
                      const char *shape, const void *data, size_t nbytes)
{
    char dict[256];
    snprintf(dict, sizeof dict, "{'descr': '%s', 'fortran_order': %s, 'shape': %s, }", descr,
             fortran, shape);
    const size_t pre = major == 1 ? 10 : 12;
    size_t hlen = strlen(dict) + 1;
    while ((pre + hlen) % 64)
        hlen++;
    unsigned char *buf = calloc(1, pre + hlen + nbytes);
    assert_non_null(buf);
    memcpy(buf, "\x93NUMPY", 6);
    buf[6] = (unsigned char)major;
    buf[7] = 0;
    buf[8] = (unsigned char)(hlen & 0xff);
    buf[9] = (unsigned char)(hlen >> 8);
    memset(buf + pre, ' ', hlen);
    memcpy(buf + pre, dict, strlen(dict));
    buf[pre + hlen - 1] = '\n';
    if (nbytes)
        memcpy(buf + pre + hlen, data, nbytes);
    write_all(path, buf, pre + hlen + nbytes);
    free(buf);
}

/* Stored units times depth_scale_mm, to the nearest mm (ties to even, as
 * lrint in the default rounding mode); under 0.5 mm is no data; over 65535
 * saturates. */
static void test_depth_png_units_scale_to_mm(void **state)
{
    fixture *f = *state;
    char err[512];
    const uint16_t units[8] = {0, 8, 4000, 4004, 65535, 3, 4, 12};
    const char *path = in_dir(f, "units.png");
    assert_int_equal(HT_OK, ht_depth_png_write(path, units, 8, 1, err, sizeof err));
    ht_depth_format fmt;
    ht_depth_format_default(&fmt);
    assert_int_equal(HT_DEPTH_GRAY16, fmt.encoding);
    assert_true(fmt.scale_mm == 1.0 && fmt.min_mm == 0 && fmt.max_mm == 0);
    uint16_t mm[8];
    assert_int_equal(HT_OK, ht_depth_read(path, &fmt, mm, 8, 1, err, sizeof err));
    assert_memory_equal(mm, units, sizeof mm); /* mm stays mm */
    assert_int_equal(HT_OK, ht_depth_read(path, NULL, mm, 8, 1, err, sizeof err));
    assert_memory_equal(mm, units, sizeof mm);
    fmt.scale_mm = 0.125; /* RealSense raw: 8 units a mm */
    assert_int_equal(HT_OK, ht_depth_read(path, &fmt, mm, 8, 1, err, sizeof err));
    assert_int_equal(mm[0], 0);
    assert_int_equal(mm[1], 1);
    assert_int_equal(mm[2], 500);
    assert_int_equal(mm[3], 500);  /* 500.5: ties to even */
    assert_int_equal(mm[4], 8192); /* 8191.875 */
    assert_int_equal(mm[5], 0);    /* 0.375 mm: no data */
    assert_int_equal(mm[6], 0);    /* 0.5 mm rounds to 0 (even): no data */
    assert_int_equal(mm[7], 2);    /* 1.5 -> 2 (even) */
    fmt.scale_mm = 2.0;
    assert_int_equal(HT_OK, ht_depth_read(path, &fmt, mm, 8, 1, err, sizeof err));
    assert_int_equal(mm[2], 8000);
    assert_int_equal(mm[4], 65535); /* 131070 mm saturates */
    int w = 0, h = 0;
    assert_int_equal(HT_OK, ht_depth_size(path, &fmt, &w, &h, err, sizeof err));
    assert_true(w == 8 && h == 1);
}

/* The NYU hand dataset's PNGs: 8-bit RGB, depth = 256 G + B, R ignored. */
static void test_depth_nyu_rgb_png_unpacks_green_and_blue(void **state)
{
    fixture *f = *state;
    char err[512];
    const unsigned char rgb[2 * 3 * 2] = {7, 0x12, 0x34, 200, 0x00, 0x01, /* row 0 */
                                          0, 0xff, 0xff, 9, 0x03, 0xe8}; /* row 1 */
    const char *path = in_dir(f, "nyu.png");
    write_raw_png(path, 2, 2, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, rgb, 6);
    ht_depth_format fmt;
    ht_depth_format_default(&fmt);
    fmt.encoding = HT_DEPTH_NYU_RGB;
    uint16_t mm[4];
    assert_int_equal(HT_OK, ht_depth_read(path, &fmt, mm, 2, 2, err, sizeof err));
    assert_int_equal(mm[0], 0x1234);
    assert_int_equal(mm[1], 1);
    assert_int_equal(mm[2], 65535);
    assert_int_equal(mm[3], 1000);
    /* read as gray16 it is refused, and the message says what to set */
    fmt.encoding = HT_DEPTH_GRAY16;
    assert_int_equal(HT_ERR_FORMAT, ht_depth_read(path, &fmt, mm, 2, 2, err, sizeof err));
    assert_non_null(strstr(err, "nyu_rgb"));
    /* and a gray16 PNG read as NYU RGB */
    const uint16_t g[4] = {1, 2, 3, 4};
    const char *gpath = in_dir(f, "gray.png");
    assert_int_equal(HT_OK, ht_depth_png_write(gpath, g, 2, 2, err, sizeof err));
    fmt.encoding = HT_DEPTH_NYU_RGB;
    assert_int_equal(HT_ERR_FORMAT, ht_depth_read(gpath, &fmt, mm, 2, 2, err, sizeof err));
    assert_non_null(strstr(err, "expected 8-bit RGB"));
    assert_int_equal(HT_ERR_SIZE, ht_depth_read(path, &fmt, mm, 1, 4, err, sizeof err));
    int w = 0, h = 0;
    assert_int_equal(HT_OK, ht_depth_size(path, &fmt, &w, &h, err, sizeof err));
    assert_true(w == 2 && h == 2);
}

/* .npy frames: uint16 units and float32/float64 values (here metres, with
 * depth_scale_mm 1000), NaN, infinities and negatives as no data; headers
 * of format 1.0 and 2.0; what numpy can write that is not a depth frame is
 * refused by name. */
static void test_depth_npy_frames_read_exactly(void **state)
{
    fixture *f = *state;
    char err[512];
    uint16_t mm[6];
    ht_depth_format fmt;
    ht_depth_format_default(&fmt);
    const char *path = in_dir(f, "d.npy");
    const uint16_t u[6] = {0, 1, 450, 65535, 1000, 7};
    write_npy(path, 1, "<u2", "False", "(2, 3)", u, sizeof u);
    assert_int_equal(HT_OK, ht_depth_read(path, &fmt, mm, 3, 2, err, sizeof err));
    assert_memory_equal(mm, u, sizeof mm);
    int w = 0, h = 0;
    assert_int_equal(HT_OK, ht_depth_size(path, &fmt, &w, &h, err, sizeof err));
    assert_true(w == 3 && h == 2);
    const float m4[6] = {0.5f, NAN, -1.0f, INFINITY, 0.25f, 0.0004f};
    write_npy(path, 1, "<f4", "False", "(2, 3)", m4, sizeof m4);
    fmt.scale_mm = 1000.0;
    assert_int_equal(HT_OK, ht_depth_read(path, &fmt, mm, 3, 2, err, sizeof err));
    const uint16_t want4[6] = {500, 0, 0, 0, 250, 0}; /* 0.4 mm: no data */
    assert_memory_equal(mm, want4, sizeof mm);
    const double m8[6] = {1.0, 0.75, 70.0, -INFINITY, 0.0, 0.1234};
    write_npy(path, 2, "<f8", "False", "(2, 3)", m8, sizeof m8);
    assert_int_equal(HT_OK, ht_depth_read(path, &fmt, mm, 3, 2, err, sizeof err));
    const uint16_t want8[6] = {1000, 750, 65535, 0, 0, 123};
    assert_memory_equal(mm, want8, sizeof mm);
    /* refused */
    fmt.scale_mm = 1.0;
    const struct {
        const char *descr, *fortran, *shape;
        size_t bytes;
        ht_status s;
        const char *needle;
    } bad[] = {
        {">u2", "False", "(2, 3)", 12, HT_ERR_FORMAT, "little-endian"},
        {"<i4", "False", "(2, 3)", 24, HT_ERR_FORMAT, "uint16, float32 or float64"},
        {"<u2", "True", "(2, 3)", 12, HT_ERR_FORMAT, "Fortran"},
        {"<u2", "False", "(2, 3, 1)", 12, HT_ERR_FORMAT, "2-D"},
        {"<u2", "False", "(6,)", 12, HT_ERR_FORMAT, "2-D"},
        {"<u2", "False", "(3, 2)", 12, HT_ERR_SIZE, "caller expects 3x2"},
        {"<u2", "False", "(2, 3)", 11, HT_ERR_FORMAT, "truncated"},
        {"<u2", "False", "(2, 3)", 14, HT_ERR_FORMAT, "data after"},
    };
    unsigned char zeros[32] = {0};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        write_npy(path, 1, bad[i].descr, bad[i].fortran, bad[i].shape, zeros, bad[i].bytes);
        ht_status s = ht_depth_read(path, &fmt, mm, 3, 2, err, sizeof err);
        if (s != bad[i].s || !strstr(err, bad[i].needle))
            fail_msg("case %zu: %s '%s', expected %s '%s'", i, ht_status_name(s), err,
                     ht_status_name(bad[i].s), bad[i].needle);
    }
    write_all(path, "\x93NUMPX....", 10);
    assert_int_equal(HT_ERR_FORMAT, ht_depth_read(path, &fmt, mm, 3, 2, err, sizeof err));
    assert_non_null(strstr(err, "not a NumPy"));
    fmt.encoding = HT_DEPTH_NYU_RGB;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_read(path, &fmt, mm, 3, 2, err, sizeof err));
    assert_int_equal(HT_ERR_IO, ht_depth_read(in_dir(f, "none.npy"), NULL, mm, 3, 2, err,
                                              sizeof err));
}

/* camera.json's depth keys, and the format's own check. */
static void test_depth_format_json_keys_and_checks(void **state)
{
    fixture *f = *state;
    char err[512];
    const char *path = in_dir(f, "camera.json");
    ht_depth_format fmt;
    ht_depth_format_default(&fmt);
    write_text(path, "{\"width\":640,\"height\":480,\"fx\":476,\"fy\":476,\"cx\":313,\"cy\":242,"
                     "\"depth_scale_mm\":0.125,\"depth_min_mm\":200,\"depth_max_mm\":1500}");
    assert_int_equal(HT_OK, ht_depth_format_read_json(path, &fmt, err, sizeof err));
    assert_true(fmt.scale_mm == 0.125 && fmt.min_mm == 200 && fmt.max_mm == 1500);
    assert_int_equal(HT_DEPTH_GRAY16, fmt.encoding);
    write_text(path, "{\"width\":640,\"depth_format\":\"nyu_rgb\"}");
    assert_int_equal(HT_OK, ht_depth_format_read_json(path, &fmt, err, sizeof err));
    assert_int_equal(HT_DEPTH_NYU_RGB, fmt.encoding);
    assert_true(fmt.scale_mm == 0.125); /* absent keys keep their values */
    const struct {
        const char *text, *needle;
    } bad[] = {
        {"{\"depth_scale_mm\":\"0.125\"}", "must be a number"},
        {"{\"depth_scale_mm\":0}", "depth_scale_mm is 0"},
        {"{\"depth_scale_mm\":-8}", "depth_scale_mm"},
        {"{\"depth_scale_mm\":1e9}", "depth_scale_mm"},
        {"{\"depth_min_mm\":900,\"depth_max_mm\":100}", "not a range"},
        {"{\"depth_min_mm\":-1}", "not a range"},
        {"{\"depth_format\":\"rgb\"}", "gray16"},
        {"{\"depth_format\":3}", "gray16"},
        {"[1, 2]", "expected a JSON object"},
        {"{", "not valid JSON (line 1"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        ht_depth_format_default(&fmt);
        write_text(path, bad[i].text);
        ht_status s = ht_depth_format_read_json(path, &fmt, err, sizeof err);
        if (s != HT_ERR_FORMAT || !strstr(err, bad[i].needle))
            fail_msg("'%s': %s '%s'", bad[i].text, ht_status_name(s), err);
        assert_true(fmt.scale_mm == 1.0); /* untouched on failure */
    }
    assert_int_equal(HT_ERR_IO,
                     ht_depth_format_read_json(in_dir(f, "no.json"), &fmt, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_format_read_json(NULL, &fmt, err, sizeof err));
    ht_depth_format_default(&fmt);
    fmt.scale_mm = NAN;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_format_check(&fmt, err, sizeof err));
    ht_depth_format_default(&fmt);
    fmt.encoding = (ht_depth_encoding)7;
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_format_check(&fmt, err, sizeof err));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_format_check(NULL, err, sizeof err));
    uint16_t d[4];
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_read(path, &fmt, d, 2, 2, err, sizeof err));
    ht_depth_encoding e;
    assert_int_equal(HT_OK, ht_depth_encoding_from_name("nyu_rgb", &e));
    assert_int_equal(HT_DEPTH_NYU_RGB, e);
    assert_int_equal(HT_ERR_INVALID_ARG, ht_depth_encoding_from_name("NYU", &e));
    assert_string_equal("gray16", ht_depth_encoding_name(HT_DEPTH_GRAY16));
    assert_string_equal("unknown", ht_depth_encoding_name((ht_depth_encoding)9));
}

/* The presets: valid cameras, the numbers of their sources, an unknown name
 * refused. */
static void test_camera_presets(void **state)
{
    (void)state;
    char err[256];
    int n = 0;
    for (; ht_camera_preset_name(n); n++) {
        ht_camera c;
        ht_depth_format fmt;
        assert_int_equal(HT_OK, ht_camera_preset(ht_camera_preset_name(n), &c, &fmt, err,
                                                 sizeof err));
        assert_int_equal(HT_OK, ht_camera_check(&c, err, sizeof err));
        assert_int_equal(HT_OK, ht_depth_format_check(&fmt, err, sizeof err));
        assert_true(fmt.min_mm > 0 && fmt.max_mm > fmt.min_mm);
    }
    assert_int_equal(5, n);
    assert_null(ht_camera_preset_name(-1));
    ht_camera c;
    ht_depth_format fmt;
    assert_int_equal(HT_OK, ht_camera_preset("sr305", &c, &fmt, err, sizeof err));
    assert_true(c.width == 640 && c.height == 480 && c.fx == 476.0068054199219 &&
                c.cx == 313.6830139 && c.cy == 242.7547302);
    assert_true(fmt.scale_mm == 0.12498664727900177 && fmt.encoding == HT_DEPTH_GRAY16);
    assert_int_equal(HT_OK, ht_camera_preset("kinect1", &c, &fmt, err, sizeof err));
    assert_true(c.fx == 588.03 && c.fy == 587.07 && c.cx == 320 && c.cy == 240);
    assert_int_equal(HT_DEPTH_NYU_RGB, fmt.encoding);
    assert_int_equal(HT_OK, ht_camera_preset("paper", &c, NULL, err, sizeof err));
    ht_camera d;
    ht_camera_default(&d);
    assert_memory_equal(&c, &d, sizeof c);
    assert_int_equal(HT_ERR_INVALID_ARG, ht_camera_preset("d415", &c, &fmt, err, sizeof err));
    assert_non_null(strstr(err, "sr305"));
    assert_int_equal(HT_ERR_INVALID_ARG, ht_camera_preset(NULL, &c, &fmt, err, sizeof err));
}

#define T(fn) cmocka_unit_test_setup_teardown(fn, setup, teardown)

int main(void)
{
    const struct CMUnitTest tests[] = {
        T(test_png_roundtrip_is_exact_at_odd_sizes),
        T(test_depth_png_units_scale_to_mm),
        T(test_depth_nyu_rgb_png_unpacks_green_and_blue),
        T(test_depth_npy_frames_read_exactly),
        T(test_depth_format_json_keys_and_checks),
        T(test_camera_presets),
        T(test_png_samples_are_big_endian_in_the_file),
        T(test_png_interlaced_16bit_gray_reads),
        T(test_png_missing_file_is_io_error_with_reason),
        T(test_png_empty_and_garbage_are_format_errors),
        T(test_png_truncated_or_corrupted_is_format_error),
        T(test_png_damage_behind_valid_crcs_never_crashes),
        T(test_png_other_color_types_are_format_errors),
        T(test_png_wrong_size_is_size_error),
        T(test_png_over_the_side_limit_is_size_error),
        T(test_png_misuse_gets_exact_statuses),
        T(test_atomic_abort_leaves_nothing_and_keeps_old_file),
        T(test_failed_writes_leave_no_file_and_keep_old_one),
        T(test_camera_json_roundtrip_is_exact),
        T(test_camera_json_rejects_bad_files),
        T(test_camera_json_write_refuses_bad_camera),
        T(test_poses_csv_roundtrip_is_bit_exact),
        T(test_keypoints_csv_roundtrip_is_bit_exact),
        T(test_poses_csv_reads_hand_written_text),
        T(test_poses_csv_rejects_bad_text_naming_line_and_column),
        T(test_keypoints_csv_rejects_bad_text),
        T(test_csv_count_and_capacity_contract),
        T(test_csv_writers_refuse_what_cannot_be_read_back),
        T(test_sequence_layout_and_frame_count),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
