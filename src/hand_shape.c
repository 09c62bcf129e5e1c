/* Hand shape: the default adult right hand, its check, and the hand-shape
 * JSON reader.
 *
 * JSON format (every key optional; a key that is present replaces the value
 * it names, the others keep what *shape held; unknown keys are errors):
 *   {
 *     "scale": 1.0,
 *     "palm": {"width_mm": 85, "length_mm": 95, "thickness_mm": 28},
 *     "fingers": {
 *       "thumb":  {"base_mm": [x, y, z], "lengths_mm": [a, b, c],
 *                  "radii_mm": [r0, r1, r2, r3]},
 *       "index":  {...}, "middle": {...}, "ring": {...}, "little": {...}
 *     }
 *   }
 * Units and frame as in ht_hand_shape (palm frame, mm before scale). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "hand_model.h"
#include "image_io.h"
#include "util.h"

/* Largest accepted length, radius or |base coordinate| after scaling: a hand
 * a metre long is a unit mistake, not a hand. */
#define HM_MAX_MM 1000.0
/* Largest accepted hand-shape file. */
#define HM_MAX_JSON_BYTES (1 << 20)

static const char *const finger_keys[HT_NUM_FINGERS] = {"thumb", "index", "middle",
                                                        "ring", "little"};

/* An adult right hand, after common anthropometric averages (palm about
 * 85 x 95 x 28 mm; phalanx lengths close to the mean adult proportions).
 * The MCP joints sit on the knuckle-end outline of the palm (the -y cap at
 * z = 0, see hand_model.c), the thumb CMC inside the thenar region near the
 * wrist, slightly towards the palm side. */
void ht_hand_shape_default(ht_hand_shape *shape)
{
    static const ht_hand_shape def = {
        .scale = 1.0,
        .palm_width_mm = 85.0,
        .palm_length_mm = 95.0,
        .palm_thickness_mm = 28.0,
        .finger_base_mm = {{22.0, 30.0, -5.0},
                           {27.0, -43.0, 0.0},
                           {8.0, -47.0, 0.0},
                           {-11.0, -46.5, 0.0},
                           {-28.0, -42.5, 0.0}},
        .finger_length_mm = {{45.0, 33.0, 25.0},
                             {40.0, 24.0, 18.0},
                             {45.0, 28.0, 19.0},
                             {42.0, 27.0, 19.0},
                             {33.0, 20.0, 17.0}},
        .finger_radius_mm = {{11.0, 10.0, 9.0, 8.0},
                             {10.0, 9.0, 8.0, 7.5},
                             {10.5, 9.5, 8.5, 7.5},
                             {10.0, 9.0, 8.0, 7.5},
                             {8.5, 7.5, 7.0, 6.5}},
    };
    if (shape)
        *shape = def;
}

/* A length or radius: positive, finite, at most HM_MAX_MM after scaling. */
static int len_ok(double v, double scale)
{
    return isfinite(v) && v > 0.0 && v * scale <= HM_MAX_MM;
}

static ht_status len_fail(double v, double scale, const char *what, char *err,
                          size_t err_len)
{
    if (!isfinite(v) || v <= 0.0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "hand shape: %s is %g, must be a positive finite number", what,
                       v);
    return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                   "hand shape: %s is %g mm after scale, over %g mm", what, v * scale,
                   HM_MAX_MM);
}

/* Called per pose by the kinematics, so the messages are only formatted on
 * failure. */
