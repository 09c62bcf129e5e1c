/* The shared OpenGL code of the OSMesa and EGL backends (render_gl.h).
 *
 * Every primitive is ray-cast in the fragment shader: each instance draws
 * one screen-space quad that contains its primitive's outline, and the
 * fragment shader intersects the ray through the pixel centre with the exact
 * quadric (sphere, truncated cone side, ellipsoid patch). Depth is therefore
 * exact to float precision and silhouettes follow the pinhole model, with no
 * tessellation. The quad is the rectangle around the projected corners of a
 * 3D box that holds the primitive, oriented along the projected axis for
 * cones and patches so that slanted fingers stay cheap; it is computed here
 * on the CPU in double precision, and primitives outside the ROI are not
 * drawn at all. (A box mesh per instance was measured too: its 12 triangles
 * per primitive cost llvmpipe more than the two of a quad.)
 *
 * One instanced draw per primitive kind draws the whole batch: the vertex
 * shader moves each quad into its tile and the fragment shader discards what
 * falls outside the tile rectangle. The colour attachment is R32F camera z
 * in mm; the depth attachment holds z * 2^-20 from gl_FragDepth (an exact
 * scaling, so the depth test compares camera z exactly and the nearest
 * surface wins). */
#include "render_gl.h"

#include <GL/glcorearb.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render_prims.h"
#include "util.h"

#ifndef APIENTRY
#define APIENTRY
#endif

/* GL entry points used here, loaded through the backend's GetProcAddress. */
#define RD_GL_FUNCS(X)                                                            \
    X(GLenum, GetError, (void))                                                   \
    X(const GLubyte *, GetString, (GLenum))                                       \
    X(void, GetIntegerv, (GLenum, GLint *))                                       \
    X(void, Viewport, (GLint, GLint, GLsizei, GLsizei))                           \
    X(void, Scissor, (GLint, GLint, GLsizei, GLsizei))                            \
    X(void, Enable, (GLenum))                                                     \
    X(void, Disable, (GLenum))                                                    \
    X(void, DepthFunc, (GLenum))                                                  \
    X(void, PixelStorei, (GLenum, GLint))                                         \
    X(void, ReadBuffer, (GLenum))                                                 \
    X(void, ReadPixels, (GLint, GLint, GLsizei, GLsizei, GLenum, GLenum, void *)) \
    X(void, ClearBufferfv, (GLenum, GLint, const GLfloat *))                      \
    X(void, DrawBuffers, (GLsizei, const GLenum *))                               \
    X(void, GenFramebuffers, (GLsizei, GLuint *))                                 \
    X(void, DeleteFramebuffers, (GLsizei, const GLuint *))                        \
    X(void, BindFramebuffer, (GLenum, GLuint))                                    \
    X(GLenum, CheckFramebufferStatus, (GLenum))                                   \
    X(void, FramebufferRenderbuffer, (GLenum, GLenum, GLenum, GLuint))            \
    X(void, GenRenderbuffers, (GLsizei, GLuint *))                                \
    X(void, DeleteRenderbuffers, (GLsizei, const GLuint *))                       \
    X(void, BindRenderbuffer, (GLenum, GLuint))                                   \
    X(void, RenderbufferStorage, (GLenum, GLenum, GLsizei, GLsizei))              \
    X(GLuint, CreateShader, (GLenum))                                             \
    X(void, DeleteShader, (GLuint))                                               \
    X(void, ShaderSource, (GLuint, GLsizei, const GLchar *const *, const GLint *)) \
    X(void, CompileShader, (GLuint))                                              \
    X(void, GetShaderiv, (GLuint, GLenum, GLint *))                               \
    X(void, GetShaderInfoLog, (GLuint, GLsizei, GLsizei *, GLchar *))             \
    X(GLuint, CreateProgram, (void))                                              \
    X(void, DeleteProgram, (GLuint))                                              \
    X(void, AttachShader, (GLuint, GLuint))                                       \
    X(void, LinkProgram, (GLuint))                                                \
    X(void, GetProgramiv, (GLuint, GLenum, GLint *))                              \
    X(void, GetProgramInfoLog, (GLuint, GLsizei, GLsizei *, GLchar *))            \
    X(void, UseProgram, (GLuint))                                                 \
    X(GLint, GetUniformLocation, (GLuint, const GLchar *))                        \
    X(void, Uniform4f, (GLint, GLfloat, GLfloat, GLfloat, GLfloat))               \
    X(void, Uniform4i, (GLint, GLint, GLint, GLint, GLint))                       \
    X(void, Uniform3i, (GLint, GLint, GLint, GLint))                              \
    X(void, GenVertexArrays, (GLsizei, GLuint *))                                 \
    X(void, DeleteVertexArrays, (GLsizei, const GLuint *))                        \
    X(void, BindVertexArray, (GLuint))                                            \
    X(void, GenBuffers, (GLsizei, GLuint *))                                      \
    X(void, DeleteBuffers, (GLsizei, const GLuint *))                             \
    X(void, BindBuffer, (GLenum, GLuint))                                         \
    X(void, BufferData, (GLenum, GLsizeiptr, const void *, GLenum))               \
    X(void, EnableVertexAttribArray, (GLuint))                                    \
    X(void, VertexAttribPointer,                                                  \
      (GLuint, GLint, GLenum, GLboolean, GLsizei, const void *))                  \
    X(void, VertexAttribIPointer, (GLuint, GLint, GLenum, GLsizei, const void *)) \
    X(void, VertexAttribDivisor, (GLuint, GLuint))                                \
    X(void, DrawArraysInstanced, (GLenum, GLint, GLsizei, GLsizei))

