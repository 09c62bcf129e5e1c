/* Sequences on disk: camera.json (cJSON), poses.csv and keypoints.csv, and
 * the folder layout (see sequence.h).
 *
 * CSV numbers are written with %.17g and read with strtod, which round-trips
 * every finite double bit for bit. Both run under the "C" numeric locale of
 * the calling thread only (uselocale), so a host program that set a locale
 * with a decimal comma neither breaks the files nor sees its locale change. */
#include "sequence.h"

#include <ctype.h>
#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

#include <cJSON.h>

#include "image_io.h"
#include "util.h"

/* ------------------------------------------------------------------------ */
/* Paths and folders                                                        */
/* ------------------------------------------------------------------------ */

ht_status io_path_join(char *buf, size_t len, const char *dir, const char *name,
                       char *err, size_t err_len)
{
    if (!buf || len == 0 || !dir || !name)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "path buffer, folder or name is NULL");
    size_t dl = strlen(dir);
    const char *sep = (dl > 0 && dir[dl - 1] == '/') ? "" : "/";
    int n = snprintf(buf, len, "%s%s%s", dir, sep, name);
    if (n < 0 || (size_t)n >= len)
        return ht_fail(err, err_len, HT_ERR_SIZE, "path %s/%s is longer than %zu bytes", dir,
                       name, len - 1);
    return HT_OK;
}

ht_status io_sequence_frame_path(char *buf, size_t len, const char *dir, size_t frame,
                                 char *err, size_t err_len)
{
    char name[64];
    snprintf(name, sizeof name, IO_SEQ_DEPTH_DIR "/%06zu.png", frame);
    return io_path_join(buf, len, dir, name, err, err_len);
}

static ht_status make_dir(const char *path, char *err, size_t err_len)
{
    char eb[128];
    struct stat st;
    if (mkdir(path, 0777) == 0)
        return HT_OK;
    int e = errno;
    if (e == EEXIST && stat(path, &st) == 0) {
        if (S_ISDIR(st.st_mode))
            return HT_OK;
        return ht_fail(err, err_len, HT_ERR_IO, "cannot make folder %s: a file is in the way",
                       path);
    }
    return ht_fail(err, err_len, HT_ERR_IO, "cannot make folder %s: %s", path,
                   ht_strerror(e, eb, sizeof eb));
}

ht_status io_sequence_create(const char *dir, char *err, size_t err_len)
{
    char path[4096];
    if (!dir || !*dir)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "sequence folder is NULL or empty");
    ht_status s = make_dir(dir, err, err_len);
    if (s == HT_OK)
        s = io_path_join(path, sizeof path, dir, IO_SEQ_DEPTH_DIR, err, err_len);
    if (s == HT_OK)
        s = make_dir(path, err, err_len);
    return s;
}

ht_status io_sequence_count_frames(const char *dir, size_t *count, char *err,
                                   size_t err_len)
{
    char eb[128], path[4096];
    struct stat st;
    if (count)
        *count = 0;
    if (!dir || !count)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "sequence folder or count is NULL");
    ht_status s = io_path_join(path, sizeof path, dir, IO_SEQ_DEPTH_DIR, err, err_len);
    if (s != HT_OK)
        return s;
    if (stat(path, &st) != 0)
        return ht_fail(err, err_len, HT_ERR_IO, "cannot open %s: %s", path,
                       ht_strerror(errno, eb, sizeof eb));
    if (!S_ISDIR(st.st_mode))
        return ht_fail(err, err_len, HT_ERR_IO, "%s is not a folder", path);
    size_t n = 0;
    for (;;) {
        s = io_sequence_frame_path(path, sizeof path, dir, n, err, err_len);
        if (s != HT_OK)
            return s;
        if (stat(path, &st) != 0)
            break;
        n++;
    }
    *count = n;
    return HT_OK;
}

/* ------------------------------------------------------------------------ */
/* camera.json                                                              */
/* ------------------------------------------------------------------------ */

/* camera.json is a handful of bytes; anything this big is not one. */
#define CAMERA_JSON_MAX_BYTES (1u << 20)

