/* OSMesa (llvmpipe) backend of the depth renderer: an OpenGL 3.3 core
 * context made current on a small client buffer, and the shared GL code of
 * render_gl.c, which draws into its own framebuffer object. */
#include <GL/osmesa.h>
#include <stdlib.h>

#include "render.h"
#include "render_gl.h"
#include "util.h"

/* A small buffer for OSMesaMakeCurrent; all drawing goes to the FBO. */
#define RD_DUMMY_SIDE 4

typedef struct rd_osmesa {
    OSMesaContext ctx;
    unsigned char dummy[RD_DUMMY_SIDE * RD_DUMMY_SIDE * 4];
    rd_gl_state *gl;
} rd_osmesa;

static int make_current(rd_osmesa *st)
{
    return OSMesaMakeCurrent(st->ctx, st->dummy, GL_UNSIGNED_BYTE, RD_DUMMY_SIDE,
                             RD_DUMMY_SIDE) == GL_TRUE;
}

static void release_current(void)
{
    OSMesaMakeCurrent(NULL, NULL, GL_UNSIGNED_BYTE, 0, 0);
}

static rd_gl_proc osmesa_proc(const char *name)
{
    return (rd_gl_proc)OSMesaGetProcAddress(name);
}

static void osmesa_destroy(void *state)
{
    rd_osmesa *st = state;
    if (!st)
        return;
    const int current = st->ctx && make_current(st);
    rd_gl_destroy(st->gl, current);
    if (current)
        release_current();
    if (st->ctx)
        OSMesaDestroyContext(st->ctx);
    free(st);
}

static ht_status osmesa_create(const char *device, int fb_w, int fb_h, void **state,
                               char *err, size_t err_len)
{
    (void)device; /* no OpenCL here */
    const int attribs[] = {OSMESA_FORMAT,       OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,   0,
                           OSMESA_STENCIL_BITS, 0,
                           OSMESA_ACCUM_BITS,   0,
                           OSMESA_PROFILE,      OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION, 3,
                           OSMESA_CONTEXT_MINOR_VERSION, 3,
                           0};
    ht_status s = HT_OK;
    rd_osmesa *st = calloc(1, sizeof *st);
    if (!st)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory for the renderer");
    st->ctx = OSMesaCreateContextAttribs(attribs, NULL);
    if (!st->ctx) {
        s = ht_fail(err, err_len, HT_ERR_RENDER,
                    "OSMesaCreateContextAttribs failed (an OpenGL 3.3 core context "
                    "is needed)");
        goto fail;
    }
    if (!make_current(st)) {
        s = ht_fail(err, err_len, HT_ERR_RENDER, "OSMesaMakeCurrent failed");
        goto fail;
    }
    s = rd_gl_create(osmesa_proc, "OSMesa", fb_w, fb_h, &st->gl, err, err_len);
    release_current();
    if (s != HT_OK)
        goto fail;
    *state = st;
    return HT_OK;
fail:
    osmesa_destroy(st);
    return s;
}

static ht_status osmesa_render(void *state, const ht_camera *cam, const rd_roi *roi,
                               const rd_layout *layout, const hm_geometry *geoms,
                               size_t n, float *out, char *err, size_t err_len)
{
    rd_osmesa *st = state;
    ht_status s = rd_gl_prepare(st->gl, cam, roi, geoms, n, err, err_len);
    if (s != HT_OK)
        return s;
    if (!make_current(st))
        return ht_fail(err, err_len, HT_ERR_RENDER, "OSMesaMakeCurrent failed");
    s = rd_gl_draw(st->gl, cam, roi, layout, out, err, err_len);
    release_current();
    return s;
}

const rd_backend rd_backend_osmesa = {
    .name = "osmesa",
    .create = osmesa_create,
    .destroy = osmesa_destroy,
    .render = osmesa_render,
};