typedef struct rd_gl {
#define RD_GL_MEMBER_(ret, name, args) ret(APIENTRY *name) args;
    RD_GL_FUNCS(RD_GL_MEMBER_)
#undef RD_GL_MEMBER_
} rd_gl;

struct rd_gl_state {
    rd_gl gl;
    int fb_w, fb_h;
    GLuint fbo, rb_color, rb_depth;
    GLuint prog[RD_KINDS];
    GLint loc_cam[RD_KINDS], loc_roi[RD_KINDS], loc_grid[RD_KINDS];
    GLuint vao[RD_KINDS], inst_vbo[RD_KINDS];
    rd_inst *inst[RD_KINDS];
    size_t inst_cap[RD_KINDS];
    size_t count[RD_KINDS]; /* instances packed by rd_gl_prepare() */
};

/* ---------------------------------------------------------------------- */
/* Shaders                                                                */
/* ---------------------------------------------------------------------- */

/* Tile (col, row) starts at framebuffer pixel (col * w, row * h). Rows grow
 * with v, so glReadPixels (bottom row first) returns the top ROI row first.
 * Depth comes from gl_FragDepth, so clip z is 0. */
static const char *const vs_src =
    "#version 330 core\n"
    "layout(location = 1) in vec4 quad01;\n"
    "layout(location = 2) in vec4 quad23;\n"
    "layout(location = 4) in vec4 p0;\n"
    "layout(location = 5) in vec4 p1;\n"
    "layout(location = 6) in vec4 p2;\n"
    "layout(location = 7) in vec4 p3;\n"
    "layout(location = 8) in int tile;\n"
    "uniform ivec4 roi;  /* u0, v0, w, h */\n"
    "uniform ivec3 grid; /* cols, fb_w, fb_h */\n"
    "flat out vec4 q0, q1, q2, q3;\n"
    "flat out vec2 pix_off;\n"
    "flat out vec4 tile_rect;\n"
    "void main() {\n"
    "    int col = tile % grid.x, row = tile / grid.x;\n"
    "    vec2 org = vec2(float(col * roi.z), float(row * roi.w));\n"
    "    vec2 c = gl_VertexID == 0 ? quad01.xy : gl_VertexID == 1 ? quad01.zw\n"
    "           : gl_VertexID == 2 ? quad23.xy : quad23.zw;\n"
    "    vec2 win = org + c;\n"
    "    gl_Position = vec4(2.0 * win.x / float(grid.y) - 1.0,\n"
    "                       2.0 * win.y / float(grid.z) - 1.0, 0.0, 1.0);\n"
    "    tile_rect = vec4(org, org + vec2(roi.zw));\n"
    "    pix_off = vec2(roi.xy) - org;\n"
    "    q0 = p0; q1 = p1; q2 = p2; q3 = p3;\n"
    "}\n";

