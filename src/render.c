/* Depth renderer front end: backend choice, tile layout and argument
 * checks. The drawing itself is the backend's (render_osmesa.c and render_egl.c
 * on render_gl.c, render_cl.c). */
#include "render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "util.h"

struct rd_renderer {
    const rd_backend *backend;
    void *state;
    int fb_w, fb_h;
};

/* Every backend name, built or not, so that one asked for but not built
 * gets HT_ERR_UNSUPPORTED rather than "unknown". NULL: not built. */
static const struct {
    const char *name;
    const rd_backend *be;
    const char *without; /* what the build lacked */
} backends[] = {
#ifdef HT_HAVE_OSMESA
    {"osmesa", &rd_backend_osmesa, "OSMesa"},
#else
    {"osmesa", NULL, "OSMesa"},
#endif
#ifdef HT_HAVE_EGL
    {"egl", &rd_backend_egl, "EGL"},
#else
    {"egl", NULL, "EGL"},
#endif
    {"opencl", &rd_backend_cl, "OpenCL"},
};

#define RD_NUM_BACKENDS (sizeof backends / sizeof backends[0])

int rd_backend_built(const char *name)
{
    for (size_t i = 0; name && i < RD_NUM_BACKENDS; i++)
        if (strcmp(name, backends[i].name) == 0)
            return backends[i].be != NULL;
    return 0;
}

const char *rd_default_gl_backend(void)
{
    return rd_backend_built("osmesa") ? "osmesa" : "egl";
}

ht_status rd_create(const char *backend, int fb_w, int fb_h, rd_renderer **out,
                    char *err, size_t err_len)
{
    return rd_create_on(backend, NULL, fb_w, fb_h, out, err, err_len);
}

static ht_status create(const char *backend, const char *device, clx_ctx *cl, int fb_w,
                        int fb_h, rd_renderer **out, char *err, size_t err_len);

ht_status rd_create_on(const char *backend, const char *device, int fb_w, int fb_h,
                       rd_renderer **out, char *err, size_t err_len)
{
    return create(backend, device, NULL, fb_w, fb_h, out, err, err_len);
}

ht_status rd_create_in(const char *backend, clx_ctx *cl, int fb_w, int fb_h,
                       rd_renderer **out, char *err, size_t err_len)
{
    return create(backend, NULL, cl, fb_w, fb_h, out, err, err_len);
}

static ht_status create(const char *backend, const char *device, clx_ctx *cl, int fb_w,
                        int fb_h, rd_renderer **out, char *err, size_t err_len)
{
    const rd_backend *be = NULL;
    if (!out)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "renderer output pointer is NULL");
    *out = NULL;
    if (!backend || !backend[0])
        backend = rd_default_gl_backend();
    size_t i = 0;
    while (i < RD_NUM_BACKENDS && strcmp(backend, backends[i].name) != 0)
        i++;
    if (i == RD_NUM_BACKENDS)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "unknown renderer backend '%s' (known: osmesa, egl, opencl)",
                       backend);
    be = backends[i].be;
    if (!be)
        return ht_fail(err, err_len, HT_ERR_UNSUPPORTED,
                       "renderer backend '%s': this libhandtrack was built without %s",
                       backend, backends[i].without);
    if (fb_w <= 0 || fb_h <= 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "renderer framebuffer %dx%d must have positive sides", fb_w, fb_h);

    rd_renderer *r = calloc(1, sizeof *r);
    if (!r)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory for the renderer");
    r->backend = be;
    r->fb_w = fb_w;
    r->fb_h = fb_h;
    ht_status s = cl && be->create_in ? be->create_in(cl, fb_w, fb_h, &r->state, err, err_len)
                                      : be->create(device, fb_w, fb_h, &r->state, err, err_len);
    if (s != HT_OK) {
        free(r);
        return s;
    }
    *out = r;
    return HT_OK;
}

void rd_destroy(rd_renderer *r)
{
    if (!r)
        return;
    r->backend->destroy(r->state);
    free(r);
}

const char *rd_backend_name(const rd_renderer *r)
{
    return r ? r->backend->name : NULL;
}

void rd_framebuffer_size(const rd_renderer *r, int *fb_w, int *fb_h)
{
    if (fb_w)
        *fb_w = r ? r->fb_w : 0;
    if (fb_h)
        *fb_h = r ? r->fb_h : 0;
}

size_t rd_max_tiles(const rd_renderer *r, const rd_roi *roi)
{
    if (!r || !roi || roi->w <= 0 || roi->h <= 0)
        return 0;
    return (size_t)(r->fb_w / roi->w) * (size_t)(r->fb_h / roi->h);
}