ht_status io_json_load(const char *path, const char *what, cJSON **out, char *err,
                       size_t err_len)
{
    char eb[128];
    *out = NULL;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return ht_fail(err, err_len, HT_ERR_IO, "cannot open %s: %s", path,
                       ht_strerror(errno, eb, sizeof eb));
    char *text = malloc(CAMERA_JSON_MAX_BYTES + 1);
    if (!text) {
        fclose(fp);
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory reading %s", path);
    }
    errno = 0;
    size_t n = fread(text, 1, CAMERA_JSON_MAX_BYTES + 1, fp);
    int read_errno = ferror(fp) ? (errno ? errno : EIO) : 0;
    fclose(fp);
    ht_status s = HT_OK;
    cJSON *root = NULL;
    if (read_errno) {
        s = ht_fail(err, err_len, HT_ERR_IO, "cannot read %s: %s", path,
                    ht_strerror(read_errno, eb, sizeof eb));
        goto done;
    }
    if (n > CAMERA_JSON_MAX_BYTES) {
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: larger than %u bytes, not a %s",
                    path, CAMERA_JSON_MAX_BYTES, what);
        goto done;
    }
    if (n == 0) {
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: the file is empty, expected a JSON object",
                    path);
        goto done;
    }

    const char *end = NULL;
    root = cJSON_ParseWithLengthOpts(text, n, &end, 0);
    if (!root) {
        /* end points at the failure; cJSON_GetErrorPtr() is a global, so
         * it is not used here. */
        size_t at = (end && end >= text && end <= text + n) ? (size_t)(end - text) : 0;
        size_t line = 1, col = 1;
        for (size_t i = 0; i < at; i++) {
            if (text[i] == '\n') {
                line++;
                col = 1;
            } else {
                col++;
            }
        }
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: not valid JSON (line %zu, column %zu)",
                    path, line, col);
        goto done;
    }
    if (!cJSON_IsObject(root)) {
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: expected a JSON object (a %s)", path, what);
        cJSON_Delete(root);
        root = NULL;
    }
done:
    free(text);
    *out = root;
    return s;
}

ht_status ht_camera_read_json(const char *path, ht_camera *cam, char *err, size_t err_len)
{
    static const char *const keys[6] = {"width", "height", "fx", "fy", "cx", "cy"};
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "camera.json path is NULL");
    if (!cam)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "camera is NULL");
    cJSON *root = NULL;
    ht_status s = io_json_load(path, "camera file with width, height, fx, fy, cx, cy", &root,
                               err, err_len);
    if (s != HT_OK)
        return s;
    double v[6];
    for (int i = 0; i < 6; i++) {
        const cJSON *item = cJSON_GetObjectItemCaseSensitive(root, keys[i]);
        if (!item) {
            s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: missing key \"%s\"", path, keys[i]);
            goto done;
        }
        if (!cJSON_IsNumber(item)) {
            s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: \"%s\" must be a number", path,
                        keys[i]);
            goto done;
        }
        v[i] = item->valuedouble;
    }
    for (int i = 0; i < 2; i++) {
        if (!(v[i] >= 1 && v[i] <= HT_MAX_IMAGE_SIDE) || v[i] != floor(v[i])) {
            s = ht_fail(err, err_len, HT_ERR_FORMAT,
                        "%s: \"%s\" is %g, expected a whole number in 1..%d", path, keys[i],
                        v[i], HT_MAX_IMAGE_SIDE);
            goto done;
        }
    }
    ht_camera c = {(int)v[0], (int)v[1], v[2], v[3], v[4], v[5]};
    char why[160];
    if (ht_camera_check(&c, why, sizeof why) != HT_OK) {
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: %s", path, why);
        goto done;
    }
    *cam = c;
done:
    cJSON_Delete(root);
    return s;
}

