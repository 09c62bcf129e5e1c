/* EGL backend of the depth renderer: an OpenGL 3.3 core context on a
 * headless EGL display (no X, no window, no surface), and the shared GL code
 * of render_gl.c, which draws into its own framebuffer object. For Mesa
 * 25.1 and later, which no longer ship OSMesa; on Mesa without a GPU the
 * context is llvmpipe, as OSMesa's is.
 *
 * The display: EGL_MESA_platform_surfaceless, else EGL_EXT_platform_device
 * (its first device that gives a context); the environment variable
 * HT_EGL_PLATFORM=surfaceless or =device asks for one of them only. The
 * display is initialised and never terminated: EGL displays are
 * process-wide and eglTerminate() is not reference-counted (without
 * EGL_KHR_display_reference), so terminating would pull the display from
 * under the other renderers and any host code that uses it.
 *
 * EGL's bound API is per thread (EGL_OPENGL_ES_API unless the thread bound
 * another), and eglMakeCurrent(..., EGL_NO_CONTEXT) releases the context of
 * the bound API, so every call binds EGL_OPENGL_API around its work and
 * puts the thread's previous API back. */
#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render.h"
#include "render_gl.h"
#include "util.h"

typedef struct rd_egl {
    EGLDisplay dpy;
    EGLContext ctx;
    rd_gl_state *gl;
} rd_egl;

/* The thread's bound API while a call runs, to put back after it. */
typedef struct rd_egl_api {
    EGLenum prev;
} rd_egl_api;

static int has_ext(const char *list, const char *name)
{
    const size_t n = strlen(name);
    for (const char *p = list; p && (p = strstr(p, name)) != NULL; p += n)
        if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0'))
            return 1;
    return 0;
}

static const char *egl_error_name(EGLint e)
{
    switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    default: return "EGL error";
    }
}

static rd_gl_proc egl_proc(const char *name)
{
    return (rd_gl_proc)eglGetProcAddress(name);
}

static int make_current(rd_egl *st, rd_egl_api *api)
{
    api->prev = eglQueryAPI();
    if (!eglBindAPI(EGL_OPENGL_API))
        return 0;
    if (eglMakeCurrent(st->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, st->ctx) == EGL_TRUE)
        return 1;
    if (api->prev != EGL_NONE)
        eglBindAPI(api->prev);
    return 0;
}

static void release_current(rd_egl *st, const rd_egl_api *api)
{
    eglMakeCurrent(st->dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (api->prev != EGL_NONE)
        eglBindAPI(api->prev);
}

static void egl_destroy(void *state)
{
    rd_egl *st = state;
    if (!st)
        return;
    rd_egl_api api;
    const int current = st->ctx != EGL_NO_CONTEXT && make_current(st, &api);
    rd_gl_destroy(st->gl, current);
    if (current)
        release_current(st, &api);
    if (st->ctx != EGL_NO_CONTEXT)
        eglDestroyContext(st->dpy, st->ctx);
    free(st);
}

/* An OpenGL 3.3 core context on an initialised display: HT_OK, or
 * HT_ERR_RENDER with the reason. */
static ht_status open_context(rd_egl *st, const char *where, char *err, size_t err_len)
{
    static const EGLint ctx_attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3,
                                         EGL_CONTEXT_MINOR_VERSION, 3,
                                         EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                         EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                         EGL_NONE};
    const char *ext = eglQueryString(st->dpy, EGL_EXTENSIONS);
    if (!has_ext(ext, "EGL_KHR_surfaceless_context"))
        return ht_fail(err, err_len, HT_ERR_RENDER,
                       "EGL %s display lacks EGL_KHR_surfaceless_context", where);
    EGLConfig cfg = EGL_NO_CONFIG_KHR;
    if (!has_ext(ext, "EGL_KHR_no_config_context")) {
        static const EGLint cfg_attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                                             EGL_SURFACE_TYPE, 0, EGL_NONE};
        EGLint n = 0;
        if (!eglChooseConfig(st->dpy, cfg_attribs, &cfg, 1, &n) || n < 1)
            return ht_fail(err, err_len, HT_ERR_RENDER,
                           "EGL %s display has no OpenGL config", where);
    }
    const EGLenum prev = eglQueryAPI();
    if (!eglBindAPI(EGL_OPENGL_API))
        return ht_fail(err, err_len, HT_ERR_RENDER,
                       "EGL %s display: eglBindAPI(EGL_OPENGL_API) failed (%s): no "
                       "desktop OpenGL",
                       where, egl_error_name(eglGetError()));
    st->ctx = eglCreateContext(st->dpy, cfg, EGL_NO_CONTEXT, ctx_attribs);
    const EGLint e = eglGetError();
    if (prev != EGL_NONE)
        eglBindAPI(prev);
    if (st->ctx == EGL_NO_CONTEXT)
        return ht_fail(err, err_len, HT_ERR_RENDER,
                       "EGL %s display: eglCreateContext failed (%s; an OpenGL 3.3 core "
                       "context is needed)",
                       where, egl_error_name(e));
    return HT_OK;
}

