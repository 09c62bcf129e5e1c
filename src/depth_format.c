/* Depth as sensors and datasets store it: the units (mm per stored value),
 * the encoding (16-bit gray, or 8-bit RGB packed as the NYU hand dataset
 * does), the files (.png, .npy), the optional keys of camera.json that say
 * so, and camera presets. Every frame leaves here in whole millimetres, so
 * nothing after this stage knows about sensors. See handtrack.h. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cJSON.h>

#include "image_io.h"
#include "sequence.h"
#include "util.h"

void ht_depth_format_default(ht_depth_format *f)
{
    if (!f)
        return;
    f->encoding = HT_DEPTH_GRAY16;
    f->scale_mm = 1.0;
    f->min_mm = 0.0;
    f->max_mm = 0.0;
}

ht_status ht_depth_format_check(const ht_depth_format *f, char *err, size_t err_len)
{
    if (!f)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "depth format is NULL");
    if (f->encoding != HT_DEPTH_GRAY16 && f->encoding != HT_DEPTH_NYU_RGB)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "depth format: encoding %d is not an ht_depth_encoding", (int)f->encoding);
    /* 1e-6 mm (a nanometre) to 1e6 mm (a kilometre) a unit: anything else
     * is a unit mistake */
    if (!isfinite(f->scale_mm) || !(f->scale_mm >= 1e-6 && f->scale_mm <= 1e6))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "depth format: depth_scale_mm is %g, expected mm per stored unit in "
                       "1e-6..1e6 (1 for mm, 0.125 for RealSense SR300/SR305 raw, 1000 for "
                       "metres)", f->scale_mm);
    if (!isfinite(f->min_mm) || !isfinite(f->max_mm) || f->min_mm < 0 || f->max_mm < 0 ||
        (f->max_mm > 0 && f->max_mm < f->min_mm))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "depth format: depth range [%g, %g] mm is not a range (0 = not given)",
                       f->min_mm, f->max_mm);
    return HT_OK;
}

/* ------------------------------------------------------------------------ */
/* camera.json's depth keys                                                 */
/* ------------------------------------------------------------------------ */

static ht_status number_key(const cJSON *root, const char *path, const char *key, double *out,
                            char *err, size_t err_len)
{
    const cJSON *item = cJSON_GetObjectItemCaseSensitive(root, key);
    if (!item)
        return HT_OK;
    if (!cJSON_IsNumber(item))
        return ht_fail(err, err_len, HT_ERR_FORMAT, "%s: \"%s\" must be a number", path, key);
    *out = item->valuedouble;
    return HT_OK;
}

ht_status ht_depth_format_read_json(const char *path, ht_depth_format *fmt, char *err,
                                    size_t err_len)
{
    if (!path || !fmt)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "camera.json path or format is NULL");
    cJSON *root = NULL;
    ht_status s = io_json_load(path, "camera file", &root, err, err_len);
    if (s != HT_OK)
        return s;
    ht_depth_format f = *fmt;
    if ((s = number_key(root, path, "depth_scale_mm", &f.scale_mm, err, err_len)) != HT_OK ||
        (s = number_key(root, path, "depth_min_mm", &f.min_mm, err, err_len)) != HT_OK ||
        (s = number_key(root, path, "depth_max_mm", &f.max_mm, err, err_len)) != HT_OK)
        goto done;
    const cJSON *enc = cJSON_GetObjectItemCaseSensitive(root, "depth_format");
    if (enc) {
        if (!cJSON_IsString(enc) ||
            ht_depth_encoding_from_name(enc->valuestring, &f.encoding) != HT_OK) {
            s = ht_fail(err, err_len, HT_ERR_FORMAT,
                        "%s: \"depth_format\" must be \"gray16\" or \"nyu_rgb\"", path);
            goto done;
        }
    }
    char why[300];
    if (ht_depth_format_check(&f, why, sizeof why) != HT_OK) {
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: %s", path, why);
        goto done;
    }
    *fmt = f;
done:
    cJSON_Delete(root);
    return s;
}

const char *ht_depth_encoding_name(ht_depth_encoding e)
{
    return e == HT_DEPTH_GRAY16 ? "gray16" : e == HT_DEPTH_NYU_RGB ? "nyu_rgb" : "unknown";
}

ht_status ht_depth_encoding_from_name(const char *name, ht_depth_encoding *e)
{
    if (!name || !e)
        return HT_ERR_INVALID_ARG;
    if (!strcmp(name, "gray16"))
        *e = HT_DEPTH_GRAY16;
    else if (!strcmp(name, "nyu_rgb"))
        *e = HT_DEPTH_NYU_RGB;
    else
        return HT_ERR_INVALID_ARG;
    return HT_OK;
}