ht_status ht_camera_write_json(const char *path, const ht_camera *cam, char *err,
                               size_t err_len)
{
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "camera.json path is NULL");
    ht_status s = ht_camera_check(cam, err, err_len);
    if (s != HT_OK)
        return s;

    cJSON *root = cJSON_CreateObject();
    char *text = NULL;
    if (!root || !cJSON_AddNumberToObject(root, "width", cam->width) ||
        !cJSON_AddNumberToObject(root, "height", cam->height) ||
        !cJSON_AddNumberToObject(root, "fx", cam->fx) ||
        !cJSON_AddNumberToObject(root, "fy", cam->fy) ||
        !cJSON_AddNumberToObject(root, "cx", cam->cx) ||
        !cJSON_AddNumberToObject(root, "cy", cam->cy) || !(text = cJSON_Print(root))) {
        cJSON_Delete(root);
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory writing %s", path);
    }
    cJSON_Delete(root);
    io_atomic f;
    s = io_atomic_open(&f, path, err, err_len);
    if (s == HT_OK) {
        fputs(text, f.fp);
        fputc('\n', f.fp);
        s = io_atomic_commit(&f, err, err_len);
    }
    cJSON_free(text);
    return s;
}

/* ------------------------------------------------------------------------ */
/* CSV: a header of names, then "frame,v1,...,vN" rows                      */
/* ------------------------------------------------------------------------ */

#define CSV_MAX_COLS (HT_NUM_KEYPOINTS * 3)

typedef struct csv_table {
    const char *what;  /* "poses" or "keypoints", for messages */
    int ncols;         /* values after the frame number */
    void (*col_name)(int i, char *buf, size_t len);
} csv_table;

static void pose_col_name(int i, char *buf, size_t len)
{
    snprintf(buf, len, "%s", ht_pose_param_name(i));
}

static void keypoint_col_name(int i, char *buf, size_t len)
{
    snprintf(buf, len, "%s_%c", ht_keypoint_name(i / 3), "xyz"[i % 3]);
}

static const csv_table poses_table = {"poses", HT_POSE_DOF, pose_col_name};
static const csv_table keypoints_table = {"keypoints", HT_NUM_KEYPOINTS * 3,
                                          keypoint_col_name};

/* Switches the calling thread to the "C" numeric locale; *old receives the
 * previous one for c_locale_end(). */
static ht_status c_locale_begin(locale_t *c_loc, locale_t *old)
{
    *c_loc = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0);
    if (*c_loc == (locale_t)0)
        return HT_ERR_NO_MEMORY;
    *old = uselocale(*c_loc);
    return HT_OK;
}

static void c_locale_end(locale_t c_loc, locale_t old)
{
    uselocale(old);
    freelocale(c_loc);
}

/* Reads one line without its "\n" or "\r\n" into buf (IO_CSV_MAX_LINE).
 * Returns 1 for a line, 0 at end of file, -1 when too long, -2 for a NUL
 * byte, -3 on a read error. */
static int read_line(FILE *fp, char *buf, size_t *len_out)
{
    size_t len = 0;
    int ch;
    while ((ch = getc(fp)) != EOF) {
        if (ch == '\n')
            break;
        if (ch == '\0')
            return -2;
        if (len + 1 >= IO_CSV_MAX_LINE)
            return -1;
        buf[len++] = (char)ch;
    }
    if (ch == EOF) {
        if (ferror(fp))
            return -3;
        if (len == 0)
            return 0;
    }
    if (len > 0 && buf[len - 1] == '\r')
        len--;
    buf[len] = '\0';
    *len_out = len;
    return 1;
}

/* Splits buf at commas in place; returns the field count (at most max,
 * max + 1 meaning "more than max"). */
static int split_fields(char *buf, char **fields, int max)
{
    int n = 0;
    char *p = buf;
    for (;;) {
        if (n == max)
            return max + 1;
        fields[n++] = p;
        char *comma = strchr(p, ',');
        if (!comma)
            return n;
        *comma = '\0';
        p = comma + 1;
    }
}