ht_status rd_layout_for(const rd_renderer *r, const rd_roi *roi, size_t n,
                        rd_layout *layout, char *err, size_t err_len)
{
    if (!r || !roi || !layout)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "rd_layout_for: %s is NULL",
                       !r ? "renderer" : !roi ? "roi" : "layout");
    if (n == 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "batch of 0 poses");
    if (roi->w <= 0 || roi->h <= 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "ROI %dx%d must have positive sides", roi->w, roi->h);
    size_t max_cols = (size_t)(r->fb_w / roi->w), max_rows = (size_t)(r->fb_h / roi->h);
    if (max_cols == 0 || max_rows == 0 || n > max_cols * max_rows)
        return ht_fail(err, err_len, HT_ERR_SIZE,
                       "%zu tiles of %dx%d do not fit the %dx%d framebuffer (at most "
                       "%zu)",
                       n, roi->w, roi->h, r->fb_w, r->fb_h, max_cols * max_rows);
    /* fewest rows, then as few columns as those rows need: no wasted tiles
     * beyond the last row's remainder */
    size_t rows = (n + max_cols - 1) / max_cols;
    size_t cols = (n + rows - 1) / rows;
    layout->cols = (int)cols;
    layout->rows = (int)rows;
    layout->pitch = (int)cols * roi->w;
    layout->floats = (size_t)layout->pitch * rows * (size_t)roi->h;
    return HT_OK;
}

void rd_box_image_range(const ht_camera *cam, const double lo[3], const double hi[3],
                        double range[4])
{
    double umin = HUGE_VAL, umax = -HUGE_VAL, vmin = HUGE_VAL, vmax = -HUGE_VAL;
    for (int c = 0; c < 8; c++) {
        const double X = c & 1 ? hi[0] : lo[0], Y = c & 2 ? hi[1] : lo[1];
        double Z = c & 4 ? hi[2] : lo[2];
        if (Z < 1.0)
            Z = 1.0;
        /* image pixel u has its centre at u = fx X / Z + cx */
        const double u = cam->fx * X / Z + cam->cx, v = cam->fy * Y / Z + cam->cy;
        umin = ht_min2(umin, u);
        umax = ht_max2(umax, u);
        vmin = ht_min2(vmin, v);
        vmax = ht_max2(vmax, v);
    }
    range[0] = umin;
    range[1] = umax;
    range[2] = vmin;
    range[3] = vmax;
}

void rd_roi_covering(const ht_camera *cam, const hm_geometry *geoms, size_t n, rd_roi *roi)
{
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (size_t k = 0; k < n; k++) {
        double a[3], b[3];
        hm_geometry_bounds(&geoms[k], a, b);
        for (int i = 0; i < 3; i++) {
            lo[i] = ht_min2(lo[i], a[i]);
            hi[i] = ht_max2(hi[i], b[i]);
        }
    }
    const rd_roi whole = {0, 0, cam->width, cam->height};
    if (!(hi[2] > 0)) { /* behind the camera, or no geometry */
        *roi = (rd_roi){0, 0, 1, 1};
        return;
    }
    if (!(lo[2] >= 1.0) || !isfinite(hi[0] - lo[0]) || !isfinite(hi[1] - lo[1]) ||
        !isfinite(hi[2])) {
        *roi = whole;
        return;
    }
    double range[4];
    rd_box_image_range(cam, lo, hi, range); /* lo[2] >= 1: no corner moved */
    const double umin = range[0], umax = range[1], vmin = range[2], vmax = range[3];
    const double u0 = fmax(0.0, floor(umin) - 1), v0 = fmax(0.0, floor(vmin) - 1);
    const double u1 = fmin(cam->width - 1.0, ceil(umax) + 1);
    const double v1 = fmin(cam->height - 1.0, ceil(vmax) + 1);
    if (u0 > u1 || v0 > v1) { /* misses the image */
        const int u = umin >= cam->width ? cam->width - 1 : 0;
        const int v = vmin >= cam->height ? cam->height - 1 : 0;
        *roi = (rd_roi){u, v, 1, 1};
        return;
    }
    *roi = (rd_roi){(int)u0, (int)v0, (int)(u1 - u0) + 1, (int)(v1 - v0) + 1};
}

static int finite3(const double v[3])
{
    return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]);
}

static ht_status check_geometry(const hm_geometry *g, size_t idx, char *err,
                                size_t err_len)
{
    if (g->n_spheres < 0 || g->n_spheres > HM_MAX_SPHERES || g->n_cones < 0 ||
        g->n_cones > HM_MAX_CONES || g->n_patches < 0 || g->n_patches > HM_MAX_PATCHES)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "geometry %zu has %d spheres, %d cones, %d patches (limits %d, "
                       "%d, %d)",
                       idx, g->n_spheres, g->n_cones, g->n_patches, HM_MAX_SPHERES,
                       HM_MAX_CONES, HM_MAX_PATCHES);
    for (int i = 0; i < g->n_spheres; i++) {
        const hm_sphere *s = &g->spheres[i];
        if (!finite3(s->c) || !isfinite(s->r) || s->r < 0)
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "geometry %zu sphere %d: centre or radius %g is not finite "
                           "and non-negative",
                           idx, i, s->r);
    }
    for (int i = 0; i < g->n_cones; i++) {
        const hm_cone *c = &g->cones[i];
        if (!finite3(c->a) || !finite3(c->b) || !isfinite(c->ra) || !isfinite(c->rb) ||
            c->ra < 0 || c->rb < 0)
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "geometry %zu cone %d: ends or radii (%g, %g) are not finite "
                           "and non-negative",
                           idx, i, c->ra, c->rb);
    }
    for (int i = 0; i < g->n_patches; i++) {
        const hm_patch *p = &g->patches[i];
        int ok = isfinite(p->ylo) && isfinite(p->yhi);
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 4; b++)
                ok = ok && isfinite(p->m[a][b]);
        if (!ok)
            return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                           "geometry %zu patch %d: map or y range is not finite", idx, i);
    }
    return HT_OK;
}

