/* Status table, version and camera basics. */
#include <math.h>
#include <stdio.h>

#include "handtrack.h"
#include "util.h"

const char *ht_status_string(ht_status s)
{
    switch (s) {
#define HT_STATUS_TEXT_(name, value, text) \
    case name:                             \
        return text;
        HT_STATUS_MAP(HT_STATUS_TEXT_)
#undef HT_STATUS_TEXT_
    }
    return "unknown status";
}

const char *ht_status_name(ht_status s)
{
    switch (s) {
#define HT_STATUS_NAME_(name, value, text) \
    case name:                             \
        return #name;
        HT_STATUS_MAP(HT_STATUS_NAME_)
#undef HT_STATUS_NAME_
    }
    return "HT_UNKNOWN_STATUS";
}

const char *ht_version_string(void)
{
    return HT_VERSION_STRING;
}

unsigned ht_version_number(void)
{
    return HT_VERSION_NUMBER;
}

void ht_camera_default(ht_camera *cam)
{
    if (!cam)
        return;
    cam->width = 320;
    cam->height = 240;
    cam->fx = 285.0;
    cam->fy = 285.0;
    cam->cx = 160.0;
    cam->cy = 120.0;
}

ht_status ht_camera_check(const ht_camera *cam, char *err, size_t err_len)
{
    if (!cam)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "camera is NULL");
    if (cam->width <= 0 || cam->height <= 0 || cam->width > HT_MAX_IMAGE_SIDE ||
        cam->height > HT_MAX_IMAGE_SIDE)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "camera size %dx%d is not within 1..%d", cam->width,
                       cam->height, HT_MAX_IMAGE_SIDE);
    if (!isfinite(cam->fx) || !isfinite(cam->fy) || !(cam->fx > 0) || !(cam->fy > 0))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "camera focal lengths fx=%g fy=%g must be finite and positive",
                       cam->fx, cam->fy);
    if (!isfinite(cam->cx) || !isfinite(cam->cy))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "camera principal point cx=%g cy=%g must be finite", cam->cx,
                       cam->cy);
    return HT_OK;
}