/* Shared head of the fragment shaders: the ray through the pixel centre,
 * d = ((u - cx) / fx, (v - cy) / fy, 1), so that the ray parameter is camera
 * z. Each shader re-bases the ray at t0, the point nearest to the
 * primitive's centre, so that the quadratic works on quantities of the
 * primitive's size and float keeps its precision. */
#define RD_FS_HEAD                                                           \
    "#version 330 core\n"                                                    \
    "uniform vec4 cam;\n"                                                    \
    "flat in vec4 q0, q1, q2, q3;\n"                                         \
    "flat in vec2 pix_off;\n"                                                \
    "flat in vec4 tile_rect;\n"                                              \
    "layout(location = 0) out float depth_mm;\n"                             \
    "vec3 pixel_ray() {\n"                                                   \
    "    if (any(lessThan(gl_FragCoord.xy, tile_rect.xy)) ||\n"              \
    "        any(greaterThan(gl_FragCoord.xy, tile_rect.zw))) discard;\n"    \
    "    vec2 uv = floor(gl_FragCoord.xy) + pix_off;\n"                      \
    "    return vec3((uv.x - cam.z) / cam.x, (uv.y - cam.w) / cam.y, 1.0);\n" \
    "}\n"                                                                    \
    "void emit(float z) {\n"                                                 \
    "    depth_mm = z;\n"                                                    \
    "    gl_FragDepth = z * (1.0 / 1048576.0);\n"                            \
    "}\n"                                                                    \
    /* Roots of A tau^2 + 2 B tau + C = 0, in increasing order; false when \
     * none are real. */                                                     \
    "bool roots(float A, float B, float C, out float lo, out float hi) {\n"  \
    "    float disc = B * B - A * C;\n"                                      \
    "    if (disc < 0.0) return false;\n"                                    \
    "    float q = -(B + (B >= 0.0 ? sqrt(disc) : -sqrt(disc)));\n"          \
    "    if (q == 0.0) return false;\n"                                      \
    "    float r1 = q / A, r2 = C / q;\n"                                    \
    "    lo = min(r1, r2); hi = max(r1, r2);\n"                              \
    "    return true;\n"                                                     \
    "}\n"

/* Sphere: q0 = (centre, radius). The near root only: a sphere around the
 * camera shows nothing. */
static const char *const fs_sphere_src =
    RD_FS_HEAD
    "void main() {\n"
    "    vec3 d = pixel_ray();\n"
    "    float dd = dot(d, d);\n"
    "    float t0 = dot(q0.xyz, d) / dd;\n"
    "    vec3 o = t0 * d - q0.xyz;\n"
    "    float disc = q0.w * q0.w - dot(o, o);\n"
    "    if (disc < 0.0) discard;\n"
    "    float t = t0 - sqrt(disc / dd);\n"
    "    if (!(t > 0.0)) discard;\n"
    "    emit(t);\n"
    "}\n";

/* Truncated cone side: q0 = (a, ra), q1 = (unit axis e, length L),
 * q2 = (axis midpoint, k = (rb - ra) / L). Surface: points q with
 * s = (q - a).e in [0, L] and |q - a - s e| = ra + k s. */
static const char *const fs_cone_src =
    RD_FS_HEAD
    "void main() {\n"
    "    vec3 d = pixel_ray();\n"
    "    float t0 = dot(q2.xyz, d) / dot(d, d);\n"
    "    vec3 e = q1.xyz;\n"
    "    float L = q1.w, k = q2.w;\n"
    "    vec3 o = t0 * d - q0.xyz;\n"
    "    float oe = dot(o, e), de = dot(d, e);\n"
    "    vec3 op = o - oe * e, dp = d - de * e;\n"
    "    float rr = q0.w + k * oe;\n"
    "    float lo, hi;\n"
    "    if (!roots(dot(dp, dp) - k * k * de * de, dot(op, dp) - k * de * rr,\n"
    "               dot(op, op) - rr * rr, lo, hi)) discard;\n"
    "    float s = oe + lo * de;\n"
    "    float t = t0 + lo;\n"
    "    if (!(t > 0.0 && s >= 0.0 && s <= L)) {\n"
    "        s = oe + hi * de;\n"
    "        t = t0 + hi;\n"
    "        if (!(t > 0.0 && s >= 0.0 && s <= L)) discard;\n"
    "    }\n"
    "    emit(t);\n"
    "}\n";