static ht_status open_surfaceless(rd_egl *st, char *err, size_t err_len)
{
    const char *client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
    if (!has_ext(client, "EGL_MESA_platform_surfaceless") || !get_display)
        return ht_fail(err, err_len, HT_ERR_RENDER,
                       "EGL has no EGL_MESA_platform_surfaceless");
    st->dpy = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL);
    EGLint major, minor;
    if (st->dpy == EGL_NO_DISPLAY || !eglInitialize(st->dpy, &major, &minor))
        return ht_fail(err, err_len, HT_ERR_RENDER,
                       "EGL surfaceless display does not initialise (%s)",
                       egl_error_name(eglGetError()));
    return open_context(st, "surfaceless", err, err_len);
}

static ht_status open_device(rd_egl *st, char *err, size_t err_len)
{
    enum { MAX_DEVICES = 16 };
    const char *client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    PFNEGLQUERYDEVICESEXTPROC query_devices =
        (PFNEGLQUERYDEVICESEXTPROC)eglGetProcAddress("eglQueryDevicesEXT");
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
    if (!has_ext(client, "EGL_EXT_platform_device") || !query_devices || !get_display)
        return ht_fail(err, err_len, HT_ERR_RENDER, "EGL has no EGL_EXT_platform_device");
    EGLDeviceEXT dev[MAX_DEVICES];
    EGLint n = 0;
    if (!query_devices(MAX_DEVICES, dev, &n) || n < 1)
        return ht_fail(err, err_len, HT_ERR_RENDER, "EGL lists no device (%s)",
                       egl_error_name(eglGetError()));
    ht_status s = HT_ERR_RENDER;
    for (EGLint i = 0; i < n; i++) {
        char where[32];
        snprintf(where, sizeof where, "device %d", (int)i);
        st->dpy = get_display(EGL_PLATFORM_DEVICE_EXT, dev[i], NULL);
        EGLint major, minor;
        if (st->dpy == EGL_NO_DISPLAY || !eglInitialize(st->dpy, &major, &minor)) {
            s = ht_fail(err, err_len, HT_ERR_RENDER, "EGL %s display does not initialise (%s)",
                        where, egl_error_name(eglGetError()));
            continue;
        }
        if ((s = open_context(st, where, err, err_len)) == HT_OK)
            return HT_OK;
    }
    return s;
}

static ht_status egl_create(const char *device, int fb_w, int fb_h, void **state,
                            char *err, size_t err_len)
{
    (void)device; /* no OpenCL here */
    const char *want = getenv("HT_EGL_PLATFORM");
    if (want && *want && strcmp(want, "surfaceless") != 0 && strcmp(want, "device") != 0)
        return ht_fail(err, err_len, HT_ERR_INVALID_ARG,
                       "HT_EGL_PLATFORM is '%s', not surfaceless or device", want);
    ht_status s = HT_OK;
    rd_egl *st = calloc(1, sizeof *st);
    if (!st)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory for the renderer");
    st->dpy = EGL_NO_DISPLAY;
    st->ctx = EGL_NO_CONTEXT;
    if (want && !strcmp(want, "device")) {
        s = open_device(st, err, err_len);
    } else {
        char first[512];
        s = open_surfaceless(st, first, sizeof first);
        if (s != HT_OK && !(want && *want)) {
            char second[512];
            s = open_device(st, second, sizeof second);
            if (s != HT_OK)
                ht_fail(err, err_len, s, "no EGL context: %s; %s", first, second);
        } else if (s != HT_OK) {
            ht_fail(err, err_len, s, "%s", first);
        }
    }
    if (s != HT_OK)
        goto fail;
    rd_egl_api api;
    if (!make_current(st, &api)) {
        s = ht_fail(err, err_len, HT_ERR_RENDER, "eglMakeCurrent failed (%s)",
                    egl_error_name(eglGetError()));
        goto fail;
    }
    s = rd_gl_create(egl_proc, "EGL", fb_w, fb_h, &st->gl, err, err_len);
    release_current(st, &api);
    if (s != HT_OK)
        goto fail;
    *state = st;
    return HT_OK;
fail:
    egl_destroy(st);
    return s;
}

static ht_status egl_render(void *state, const ht_camera *cam, const rd_roi *roi,
                            const rd_layout *layout, const hm_geometry *geoms, size_t n,
                            float *out, char *err, size_t err_len)
{
    rd_egl *st = state;
    ht_status s = rd_gl_prepare(st->gl, cam, roi, geoms, n, err, err_len);
    if (s != HT_OK)
        return s;
    rd_egl_api api;
    if (!make_current(st, &api))
        return ht_fail(err, err_len, HT_ERR_RENDER, "eglMakeCurrent failed (%s)",
                       egl_error_name(eglGetError()));
    s = rd_gl_draw(st->gl, cam, roi, layout, out, err, err_len);
    release_current(st, &api);
    return s;
}

const rd_backend rd_backend_egl = {
    .name = "egl",
    .create = egl_create,
    .destroy = egl_destroy,
    .render = egl_render,
};