/* rd_render()'s and rd_score()'s checks of the camera, ROI and geometry. */
static ht_status check_batch(const ht_camera *cam, const rd_roi *roi, const hm_geometry *geoms,
                             size_t n, char *err, size_t err_len)
{
    if (n == 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "batch of 0 poses");
    ht_status s = ht_camera_check(cam, err, err_len);
    if (s != HT_OK)
        return s;
    if (roi->w <= 0 || roi->h <= 0 || roi->u0 < 0 || roi->v0 < 0 ||
        roi->u0 > cam->width - roi->w || roi->v0 > cam->height - roi->h)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "ROI %dx%d at (%d, %d) is not inside the %dx%d camera image",
                       roi->w, roi->h, roi->u0, roi->v0, cam->width, cam->height);
    for (size_t i = 0; i < n; i++) {
        s = check_geometry(&geoms[i], i, err, err_len);
        if (s != HT_OK)
            return s;
    }
    return HT_OK;
}

ht_status rd_render(rd_renderer *r, const ht_camera *cam, const rd_roi *roi,
                    const hm_geometry *geoms, size_t n, float *out, char *err,
                    size_t err_len)
{
    if (!r || !cam || !roi || !geoms || !out)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "rd_render: %s is NULL",
                       !r     ? "renderer"
                       : !cam ? "camera"
                       : !roi ? "roi"
                       : !geoms ? "geometry"
                                : "output");
    ht_status s = check_batch(cam, roi, geoms, n, err, err_len);
    if (s != HT_OK)
        return s;
    rd_layout layout;
    s = rd_layout_for(r, roi, n, &layout, err, err_len);
    if (s != HT_OK)
        return s;
    return r->backend->render(r->state, cam, roi, &layout, geoms, n, out, err, err_len);
}

int rd_can_score(const rd_renderer *r, const clx_ctx *cl)
{
    return r && cl && r->backend->scores_in && r->backend->scores_in(r->state, cl);
}

int rd_scored_as_differences(const rd_renderer *r)
{
    return r && r->backend->scored_as_differences &&
           r->backend->scored_as_differences(r->state);
}

void rd_set_delta_items(rd_renderer *r, int items)
{
    if (r && r->backend->set_delta_items)
        r->backend->set_delta_items(r->state, items);
}

ht_status rd_score(rd_renderer *r, const ht_camera *cam, const rd_roi *roi,
                   const hm_geometry *geoms, size_t n, const rd_score_args *a,
                   double *sums, long *counts, double *data, char *err, size_t err_len)
{
    if (!r || !cam || !roi || !geoms || !a || !sums || !counts || !data)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "rd_score: %s is NULL",
                       !r       ? "renderer"
                       : !cam   ? "camera"
                       : !roi   ? "roi"
                       : !geoms ? "geometry"
                       : !a     ? "arguments"
                                : "output");
    if (!rd_can_score(r, a->cl))
        return ht_fail(err, err_len, HT_ERR_UNSUPPORTED,
                       "rd_score: the %s renderer cannot score in that OpenCL context",
                       r->backend->name);
    const int reads_volume = a->mode != RD_SCORE_SILHOUETTE;
    const int reads_depth = a->mode == RD_SCORE_FD || a->mode == RD_SCORE_SILHOUETTE;
    if (a->mode < RD_SCORE_F_NEAREST || a->mode > RD_SCORE_SILHOUETTE)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "rd_score: unknown mode %d",
                       (int)a->mode);
    if ((reads_volume && (!a->volume || a->n[0] <= 0 || a->n[1] <= 0 || a->n[2] <= 0 ||
                          a->pitch < a->n[0])) ||
        (reads_depth && !a->observed))
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG, "rd_score: mode %d without its %s",
                       (int)a->mode, reads_depth && !a->observed ? "observed depth" : "volume");
    ht_status s = check_batch(cam, roi, geoms, n, err, err_len);
    if (s != HT_OK)
        return s;
    return r->backend->score(r->state, cam, roi, geoms, n, a, sums, counts, data, err, err_len);
}