/* Ellipsoid patch: q0 = (translation c of the map, ylo), q1..q3 = rows of
 * the inverse of the map's linear part (q1.w = yhi). A camera point q is
 * s = Minv (q - c); the patch is |s| = 1 with ylo <= s.y <= yhi. */
static const char *const fs_patch_src =
    RD_FS_HEAD
    "void main() {\n"
    "    vec3 d = pixel_ray();\n"
    "    float t0 = dot(q0.xyz, d) / dot(d, d);\n"
    "    vec3 w = t0 * d - q0.xyz;\n"
    "    vec3 os = vec3(dot(q1.xyz, w), dot(q2.xyz, w), dot(q3.xyz, w));\n"
    "    vec3 ds = vec3(dot(q1.xyz, d), dot(q2.xyz, d), dot(q3.xyz, d));\n"
    "    float lo, hi;\n"
    "    if (!roots(dot(ds, ds), dot(os, ds), dot(os, os) - 1.0, lo, hi)) discard;\n"
    "    float sy = os.y + lo * ds.y;\n"
    "    float t = t0 + lo;\n"
    "    if (!(t > 0.0 && sy >= q0.w && sy <= q1.w)) {\n"
    "        sy = os.y + hi * ds.y;\n"
    "        t = t0 + hi;\n"
    "        if (!(t > 0.0 && sy >= q0.w && sy <= q1.w)) discard;\n"
    "    }\n"
    "    emit(t);\n"
    "}\n";

static const char *const kind_name[RD_KINDS] = {"sphere", "cone", "patch"};

/* ---------------------------------------------------------------------- */
/* GL helpers                                                             */
/* ---------------------------------------------------------------------- */

static ht_status compile_shader(const rd_gl *gl, GLenum type, const char *src,
                                const char *what, GLuint *out, char *err,
                                size_t err_len)
{
    GLuint sh = gl->CreateShader(type);
    GLint ok = 0;
    if (!sh)
        return ht_fail(err, err_len, HT_ERR_RENDER, "glCreateShader failed for %s",
                       what);
    gl->ShaderSource(sh, 1, &src, NULL);
    gl->CompileShader(sh);
    gl->GetShaderiv(sh, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[2048] = "";
        gl->GetShaderInfoLog(sh, (GLsizei)sizeof log, NULL, log);
        gl->DeleteShader(sh);
        return ht_fail(err, err_len, HT_ERR_RENDER, "%s shader does not compile: %s",
                       what, log);
    }
    *out = sh;
    return HT_OK;
}

static ht_status link_program(const rd_gl *gl, const char *fs_src, const char *what,
                              GLuint *out, char *err, size_t err_len)
{
    GLuint vs = 0, fs = 0, prog = 0;
    GLint ok = 0;
    ht_status s = compile_shader(gl, GL_VERTEX_SHADER, vs_src, "vertex", &vs, err,
                                 err_len);
    if (s != HT_OK)
        goto fail;
    s = compile_shader(gl, GL_FRAGMENT_SHADER, fs_src, what, &fs, err, err_len);
    if (s != HT_OK)
        goto fail;
    prog = gl->CreateProgram();
    if (!prog) {
        s = ht_fail(err, err_len, HT_ERR_RENDER, "glCreateProgram failed");
        goto fail;
    }
    gl->AttachShader(prog, vs);
    gl->AttachShader(prog, fs);
    gl->LinkProgram(prog);
    gl->GetProgramiv(prog, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[2048] = "";
        gl->GetProgramInfoLog(prog, (GLsizei)sizeof log, NULL, log);
        s = ht_fail(err, err_len, HT_ERR_RENDER, "%s program does not link: %s", what,
                    log);
        goto fail;
    }
    gl->DeleteShader(vs);
    gl->DeleteShader(fs);
    *out = prog;
    return HT_OK;
fail:
    if (prog)
        gl->DeleteProgram(prog);
    if (vs)
        gl->DeleteShader(vs);
    if (fs)
        gl->DeleteShader(fs);
    return s;
}