/* ------------------------------------------------------------------------ */
/* Camera presets                                                           */
/* ------------------------------------------------------------------------ */

/* Where each number comes from:
 * - kinect1: the Kinect v1 of the NYU hand pose dataset (Tompson et al.,
 *   TOG 2014), as DeepPrior++'s NYUImporter (moberweger/deep-prior-pp,
 *   src/data/importers.py) uses it: 588.03, 587.07, 320, 240; depth in mm
 *   (the dataset's PNGs pack it as 256 G + B: depth_format nyu_rgb). Range:
 *   Kinect v1's 0.4..4 m.
 * - sr300: the Intel RealSense SR300 of BigHand2.2M / HANDS2017 (Yuan et
 *   al., CVPR 2017): 475.065948, 475.065857, 315.944855, 245.287079 (the
 *   figures their loaders use). Raw z16 frames count 0.12498664727900177
 *   mm (librealsense's depth unit for the SR300 family; datasets that
 *   re-encode in mm want --depth-scale 1). Range 0.2..1.5 m (datasheet).
 * - sr305: the SR305 of ../shared/data/real/sr305_ondris (LadaOndris/
 *   hand-recognition, src/utils/camera.py set_sr305(), read from the
 *   device): 476.0068054199219 for both, 313.6830139, 242.7547302; 1 count
 *   = 0.00012498664727900177 m. Range 0.2..1.5 m.
 * - qvga: htrack's QVGA mode (OpenGP/htrack tracker/Data/Camera.cpp; the
 *   hadjust calibration's MAIN_CALIBRATE.m): 320x240, f = 287.26, centre
 *   (160, 120); mm.
 * - paper: this project's synthetic camera (ht_camera_default()): 320x240,
 *   f = 285, centre (160, 120); mm.
 * No D415 preset: its depth intrinsics are calibrated per unit and change
 * with the resolution; read them from librealsense (rs2_intrinsics). */
typedef struct preset {
    const char *name;
    ht_camera cam;
    double scale_mm, min_mm, max_mm;
    ht_depth_encoding encoding;
} preset;

#define RS_UNIT_MM 0.12498664727900177

static const preset presets[] = {
    {"kinect1", {640, 480, 588.03, 587.07, 320.0, 240.0}, 1.0, 400.0, 4000.0, HT_DEPTH_NYU_RGB},
    {"sr300", {640, 480, 475.065948, 475.065857, 315.944855, 245.287079}, RS_UNIT_MM, 200.0,
     1500.0, HT_DEPTH_GRAY16},
    {"sr305", {640, 480, 476.0068054199219, 476.0068054199219, 313.6830139, 242.7547302},
     RS_UNIT_MM, 200.0, 1500.0, HT_DEPTH_GRAY16},
    {"qvga", {320, 240, 287.26, 287.26, 160.0, 120.0}, 1.0, 100.0, 2000.0, HT_DEPTH_GRAY16},
    {"paper", {320, 240, 285.0, 285.0, 160.0, 120.0}, 1.0, 100.0, 2000.0, HT_DEPTH_GRAY16},
};

const char *ht_camera_preset_name(int i)
{
    if (i < 0 || (size_t)i >= sizeof presets / sizeof presets[0])
        return NULL;
    return presets[i].name;
}

ht_status ht_camera_preset(const char *name, ht_camera *cam, ht_depth_format *fmt, char *err,
                           size_t err_len)
{
    if (!name)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "camera preset name is NULL");
    for (size_t i = 0; i < sizeof presets / sizeof presets[0]; i++) {
        if (strcmp(name, presets[i].name))
            continue;
        if (cam)
            *cam = presets[i].cam;
        if (fmt) {
            fmt->encoding = presets[i].encoding;
            fmt->scale_mm = presets[i].scale_mm;
            fmt->min_mm = presets[i].min_mm;
            fmt->max_mm = presets[i].max_mm;
        }
        return HT_OK;
    }
    return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                   "unknown camera preset '%s' (kinect1, sr300, sr305, qvga, paper)", name);
}

/* ------------------------------------------------------------------------ */
/* .npy depth frames                                                        */
/* ------------------------------------------------------------------------ */

typedef enum npy_type { NPY_U2, NPY_F4, NPY_F8 } npy_type;

typedef struct npy_info {
    npy_type type;
    int width, height;
    long data_offset;
} npy_info;

static size_t npy_item_size(npy_type t)
{
    return t == NPY_U2 ? 2 : t == NPY_F4 ? 4 : 8;
}

/* The header of a NumPy .npy file (format 1.0, 2.0 or 3.0): a 2-D array of
 * little-endian uint16, float32 or float64 in C order. */