static ht_status check_header(const csv_table *t, char *line, const char *path, char *err,
                              size_t err_len)
{
    char *fields[CSV_MAX_COLS + 2];
    char want[64];
    /* A UTF-8 byte order mark, as spreadsheet programs write, is not part of
     * the first name. */
    if ((unsigned char)line[0] == 0xef && (unsigned char)line[1] == 0xbb &&
        (unsigned char)line[2] == 0xbf)
        line += 3;
    int n = split_fields(line, fields, t->ncols + 1);
    if (n != t->ncols + 1)
        return ht_fail(err, err_len, HT_ERR_FORMAT,
                       "%s line 1: the header has %s%d columns, expected %d (frame and the "
                       "%d %s names)",
                       path, n > t->ncols + 1 ? "more than " : "",
                       n > t->ncols + 1 ? t->ncols + 1 : n, t->ncols + 1, t->ncols, t->what);
    for (int i = 0; i < n; i++) {
        if (i == 0)
            snprintf(want, sizeof want, "frame");
        else
            t->col_name(i - 1, want, sizeof want);
        if (strcmp(fields[i], want) != 0)
            return ht_fail(err, err_len, HT_ERR_FORMAT,
                           "%s line 1, column %d: header says '%.40s', expected '%s'", path,
                           i + 1, fields[i], want);
    }
    return HT_OK;
}

/* frame: the frame the row must have; SIZE_MAX: any (the first row of a
 * file read with a first frame), which goes to *got_frame. */
static ht_status parse_row(const csv_table *t, char *line, size_t line_no, size_t frame,
                           size_t *got_frame, double *vals, const char *path, char *err,
                           size_t err_len)
{
    char *fields[CSV_MAX_COLS + 2];
    char name[64];
    int n = split_fields(line, fields, t->ncols + 1);
    if (n != t->ncols + 1)
        return ht_fail(err, err_len, HT_ERR_FORMAT, "%s line %zu: %s%d columns, expected %d",
                       path, line_no, n > t->ncols + 1 ? "more than " : "",
                       n > t->ncols + 1 ? t->ncols + 1 : n, t->ncols + 1);

    /* frame: plain decimal digits, equal to the row index */
    const char *f = fields[0];
    size_t got = 0;
    int ok = *f != '\0';
    for (const char *p = f; *p && ok; p++) {
        if (*p < '0' || *p > '9' || got > (SIZE_MAX - 9) / 10)
            ok = 0;
        else
            got = got * 10 + (size_t)(*p - '0');
    }
    if (!ok)
        return ht_fail(err, err_len, HT_ERR_FORMAT,
                       "%s line %zu, column 1 (frame): '%.40s' is not a frame number", path,
                       line_no, f);
    if (frame == 0 && line_no == 2 && got != 0)
        return ht_fail(err, err_len, HT_ERR_FORMAT,
                       "%s line 2: frame is %zu, expected 0 (frames are 0, 1, 2, ... in "
                       "order; a file that starts at frame %zu, as httrack track --frames "
                       "%zu:... writes, is read with ht_%s_csv_read_frames())",
                       path, got, got, got, t->what);
    if (frame != SIZE_MAX && got != frame)
        return ht_fail(err, err_len, HT_ERR_FORMAT,
                       "%s line %zu: frame is %zu, expected %zu (frames are consecutive, in "
                       "order)",
                       path, line_no, got, frame);
    *got_frame = got;

    for (int i = 0; i < t->ncols; i++) {
        const char *s = fields[i + 1];
        char *end = NULL;
        double v = 0;
        /* strtod skips leading blanks and stops early; the whole field must
         * be the number. */
        if (*s != '\0' && !isspace((unsigned char)*s))
            v = strtod(s, &end);
        if (!end || end == s || *end != '\0') {
            t->col_name(i, name, sizeof name);
            return ht_fail(err, err_len, HT_ERR_FORMAT,
                           "%s line %zu, column %d (%s): '%.40s' is not a number", path,
                           line_no, i + 2, name, s);
        }
        if (!isfinite(v)) {
            t->col_name(i, name, sizeof name);
            return ht_fail(err, err_len, HT_ERR_FORMAT,
                           "%s line %zu, column %d (%s): '%.40s' is not finite", path,
                           line_no, i + 2, name, s);
        }
        vals[i] = v;
    }
    return HT_OK;
}

typedef void (*csv_store_fn)(void *dst, size_t row, const double *vals);
typedef void (*csv_load_fn)(const void *src, size_t row, double *vals);

static void pose_store(void *dst, size_t row, const double *vals)
{
    memcpy(((ht_pose *)dst)[row].p, vals, sizeof(double) * HT_POSE_DOF);
}