static ht_status gl_check(const rd_gl *gl, const char *where, char *err,
                          size_t err_len)
{
    GLenum e = gl->GetError();
    if (e != GL_NO_ERROR)
        return ht_fail(err, err_len, HT_ERR_RENDER, "OpenGL error 0x%04x %s", (unsigned)e,
                       where);
    return HT_OK;
}

/* ---------------------------------------------------------------------- */
/* Create / destroy                                                       */
/* ---------------------------------------------------------------------- */

void rd_gl_destroy(rd_gl_state *g, int current)
{
    if (!g)
        return;
    const rd_gl *gl = &g->gl;
    if (current && gl->DeleteProgram) { /* NULL: the entry points never loaded */
        for (int k = 0; k < RD_KINDS; k++) {
            if (g->prog[k])
                gl->DeleteProgram(g->prog[k]);
            if (g->vao[k])
                gl->DeleteVertexArrays(1, &g->vao[k]);
            if (g->inst_vbo[k])
                gl->DeleteBuffers(1, &g->inst_vbo[k]);
        }
        if (g->fbo)
            gl->DeleteFramebuffers(1, &g->fbo);
        if (g->rb_color)
            gl->DeleteRenderbuffers(1, &g->rb_color);
        if (g->rb_depth)
            gl->DeleteRenderbuffers(1, &g->rb_depth);
    }
    for (int k = 0; k < RD_KINDS; k++)
        free(g->inst[k]);
    free(g);
}