static ht_status npy_read_header(FILE *fp, const char *path, npy_info *info, char *err,
                                 size_t err_len)
{
    unsigned char pre[12];
    if (fread(pre, 1, 10, fp) != 10 || memcmp(pre, "\x93NUMPY", 6) != 0)
        return ht_fail(err, err_len, HT_ERR_FORMAT, "%s: not a NumPy .npy file", path);
    const int major = pre[6];
    size_t hlen;
    long start;
    if (major == 1) {
        hlen = (size_t)pre[8] | ((size_t)pre[9] << 8);
        start = 10;
    } else if (major == 2 || major == 3) {
        if (fread(pre + 10, 1, 2, fp) != 2)
            return ht_fail(err, err_len, HT_ERR_FORMAT, "%s: the .npy header is cut short", path);
        hlen = (size_t)pre[8] | ((size_t)pre[9] << 8) | ((size_t)pre[10] << 16) |
               ((size_t)pre[11] << 24);
        start = 12;
    } else {
        return ht_fail(err, err_len, HT_ERR_FORMAT, "%s: .npy format version %d is not known",
                       path, major);
    }
    if (hlen == 0 || hlen > 65536)
        return ht_fail(err, err_len, HT_ERR_FORMAT, "%s: .npy header of %zu bytes", path, hlen);
    char *h = malloc(hlen + 1);
    if (!h)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory reading %s", path);
    ht_status s = HT_OK;
    if (fread(h, 1, hlen, fp) != hlen) {
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: the .npy header is cut short", path);
        goto done;
    }
    h[hlen] = '\0';
    /* the header is a Python dict literal written by numpy: find the three
     * keys and their values */
    const char *d = strstr(h, "'descr':"), *fo = strstr(h, "'fortran_order':"),
               *sh = strstr(h, "'shape':");
    if (!d || !fo || !sh) {
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: the .npy header lacks descr, "
                    "fortran_order or shape", path);
        goto done;
    }
    d += 8;
    while (*d == ' ')
        d++;
    if (!strncmp(d, "'<u2'", 5))
        info->type = NPY_U2;
    else if (!strncmp(d, "'<f4'", 5))
        info->type = NPY_F4;
    else if (!strncmp(d, "'<f8'", 5))
        info->type = NPY_F8;
    else {
        s = ht_fail(err, err_len, HT_ERR_FORMAT,
                    "%s: .npy of %.8s, expected little-endian uint16, float32 or float64 depth",
                    path, d);
        goto done;
    }
    fo += 16;
    while (*fo == ' ')
        fo++;
    if (strncmp(fo, "False", 5) != 0) {
        s = ht_fail(err, err_len, HT_ERR_FORMAT,
                    "%s: a Fortran-ordered .npy; save it with np.ascontiguousarray()", path);
        goto done;
    }
    sh += 8;
    while (*sh == ' ')
        sh++;
    long dims[3];
    int nd = 0;
    if (*sh != '(') {
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: the .npy shape is not a tuple", path);
        goto done;
    }
    sh++;
    for (;;) {
        while (*sh == ' ' || *sh == ',')
            sh++;
        if (*sh == ')')
            break;
        if (!isdigit((unsigned char)*sh) || nd == 3) {
            s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: the .npy shape is not understood", path);
            goto done;
        }
        char *end;
        errno = 0;
        dims[nd++] = strtol(sh, &end, 10);
        if (errno)
            dims[nd - 1] = -1;
        sh = end;
    }
    if (nd != 2 || dims[0] < 1 || dims[1] < 1 || dims[0] > HT_MAX_IMAGE_SIDE ||
        dims[1] > HT_MAX_IMAGE_SIDE) {
        s = ht_fail(err, err_len, nd == 2 ? HT_ERR_SIZE : HT_ERR_FORMAT,
                    "%s: a .npy depth frame is a 2-D array (height, width) of at most %d a "
                    "side, this one has %d dimension%s", path, HT_MAX_IMAGE_SIDE, nd,
                    nd == 1 ? "" : "s");
        goto done;
    }
    info->height = (int)dims[0];
    info->width = (int)dims[1];
    info->data_offset = start + (long)hlen;
done:
    free(h);
    return s;
}

/* Opens the .npy file at path and reads its header; on failure *fpo is NULL
 * and nothing is left open. */
static ht_status npy_open(const char *path, FILE **fpo, npy_info *info, char *err,
                          size_t err_len)
{
    char eb[128];
    *fpo = NULL;
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return ht_fail(err, err_len, HT_ERR_IO, "cannot open %s: %s", path,
                       ht_strerror(errno, eb, sizeof eb));
    ht_status s = npy_read_header(fp, path, info, err, err_len);
    if (s != HT_OK)
        fclose(fp);
    else
        *fpo = fp;
    return s;
}