ht_status ht_hand_shape_check(const ht_hand_shape *shape, char *err, size_t err_len)
{
    if (!shape)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "hand shape: shape is NULL");
    const double s = shape->scale;
    if (!isfinite(s) || s <= 0.0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "hand shape: scale is %g, must be a positive finite number", s);
    const double palm[3] = {shape->palm_width_mm, shape->palm_length_mm,
                            shape->palm_thickness_mm};
    static const char *const palm_names[3] = {"palm.width_mm", "palm.length_mm",
                                              "palm.thickness_mm"};
    for (int i = 0; i < 3; i++)
        if (!len_ok(palm[i], s))
            return len_fail(palm[i], s, palm_names[i], err, err_len);
    char what[64];
    for (int f = 0; f < HT_NUM_FINGERS; f++) {
        for (int i = 0; i < 3; i++) {
            double v = shape->finger_base_mm[f][i];
            if (!isfinite(v) || fabs(v * s) > HM_MAX_MM)
                return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                               "hand shape: fingers.%s.base_mm[%d] is %g, must be "
                               "finite and within +-%g mm after scale",
                               finger_keys[f], i, v, HM_MAX_MM);
        }
        for (int i = 0; i < 3; i++) {
            double v = shape->finger_length_mm[f][i];
            if (!len_ok(v, s)) {
                snprintf(what, sizeof what, "fingers.%s.lengths_mm[%d]", finger_keys[f], i);
                return len_fail(v, s, what, err, err_len);
            }
        }
        for (int i = 0; i < 4; i++) {
            double v = shape->finger_radius_mm[f][i];
            if (!len_ok(v, s)) {
                snprintf(what, sizeof what, "fingers.%s.radii_mm[%d]", finger_keys[f], i);
                return len_fail(v, s, what, err, err_len);
            }
        }
    }
    return HT_OK;
}

/* ---------------------------------------------------------------------- */
/* JSON                                                                    */
/* ---------------------------------------------------------------------- */

/* Reader state: the file name for messages and the error buffer. */
typedef struct reader {
    const char *path;
    char *err;
    size_t err_len;
} reader;

static ht_status bad(const reader *rd, const char *fmt, const char *key)
{
    char msg[256];
    snprintf(msg, sizeof msg, fmt, key);
    return ht_fail(rd->err, rd->err_len, HT_ERR_FORMAT, "%s: %s", rd->path, msg);
}

static ht_status get_number(const reader *rd, const cJSON *it, const char *key,
                            double *out)
{
    if (!cJSON_IsNumber(it))
        return bad(rd, "%s must be a number", key);
    *out = it->valuedouble;
    return HT_OK;
}

static ht_status get_array(const reader *rd, const cJSON *it, const char *key,
                           double *out, int n)
{
    char sub[128];
    if (!cJSON_IsArray(it))
        return ht_fail(rd->err, rd->err_len, HT_ERR_FORMAT,
                       "%s: %s must be an array of %d numbers", rd->path, key, n);
    if (cJSON_GetArraySize(it) != n)
        return ht_fail(rd->err, rd->err_len, HT_ERR_FORMAT,
                       "%s: %s has %d values, must have %d", rd->path, key,
                       cJSON_GetArraySize(it), n);
    int i = 0;
    const cJSON *e;
    cJSON_ArrayForEach(e, it) {
        snprintf(sub, sizeof sub, "%s[%d]", key, i);
        ht_status st = get_number(rd, e, sub, &out[i]);
        if (st != HT_OK)
            return st;
        i++;
    }
    return HT_OK;
}

/* Index of name in keys[0..n), or -1. */
static int key_index(const char *name, const char *const *keys, int n)
{
    for (int i = 0; i < n; i++)
        if (strcmp(name, keys[i]) == 0)
            return i;
    return -1;
}

/* Checks that obj is an object whose keys are all in keys[0..n) and appear
 * once; path names obj in messages ("" for the top level). */
static ht_status check_object(const reader *rd, const cJSON *obj, const char *path,
                              const char *const *keys, int n)
{
    char full[160];
    if (!cJSON_IsObject(obj))
        return bad(rd, "%s must be an object", *path ? path : "the top level");
    unsigned seen = 0;
    const cJSON *it;
    cJSON_ArrayForEach(it, obj) {
        const char *name = it->string ? it->string : "";
        snprintf(full, sizeof full, "%s%s%s", path, *path ? "." : "", name);
        int k = key_index(name, keys, n);
        if (k < 0)
            return bad(rd, "unknown key \"%s\"", full);
        if (seen & (1u << k))
            return bad(rd, "key \"%s\" appears twice", full);
        seen |= 1u << k;
    }
    return HT_OK;
}