static void pose_load(const void *src, size_t row, double *vals)
{
    memcpy(vals, ((const ht_pose *)src)[row].p, sizeof(double) * HT_POSE_DOF);
}

static void keypoints_store(void *dst, size_t row, const double *vals)
{
    memcpy((double *)dst + row * HT_NUM_KEYPOINTS * 3, vals,
           sizeof(double) * HT_NUM_KEYPOINTS * 3);
}

static void keypoints_load(const void *src, size_t row, double *vals)
{
    memcpy(vals, (const double *)src + row * HT_NUM_KEYPOINTS * 3,
           sizeof(double) * HT_NUM_KEYPOINTS * 3);
}

/* first NULL: the frames must be 0, 1, 2, ...; else they may start at any
 * frame, which goes to *first (0 for a file without rows). */
static ht_status csv_read(const csv_table *t, const char *path, void *dst, csv_store_fn store,
                          size_t capacity, size_t *count, size_t *first, char *err,
                          size_t err_len)
{
    char eb[128];
    size_t base = 0;
    if (count)
        *count = 0;
    if (first)
        *first = 0;
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "%s.csv path is NULL", t->what);
    if (!count)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "%s count pointer is NULL",
                       t->what);
    if (capacity > 0 && !dst)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "%s buffer is NULL with capacity %zu", t->what, capacity);

    FILE *fp = fopen(path, "rb");
    if (!fp)
        return ht_fail(err, err_len, HT_ERR_IO, "cannot open %s: %s", path,
                       ht_strerror(errno, eb, sizeof eb));
    char *line = malloc(IO_CSV_MAX_LINE);
    locale_t c_loc, old_loc;
    if (!line || c_locale_begin(&c_loc, &old_loc) != HT_OK) {
        free(line);
        fclose(fp);
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory reading %s", path);
    }

    ht_status s = HT_OK;
    size_t line_no = 0, rows = 0, len = 0;
    double vals[CSV_MAX_COLS];
    for (;;) {
        line_no++;
        errno = 0;
        int r = read_line(fp, line, &len);
        if (r == 0) {
            if (line_no == 1)
                s = ht_fail(err, err_len, HT_ERR_FORMAT,
                            "%s: the file is empty, expected a header 'frame,...'", path);
            break;
        }
        if (r == -1) {
            s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s line %zu: longer than %d bytes",
                        path, line_no, IO_CSV_MAX_LINE - 1);
            break;
        }
        if (r == -2) {
            s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s line %zu: contains a NUL byte", path,
                        line_no);
            break;
        }
        if (r == -3) {
            s = ht_fail(err, err_len, HT_ERR_IO, "cannot read %s: %s", path,
                        ht_strerror(errno ? errno : EIO, eb, sizeof eb));
            break;
        }
        if (len == 0) {
            s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s line %zu: empty line", path, line_no);
            break;
        }
        if (line_no == 1) {
            s = check_header(t, line, path, err, err_len);
        } else {
            size_t got = 0;
            s = parse_row(t, line, line_no, rows == 0 && first ? SIZE_MAX : base + rows, &got,
                          vals, path, err, err_len);
            if (rows == 0)
                base = got;
            if (s == HT_OK && rows < capacity)
                store(dst, rows, vals);
            rows++;
        }
        if (s != HT_OK)
            break;
    }
    c_locale_end(c_loc, old_loc);
    free(line);
    fclose(fp);
    if (s == HT_OK) {
        *count = rows;
        if (first)
            *first = base;
    }
    return s;
}

/* The header line, "frame,<names>\n", into buf; its length. */
static size_t table_header(const csv_table *t, char *buf, size_t len)
{
    char name[64];
    size_t n = (size_t)snprintf(buf, len, "frame");
    for (int i = 0; i < t->ncols && n < len; i++) {
        t->col_name(i, name, sizeof name);
        n += (size_t)snprintf(buf + n, len - n, ",%s", name);
    }
    if (n < len)
        n += (size_t)snprintf(buf + n, len - n, "\n");
    return n;
}