static double le_value(const unsigned char *b, npy_type t)
{
    if (t == NPY_U2)
        return (double)(b[0] | (b[1] << 8));
    uint64_t u = 0;
    for (size_t i = npy_item_size(t); i-- > 0;)
        u = (u << 8) | b[i];
    if (t == NPY_F4) {
        uint32_t w = (uint32_t)u;
        float f;
        memcpy(&f, &w, sizeof f);
        return (double)f;
    }
    double v;
    memcpy(&v, &u, sizeof v);
    return v;
}

/* ------------------------------------------------------------------------ */
/* Reading a frame                                                          */
/* ------------------------------------------------------------------------ */

static int ends_with(const char *s, const char *tail)
{
    size_t a = strlen(s), b = strlen(tail);
    return a >= b && !strcmp(s + a - b, tail);
}

/* A stored value in mm: v * scale to the nearest mm (ties to even, so
 * 0.5 mm and less is 0: no data), 0 for no data (0, negative, NaN,
 * infinite), 65535 at most. */
static uint16_t to_mm(double v, double scale)
{
    if (!(v > 0) || !isfinite(v))
        return 0;
    const double mm = v * scale;
    return mm >= 65534.5 ? 65535 : (uint16_t)lrint(mm);
}

ht_status ht_depth_size(const char *path, const ht_depth_format *fmt, int *width, int *height,
                        char *err, size_t err_len)
{
    if (!path || !width || !height)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "depth path or size pointer is NULL");
    *width = *height = 0;
    ht_depth_format def;
    ht_depth_format_default(&def);
    if (!fmt)
        fmt = &def;
    if (!ends_with(path, ".npy"))
        return io_png_size(path, fmt->encoding == HT_DEPTH_NYU_RGB, width, height, err, err_len);
    FILE *fp;
    npy_info info;
    ht_status s = npy_open(path, &fp, &info, err, err_len);
    if (s != HT_OK)
        return s;
    fclose(fp);
    *width = info.width;
    *height = info.height;
    return HT_OK;
}

ht_status ht_depth_read(const char *path, const ht_depth_format *fmt, uint16_t *depth_mm,
                        int width, int height, char *err, size_t err_len)
{
    ht_depth_format def;
    ht_depth_format_default(&def);
    if (!fmt)
        fmt = &def;
    ht_status s = ht_depth_format_check(fmt, err, err_len);
    if (s != HT_OK)
        return s;
    if (!path || !depth_mm)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "depth path or buffer is NULL");
    if (width <= 0 || height <= 0 || width > HT_MAX_IMAGE_SIDE || height > HT_MAX_IMAGE_SIDE)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "requested depth image size %dx%d is not within 1..%d", width, height,
                       HT_MAX_IMAGE_SIDE);
    const size_t npix = (size_t)width * (size_t)height;
    if (!ends_with(path, ".npy")) {
        s = io_png_read_values(path, fmt->encoding == HT_DEPTH_NYU_RGB, depth_mm, width, height,
                               err, err_len);
        if (s == HT_OK && fmt->scale_mm != 1.0)
            for (size_t i = 0; i < npix; i++)
                depth_mm[i] = to_mm(depth_mm[i], fmt->scale_mm);
        return s;
    }
    if (fmt->encoding != HT_DEPTH_GRAY16)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "%s: a .npy frame holds depth values, not %s-packed pixels", path,
                       ht_depth_encoding_name(fmt->encoding));
    FILE *fp;
    npy_info info;
    if ((s = npy_open(path, &fp, &info, err, err_len)) != HT_OK)
        return s;
    unsigned char *row = NULL;
    if (info.width != width || info.height != height) {
        s = ht_fail(err, err_len, HT_ERR_SIZE, "%s: depth image is %dx%d, caller expects %dx%d",
                    path, info.width, info.height, width, height);
        goto done;
    }
    const size_t isz = npy_item_size(info.type);
    row = malloc((size_t)width * isz);
    if (!row) {
        s = ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory reading %s", path);
        goto done;
    }
    if (fseek(fp, info.data_offset, SEEK_SET) != 0) {
        s = ht_fail(err, err_len, HT_ERR_IO, "cannot read %s", path);
        goto done;
    }
    for (int y = 0; y < height; y++) {
        if (fread(row, isz, (size_t)width, fp) != (size_t)width) {
            s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: the file ends early (truncated)", path);
            goto done;
        }
        for (int x = 0; x < width; x++)
            depth_mm[(size_t)y * width + x] = to_mm(le_value(row + (size_t)x * isz, info.type),
                                                    fmt->scale_mm);
    }
    if (fgetc(fp) != EOF)
        s = ht_fail(err, err_len, HT_ERR_FORMAT, "%s: data after the %dx%d array", path, width,
                    height);
done:
    free(row);
    fclose(fp);
    return s;
}