static ht_status load_gl(rd_gl *gl, rd_gl_loader load, const char *who, char *err,
                         size_t err_len)
{
#define RD_GL_LOAD_(ret, name, args)                                              \
    gl->name = (ret(APIENTRY *) args)load("gl" #name);                           \
    if (!gl->name) {                                                              \
        memset(gl, 0, sizeof *gl);                                                \
        return ht_fail(err, err_len, HT_ERR_RENDER, "%s has no entry point gl" #name, \
                       who);                                                      \
    }
    RD_GL_FUNCS(RD_GL_LOAD_)
#undef RD_GL_LOAD_
    return HT_OK;
}

static void setup_vao(rd_gl_state *g, int k)
{
    const rd_gl *gl = &g->gl;
    const GLsizei stride = (GLsizei)sizeof(rd_inst);
    gl->GenVertexArrays(1, &g->vao[k]);
    gl->GenBuffers(1, &g->inst_vbo[k]);
    gl->BindVertexArray(g->vao[k]);
    gl->BindBuffer(GL_ARRAY_BUFFER, g->inst_vbo[k]);
    /* 1, 2: the quad's corners; 4..7: parameters; 8: tile */
    for (GLuint a = 1; a <= 7; a++) {
        if (a == 3)
            continue;
        size_t off = a <= 2 ? offsetof(rd_inst, quad) + (a - 1) * 4 * sizeof(float)
                            : offsetof(rd_inst, p) + (a - 4) * 4 * sizeof(float);
        gl->EnableVertexAttribArray(a);
        gl->VertexAttribPointer(a, 4, GL_FLOAT, GL_FALSE, stride, (const void *)off);
        gl->VertexAttribDivisor(a, 1);
    }
    gl->EnableVertexAttribArray(8);
    gl->VertexAttribIPointer(8, 1, GL_INT, stride,
                             (const void *)offsetof(rd_inst, tile));
    gl->VertexAttribDivisor(8, 1);
    gl->BindVertexArray(0);
}

ht_status rd_gl_create(rd_gl_loader load, const char *who, int fb_w, int fb_h,
                       rd_gl_state **out, char *err, size_t err_len)
{
    static const char *const fs_src[RD_KINDS] = {fs_sphere_src, fs_cone_src,
                                                 fs_patch_src};
    ht_status s = HT_OK;
    *out = NULL;
    rd_gl_state *g = calloc(1, sizeof *g);
    if (!g)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY, "out of memory for the renderer");
    g->fb_w = fb_w;
    g->fb_h = fb_h;
    s = load_gl(&g->gl, load, who, err, err_len);
    if (s != HT_OK)
        goto fail;
    const rd_gl *gl = &g->gl;

    GLint max_rb = 0, max_vp[2] = {0, 0};
    gl->GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_rb);
    gl->GetIntegerv(GL_MAX_VIEWPORT_DIMS, max_vp);
    if (fb_w > max_rb || fb_h > max_rb || fb_w > max_vp[0] || fb_h > max_vp[1]) {
        s = ht_fail(err, err_len, HT_ERR_SIZE,
                    "framebuffer %dx%d is over the OpenGL limits (renderbuffer %d, "
                    "viewport %dx%d)",
                    fb_w, fb_h, (int)max_rb, (int)max_vp[0], (int)max_vp[1]);
        goto fail;
    }

    /* framebuffer: R32F camera z in mm, and a float depth buffer (the only
     * framebuffer drawn to: an EGL surfaceless context has no default one) */
    gl->GenFramebuffers(1, &g->fbo);
    gl->GenRenderbuffers(1, &g->rb_color);
    gl->GenRenderbuffers(1, &g->rb_depth);
    gl->BindRenderbuffer(GL_RENDERBUFFER, g->rb_color);
    gl->RenderbufferStorage(GL_RENDERBUFFER, GL_R32F, fb_w, fb_h);
    gl->BindRenderbuffer(GL_RENDERBUFFER, g->rb_depth);
    gl->RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, fb_w, fb_h);
    gl->BindFramebuffer(GL_FRAMEBUFFER, g->fbo);
    gl->FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                                g->rb_color);
    gl->FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER,
                                g->rb_depth);
    GLenum fbs = gl->CheckFramebufferStatus(GL_FRAMEBUFFER);
    if (fbs != GL_FRAMEBUFFER_COMPLETE) {
        s = ht_fail(err, err_len, HT_ERR_RENDER,
                    "framebuffer %dx%d R32F + DEPTH32F is incomplete (status 0x%04x)",
                    fb_w, fb_h, (unsigned)fbs);
        goto fail;
    }
    const GLenum draw_buf = GL_COLOR_ATTACHMENT0;
    gl->DrawBuffers(1, &draw_buf);
    gl->ReadBuffer(GL_COLOR_ATTACHMENT0);

    for (int k = 0; k < RD_KINDS; k++) {
        s = link_program(gl, fs_src[k], kind_name[k], &g->prog[k], err, err_len);
        if (s != HT_OK)
            goto fail;
        g->loc_cam[k] = gl->GetUniformLocation(g->prog[k], "cam");
        /* roi and grid live in the vertex shader, cam in the fragment one */
        g->loc_roi[k] = gl->GetUniformLocation(g->prog[k], "roi");
        g->loc_grid[k] = gl->GetUniformLocation(g->prog[k], "grid");
    }

    for (int k = 0; k < RD_KINDS; k++)
        setup_vao(g, k);

    /* fixed state: it lives in this context, which nothing else draws with */
    gl->Enable(GL_DEPTH_TEST);
    gl->DepthFunc(GL_LESS);
    gl->Disable(GL_CULL_FACE);
    gl->Enable(GL_SCISSOR_TEST);
    gl->Viewport(0, 0, fb_w, fb_h);
    gl->PixelStorei(GL_PACK_ALIGNMENT, 4);
    gl->PixelStorei(GL_PACK_SKIP_PIXELS, 0);
    gl->PixelStorei(GL_PACK_SKIP_ROWS, 0);

    s = gl_check(gl, "while setting up the renderer", err, err_len);
    if (s != HT_OK)
        goto fail;
    *out = g;
    return HT_OK;
