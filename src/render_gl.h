/* The OpenGL half of the GL backends of the depth renderer (render_osmesa.c,
 * render_egl.c): shaders, program and framebuffer setup, the instanced
 * draws and the glReadPixels readback. A backend only makes an OpenGL 3.3
 * core context current (OSMesa, EGL) and hands over its GetProcAddress;
 * everything drawn, and so every depth bit, comes from here.
 *
 * Calls marked "current" need the backend's context current on the calling
 * thread; the others touch no GL. */
#ifndef HT_RENDER_GL_H
#define HT_RENDER_GL_H

#include <stddef.h>

#include "hand_model.h"
#include "render.h"

typedef struct rd_gl_state rd_gl_state;

typedef void (*rd_gl_proc)(void);
/* The context's GetProcAddress ("glDrawArraysInstanced" -> entry point,
 * NULL when it has none). */
typedef rd_gl_proc (*rd_gl_loader)(const char *name);

/* Current. Loads the entry points through load, makes the fb_w x fb_h
 * R32F + DEPTH32F framebuffer object, compiles the three programs and sets
 * the fixed state. who names the context in error messages ("OSMesa",
 * "EGL"). On failure it has deleted what it made. */
ht_status rd_gl_create(rd_gl_loader load, const char *who, int fb_w, int fb_h,
                       rd_gl_state **out, char *err, size_t err_len);

/* Frees g; current says whether its context is current, so that its GL
 * objects can be deleted first (else the context's destruction takes
 * them). NULL is fine. */
void rd_gl_destroy(rd_gl_state *g, int current);

/* No GL: packs the batch's primitives into g's instance arrays. */
ht_status rd_gl_prepare(rd_gl_state *g, const ht_camera *cam, const rd_roi *roi,
                        const hm_geometry *geoms, size_t n, char *err, size_t err_len);

/* Current. Draws what rd_gl_prepare() packed into the layout's tiles and
 * reads the depth back into out (layout->floats floats). */
ht_status rd_gl_draw(rd_gl_state *g, const ht_camera *cam, const rd_roi *roi,
                     const rd_layout *layout, float *out, char *err, size_t err_len);

#endif