static ht_status read_finger(const reader *rd, const cJSON *obj, int f,
                             ht_hand_shape *shape)
{
    static const char *const keys[] = {"base_mm", "lengths_mm", "radii_mm"};
    char path[64], key[96];
    snprintf(path, sizeof path, "fingers.%s", finger_keys[f]);
    ht_status st = check_object(rd, obj, path, keys, 3);
    if (st != HT_OK)
        return st;
    const cJSON *it;
    if ((it = cJSON_GetObjectItemCaseSensitive(obj, "base_mm"))) {
        snprintf(key, sizeof key, "%s.base_mm", path);
        if ((st = get_array(rd, it, key, shape->finger_base_mm[f], 3)))
            return st;
    }
    if ((it = cJSON_GetObjectItemCaseSensitive(obj, "lengths_mm"))) {
        snprintf(key, sizeof key, "%s.lengths_mm", path);
        if ((st = get_array(rd, it, key, shape->finger_length_mm[f], 3)))
            return st;
    }
    if ((it = cJSON_GetObjectItemCaseSensitive(obj, "radii_mm"))) {
        snprintf(key, sizeof key, "%s.radii_mm", path);
        if ((st = get_array(rd, it, key, shape->finger_radius_mm[f], 4)))
            return st;
    }
    return HT_OK;
}

static ht_status read_root(const reader *rd, const cJSON *root, ht_hand_shape *shape)
{
    static const char *const top_keys[] = {"scale", "palm", "fingers"};
    static const char *const palm_keys[] = {"width_mm", "length_mm", "thickness_mm"};
    ht_status st = check_object(rd, root, "", top_keys, 3);
    if (st != HT_OK)
        return st;
    const cJSON *it;
    if ((it = cJSON_GetObjectItemCaseSensitive(root, "scale")) &&
        (st = get_number(rd, it, "scale", &shape->scale)))
        return st;
    const cJSON *palm = cJSON_GetObjectItemCaseSensitive(root, "palm");
    if (palm) {
        if ((st = check_object(rd, palm, "palm", palm_keys, 3)))
            return st;
        double *dst[3] = {&shape->palm_width_mm, &shape->palm_length_mm,
                          &shape->palm_thickness_mm};
        static const char *const names[3] = {"palm.width_mm", "palm.length_mm",
                                             "palm.thickness_mm"};
        for (int i = 0; i < 3; i++)
            if ((it = cJSON_GetObjectItemCaseSensitive(palm, palm_keys[i])) &&
                (st = get_number(rd, it, names[i], dst[i])))
                return st;
    }
    const cJSON *fingers = cJSON_GetObjectItemCaseSensitive(root, "fingers");
    if (fingers) {
        if ((st = check_object(rd, fingers, "fingers", finger_keys, HT_NUM_FINGERS)))
            return st;
        for (int f = 0; f < HT_NUM_FINGERS; f++)
            if ((it = cJSON_GetObjectItemCaseSensitive(fingers, finger_keys[f])) &&
                (st = read_finger(rd, it, f, shape)))
                return st;
    }
    return HT_OK;
}

/* Reads the whole file into a NUL-terminated buffer. */
static ht_status slurp(const reader *rd, char **out, size_t *len)
{
    char eb[128];
    FILE *fp = fopen(rd->path, "rb");
    if (!fp)
        return ht_fail(rd->err, rd->err_len, HT_ERR_IO, "%s: cannot open: %s", rd->path,
                       ht_strerror(errno, eb, sizeof eb));
    char *buf = malloc(HM_MAX_JSON_BYTES + 1);
    if (!buf) {
        fclose(fp);
        return ht_fail(rd->err, rd->err_len, HT_ERR_NO_MEMORY,
                       "%s: out of memory", rd->path);
    }
    size_t n = fread(buf, 1, HM_MAX_JSON_BYTES + 1, fp);
    int read_err = ferror(fp);
    int saved = errno;
    fclose(fp);
    if (read_err) {
        free(buf);
        return ht_fail(rd->err, rd->err_len, HT_ERR_IO, "%s: read error: %s", rd->path,
                       ht_strerror(saved, eb, sizeof eb));
    }
    if (n > HM_MAX_JSON_BYTES) {
        free(buf);
        return ht_fail(rd->err, rd->err_len, HT_ERR_SIZE,
                       "%s: over %d bytes, too large for a hand-shape file", rd->path,
                       HM_MAX_JSON_BYTES);
    }
    buf[n] = '\0';
    *out = buf;
    *len = n;
    return HT_OK;
}