fail:
    rd_gl_destroy(g, 1);
    return s;
}

/* ---------------------------------------------------------------------- */
/* Render                                                                 */
/* ---------------------------------------------------------------------- */

static ht_status reserve(rd_gl_state *g, int k, size_t n, char *err, size_t err_len)
{
    if (n <= g->inst_cap[k])
        return HT_OK;
    rd_inst *p = realloc(g->inst[k], n * sizeof *p);
    if (!p)
        return ht_fail(err, err_len, HT_ERR_NO_MEMORY,
                       "out of memory for %zu %s instances", n, kind_name[k]);
    g->inst[k] = p;
    g->inst_cap[k] = n;
    return HT_OK;
}

ht_status rd_gl_prepare(rd_gl_state *g, const ht_camera *cam, const rd_roi *roi,
                        const hm_geometry *geoms, size_t n, char *err, size_t err_len)
{
    ht_status s = reserve(g, RD_SPHERE, n * HM_MAX_SPHERES, err, err_len);
    if (s == HT_OK)
        s = reserve(g, RD_CONE, n * HM_MAX_CONES, err, err_len);
    if (s == HT_OK)
        s = reserve(g, RD_PATCH, n * HM_MAX_PATCHES, err, err_len);
    for (int k = 0; k < RD_KINDS; k++)
        g->count[k] = 0;
    if (s != HT_OK)
        return s;
    /* ROI pixel (x, y) = image (u0 + x, v0 + y) has its centre at window
     * (x + .5, y + .5) of its tile */
    const rd_view vw = rd_view_of(cam, roi);
    for (size_t i = 0; i < n; i++) {
        const hm_geometry *geo = &geoms[i];
        for (int k = 0; k < RD_KINDS; k++)
            for (int j = 0; j < rd_prim_count(geo, k); j++)
                g->count[k] += (size_t)rd_fill(&g->inst[k][g->count[k]], geo, k, j, (int)i,
                                               &vw);
    }
    return HT_OK;
}

ht_status rd_gl_draw(rd_gl_state *g, const ht_camera *cam, const rd_roi *roi,
                     const rd_layout *layout, float *out, char *err, size_t err_len)
{
    const rd_gl *gl = &g->gl;
    gl->GetError(); /* start clean */
    const int grid_w = layout->pitch, grid_h = layout->rows * roi->h;
    gl->BindFramebuffer(GL_FRAMEBUFFER, g->fbo);
    /* clear only what is read back */
    gl->Scissor(0, 0, grid_w, grid_h);
    const GLfloat zero[4] = {0, 0, 0, 0}, one = 1.0f;
    gl->ClearBufferfv(GL_COLOR, 0, zero);
    gl->ClearBufferfv(GL_DEPTH, 0, &one);

    for (int k = 0; k < RD_KINDS; k++) {
        if (g->count[k] == 0)
            continue;
        gl->UseProgram(g->prog[k]);
        gl->Uniform4f(g->loc_cam[k], (GLfloat)cam->fx, (GLfloat)cam->fy,
                      (GLfloat)cam->cx, (GLfloat)cam->cy);
        gl->Uniform4i(g->loc_roi[k], roi->u0, roi->v0, roi->w, roi->h);
        gl->Uniform3i(g->loc_grid[k], layout->cols, g->fb_w, g->fb_h);
        gl->BindVertexArray(g->vao[k]);
        gl->BindBuffer(GL_ARRAY_BUFFER, g->inst_vbo[k]);
        gl->BufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(g->count[k] * sizeof(rd_inst)),
                       g->inst[k], GL_STREAM_DRAW);
        gl->DrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, (GLsizei)g->count[k]);
    }
    gl->BindVertexArray(0);

    /* the depth comes back through glReadPixels of the R32F attachment,
     * never from a context's own depth buffer (OSMesaGetDepthBuffer) */
    gl->PixelStorei(GL_PACK_ROW_LENGTH, layout->pitch);
    gl->ReadPixels(0, 0, grid_w, grid_h, GL_RED, GL_FLOAT, out);
    return gl_check(gl, "while rendering", err, err_len);
}