/* One row, "<frame>,<v1>,...\n" with %.17g, into buf; its length. */
static size_t table_row(const csv_table *t, size_t frame, const double *vals, char *buf,
                        size_t len)
{
    size_t n = (size_t)snprintf(buf, len, "%zu", frame);
    for (int i = 0; i < t->ncols && n < len; i++)
        n += (size_t)snprintf(buf + n, len - n, ",%.17g", vals[i]);
    if (n < len)
        n += (size_t)snprintf(buf + n, len - n, "\n");
    return n;
}

static const csv_table *table_of(int keypoints)
{
    return keypoints ? &keypoints_table : &poses_table;
}

size_t io_csv_header(int keypoints, char *buf, size_t len)
{
    return table_header(table_of(keypoints), buf, len);
}

size_t io_csv_row(int keypoints, size_t frame, const double *vals, char *buf, size_t len)
{
    return table_row(table_of(keypoints), frame, vals, buf, len);
}

static ht_status csv_write(const csv_table *t, const char *path, const void *src,
                           csv_load_fn load, size_t count, char *err, size_t err_len)
{
    char name[64];
    double vals[CSV_MAX_COLS];
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "%s.csv path is NULL", t->what);
    if (count > 0 && !src)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "%s are NULL with count %zu",
                       t->what, count);
    /* Refuse what could not be read back, before touching the disk. */
    for (size_t r = 0; r < count; r++) {
        load(src, r, vals);
        for (int i = 0; i < t->ncols; i++) {
            if (!isfinite(vals[i])) {
                t->col_name(i, name, sizeof name);
                return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                               "%s row %zu, %s is not finite", t->what, r, name);
            }
        }
    }

    locale_t c_loc, old_loc;
    if (c_locale_begin(&c_loc, &old_loc) != HT_OK)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory writing %s", path);
    io_atomic f;
    ht_status s = io_atomic_open(&f, path, err, err_len);
    if (s == HT_OK) {
        char line[IO_CSV_MAX_LINE];
        table_header(t, line, sizeof line);
        fputs(line, f.fp);
        for (size_t r = 0; r < count && !ferror(f.fp); r++) {
            load(src, r, vals);
            table_row(t, r, vals, line, sizeof line);
            fputs(line, f.fp);
        }
        s = io_atomic_commit(&f, err, err_len);
    }
    c_locale_end(c_loc, old_loc);
    return s;
}

ht_status ht_poses_csv_read(const char *path, ht_pose *poses, size_t capacity, size_t *count,
                            char *err, size_t err_len)
{
    return csv_read(&poses_table, path, poses, pose_store, capacity, count, NULL, err,
                    err_len);
}

ht_status ht_poses_csv_read_frames(const char *path, ht_pose *poses, size_t capacity,
                                   size_t *count, size_t *first_frame, char *err,
                                   size_t err_len)
{
    if (!first_frame)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "first_frame pointer is NULL");
    return csv_read(&poses_table, path, poses, pose_store, capacity, count, first_frame, err,
                    err_len);
}

ht_status ht_poses_csv_write(const char *path, const ht_pose *poses, size_t count, char *err,
                             size_t err_len)
{
    return csv_write(&poses_table, path, poses, pose_load, count, err, err_len);
}

ht_status ht_keypoints_csv_read(const char *path, double *keypoints_mm, size_t capacity,
                                size_t *count, char *err, size_t err_len)
{
    return csv_read(&keypoints_table, path, keypoints_mm, keypoints_store, capacity, count,
                    NULL, err, err_len);
}

ht_status ht_keypoints_csv_read_frames(const char *path, double *keypoints_mm,
                                       size_t capacity, size_t *count, size_t *first_frame,
                                       char *err, size_t err_len)
{
    if (!first_frame)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "first_frame pointer is NULL");
    return csv_read(&keypoints_table, path, keypoints_mm, keypoints_store, capacity, count,
                    first_frame, err, err_len);
}

ht_status ht_keypoints_csv_write(const char *path, const double *keypoints_mm, size_t count,
                                 char *err, size_t err_len)
{
    return csv_write(&keypoints_table, path, keypoints_mm, keypoints_load, count, err,
                     err_len);
}