ht_status ht_hand_shape_read_json(const char *path, ht_hand_shape *shape, char *err,
                                  size_t err_len)
{
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "hand shape: path is NULL");
    if (!shape)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "hand shape: shape is NULL");
    reader rd = {path, err, err_len};
    char *buf = NULL;
    size_t len = 0;
    ht_status st = slurp(&rd, &buf, &len);
    if (st != HT_OK)
        return st;

    const char *end = NULL;
    cJSON *root = cJSON_ParseWithLengthOpts(buf, len + 1, &end, 1);
    if (!root) {
        /* line of the error for the message */
        int line = 1;
        const char *stop = (end && end >= buf && end <= buf + len) ? end : buf + len;
        for (const char *c = buf; c < stop; c++)
            line += *c == '\n';
        free(buf);
        return ht_fail(err, err_len, HT_ERR_FORMAT, "%s:%d: not valid JSON", path, line);
    }
    free(buf);

    /* Work on a copy so that *shape is untouched on failure. */
    ht_hand_shape tmp = *shape;
    st = read_root(&rd, root, &tmp);
    cJSON_Delete(root);
    if (st != HT_OK)
        return st;

    char msg[256];
    st = ht_hand_shape_check(&tmp, msg, sizeof msg);
    if (st != HT_OK)
        return ht_fail(err, err_len, st, "%s: %s", path, msg);
    *shape = tmp;
    return HT_OK;
}

/* A number as %.17g text: cJSON's own printer keeps 15 digits when they
 * read back within DBL_EPSILON relative, which can lose the last bit. */
static cJSON *exact_number(double v)
{
    char buf[32];
    snprintf(buf, sizeof buf, "%.17g", v);
    return cJSON_CreateRaw(buf);
}

static int add_number(cJSON *obj, const char *key, double v)
{
    cJSON *n = exact_number(v);
    return n && cJSON_AddItemToObject(obj, key, n);
}

static int add_array(cJSON *obj, const char *key, const double *v, int n)
{
    cJSON *a = cJSON_CreateArray();
    if (!a || !cJSON_AddItemToObject(obj, key, a))
        return 0;
    for (int i = 0; i < n; i++) {
        cJSON *x = exact_number(v[i]);
        if (!x || !cJSON_AddItemToArray(a, x))
            return 0;
    }
    return 1;
}

ht_status ht_hand_shape_write_json(const char *path, const ht_hand_shape *shape, char *err,
                                   size_t err_len)
{
    if (!path)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "hand-shape path is NULL");
    ht_status s = ht_hand_shape_check(shape, err, err_len);
    if (s != HT_OK)
        return s;
    cJSON *root = cJSON_CreateObject(), *palm = NULL, *fingers = NULL;
    int ok = root && add_number(root, "scale", shape->scale) &&
             (palm = cJSON_AddObjectToObject(root, "palm")) &&
             add_number(palm, "width_mm", shape->palm_width_mm) &&
             add_number(palm, "length_mm", shape->palm_length_mm) &&
             add_number(palm, "thickness_mm", shape->palm_thickness_mm) &&
             (fingers = cJSON_AddObjectToObject(root, "fingers"));
    for (int f = 0; ok && f < HT_NUM_FINGERS; f++) {
        cJSON *fo = cJSON_AddObjectToObject(fingers, finger_keys[f]);
        ok = fo && add_array(fo, "base_mm", shape->finger_base_mm[f], 3) &&
             add_array(fo, "lengths_mm", shape->finger_length_mm[f], 3) &&
             add_array(fo, "radii_mm", shape->finger_radius_mm[f], 4);
    }
    char *text = ok ? cJSON_Print(root) : NULL;
    cJSON_Delete(root);
    if (!text)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory writing %s", path);
    io_atomic fa;
    s = io_atomic_open(&fa, path, err, err_len);
    if (s == HT_OK) {
        fputs(text, fa.fp);
        fputc('\n', fa.fp);
        s = io_atomic_commit(&fa, err, err_len);
    }
    cJSON_free(text);
    return s;
}
