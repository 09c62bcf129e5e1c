/* The primitives of a batch of poses as the renderer's backends draw them:
 * for each sphere, cone side and ellipsoid patch, the float parameters of
 * its exact ray test and a screen quad that holds its outline (see
 * render_prims.h). Computed in double, stored in float. */
#include "render_prims.h"

#include <math.h>
#include <string.h>

rd_view rd_view_of(const ht_camera *cam, const rd_roi *roi)
{
    /* ROI pixel (x, y) = image (u0 + x, v0 + y) has its centre at window
     * (x + .5, y + .5) of its tile */
    const rd_view vw = {cam->fx, cam->fy, cam->cx - roi->u0 + 0.5, cam->cy - roi->v0 + 0.5,
                        roi->w, roi->h};
    return vw;
}

/* Relative padding of the 3D boxes, and padding of the quads in pixels: far
 * above float rounding, so the quad surely holds the primitive's outline. */
#define RD_BOX_PAD 1e-3
#define RD_QUAD_PAD_PX 0.01
/* Box corners nearer than this (mm) cannot be projected: the quad falls back
 * to the whole tile, which is slow but still exact. */
#define RD_MIN_Z_MM 1e-3

/* min and max of finite values, inlined (libm's fmin and fmax are calls,
 * and a profile of tracking put 4% of the time in them) */
static inline double lo2(double a, double b)
{
    return b < a ? b : a;
}

static inline double hi2(double a, double b)
{
    return b > a ? b : a;
}

/* Sets in->quad to a rectangle around the projection of the box
 * t + lin * [-1,1]^3. The rectangle is aligned with the projection of the
 * box's column `axis` (or with the image axes when axis < 0), since the
 * box's outline is the hull of its projected corners. Returns 0 when the
 * rectangle misses the tile. */
static int set_quad(rd_inst *in, const double lin[3][3], const double t[3], int axis,
                    const rd_view *vw)
{
    double px[8], py[8];
    for (int c = 0; c < 8; c++) {
        double v[3] = {(c & 1) ? 1.0 : -1.0, (c & 2) ? 1.0 : -1.0, (c & 4) ? 1.0 : -1.0};
        double P[3];
        for (int i = 0; i < 3; i++)
            P[i] = t[i] + (1 + RD_BOX_PAD) *
                              (lin[i][0] * v[0] + lin[i][1] * v[1] + lin[i][2] * v[2]);
        if (!(P[2] > RD_MIN_Z_MM)) {
            const float full[8] = {0, 0, (float)vw->w, 0, 0, (float)vw->h, (float)vw->w,
                                   (float)vw->h};
            memcpy(in->quad, full, sizeof full);
            return 1;
        }
        /* one division a corner: the quad is padded far beyond the
         * rounding this moves it by */
        const double iz = 1.0 / P[2];
        px[c] = vw->fx * P[0] * iz + vw->cx;
        py[c] = vw->fy * P[1] * iz + vw->cy;
    }
    double dx = 1, dy = 0;
    if (axis >= 0) {
        double P[3], Q[3];
        for (int i = 0; i < 3; i++) {
            P[i] = t[i] + lin[i][axis];
            Q[i] = t[i] - lin[i][axis];
        }
        const double ip = 1.0 / P[2], iq = 1.0 / Q[2];
        double ex = vw->fx * (P[0] * ip - Q[0] * iq);
        double ey = vw->fy * (P[1] * ip - Q[1] * iq);
        double el = sqrt(ex * ex + ey * ey);
        if (el > 1e-6) {
            dx = ex / el;
            dy = ey / el;
        }
    }
    double smin = HUGE_VAL, smax = -HUGE_VAL, nmin = HUGE_VAL, nmax = -HUGE_VAL;
    for (int c = 0; c < 8; c++) {
        double sv = px[c] * dx + py[c] * dy, nv = -px[c] * dy + py[c] * dx;
        smin = lo2(smin, sv);
        smax = hi2(smax, sv);
        nmin = lo2(nmin, nv);
        nmax = hi2(nmax, nv);
    }
    smin -= RD_QUAD_PAD_PX;
    nmin -= RD_QUAD_PAD_PX;
    smax += RD_QUAD_PAD_PX;
    nmax += RD_QUAD_PAD_PX;
    if (axis < 0 || dy == 0) {
        /* image-aligned: clamp to the tile */
        smin = hi2(smin, 0);
        nmin = hi2(nmin, 0);
        smax = lo2(smax, vw->w);
        nmax = lo2(nmax, vw->h);
        if (!(smin < smax && nmin < nmax))
            return 0;
    }
    /* corners in strip order: (smin,nmin) (smax,nmin) (smin,nmax) (smax,nmax) */
    const double cs[4] = {smin, smax, smin, smax}, cn[4] = {nmin, nmin, nmax, nmax};
    double xlo = HUGE_VAL, xhi = -HUGE_VAL, ylo = HUGE_VAL, yhi = -HUGE_VAL;
    for (int c = 0; c < 4; c++) {
        double x = cs[c] * dx - cn[c] * dy, y = cs[c] * dy + cn[c] * dx;
        in->quad[2 * c] = (float)x;
        in->quad[2 * c + 1] = (float)y;
        xlo = lo2(xlo, x);
        xhi = hi2(xhi, x);
        ylo = lo2(ylo, y);
        yhi = hi2(yhi, y);
    }
    return xhi > 0 && xlo < vw->w && yhi > 0 && ylo < vw->h;
}

static int fill_sphere(rd_inst *in, const hm_sphere *sp, int tile, const rd_view *vw)
{
    if (!(sp->r > 0))
        return 0;
    const double lin[3][3] = {{sp->r, 0, 0}, {0, sp->r, 0}, {0, 0, sp->r}};
    if (!set_quad(in, lin, sp->c, -1, vw))
        return 0;
    for (int i = 0; i < 3; i++)
        in->p[i] = (float)sp->c[i];
    in->p[3] = (float)sp->r;
    in->tile = tile;
    return 1;
}

static int fill_cone(rd_inst *in, const hm_cone *cn, int tile, const rd_view *vw)
{
    double e[3], mid[3], n1[3], n2[3];
    double len = 0;
    for (int i = 0; i < 3; i++) {
        e[i] = cn->b[i] - cn->a[i];
        mid[i] = 0.5 * (cn->a[i] + cn->b[i]);
        len += e[i] * e[i];
    }
    len = sqrt(len);
    double rmax = cn->ra > cn->rb ? cn->ra : cn->rb;
    if (!(len > 0) || !(rmax > 0))
        return 0; /* nothing to see: the caps are spheres of their own */
    for (int i = 0; i < 3; i++)
        e[i] /= len;
    /* n1 = e x (the axis e is least aligned with), n2 = e x n1 */
    int m = fabs(e[0]) <= fabs(e[1]) ? (fabs(e[0]) <= fabs(e[2]) ? 0 : 2)
                                     : (fabs(e[1]) <= fabs(e[2]) ? 1 : 2);
    double ax[3] = {0, 0, 0};
    ax[m] = 1;
    n1[0] = e[1] * ax[2] - e[2] * ax[1];
    n1[1] = e[2] * ax[0] - e[0] * ax[2];
    n1[2] = e[0] * ax[1] - e[1] * ax[0];
    double n1l = sqrt(n1[0] * n1[0] + n1[1] * n1[1] + n1[2] * n1[2]);
    for (int i = 0; i < 3; i++)
        n1[i] /= n1l;
    n2[0] = e[1] * n1[2] - e[2] * n1[1];
    n2[1] = e[2] * n1[0] - e[0] * n1[2];
    n2[2] = e[0] * n1[1] - e[1] * n1[0];
    double lin[3][3];
    for (int i = 0; i < 3; i++) {
        lin[i][0] = 0.5 * len * e[i];
        lin[i][1] = rmax * n1[i];
        lin[i][2] = rmax * n2[i];
    }
    if (!set_quad(in, (const double(*)[3])lin, mid, 0, vw))
        return 0;
    for (int i = 0; i < 3; i++) {
        in->p[i] = (float)cn->a[i];
        in->p[4 + i] = (float)e[i];
        in->p[8 + i] = (float)mid[i];
    }
    in->p[3] = (float)cn->ra;
    in->p[7] = (float)len;
    in->p[11] = (float)((cn->rb - cn->ra) / len);
    in->tile = tile;
    return 1;
}

static int fill_patch(rd_inst *in, const hm_patch *pt, int tile, const rd_view *vw)
{
    double ylo = pt->ylo < -1 ? -1 : pt->ylo, yhi = pt->yhi > 1 ? 1 : pt->yhi;
    if (!(ylo <= yhi))
        return 0;
    const double(*m)[4] = pt->m;
    double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                 m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                 m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    double scale = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            scale = hi2(scale, fabs(m[i][j]));
    if (!(fabs(det) > 1e-12 * scale * scale * scale))
        return 0; /* flat: no area to see */
    double inv[3][3];
    inv[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
    inv[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det;
    inv[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det;
    inv[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) / det;
    inv[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
    inv[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det;
    inv[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) / det;
    inv[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det;
    inv[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det;
    /* box: s in [-1,1] x [ylo,yhi] x [-1,1], padded in y as well */
    double ymid = 0.5 * (ylo + yhi), yhalf = 0.5 * (yhi - ylo) + RD_BOX_PAD;
    double lin[3][3], t[3];
    for (int i = 0; i < 3; i++) {
        lin[i][0] = m[i][0];
        lin[i][1] = m[i][1] * yhalf;
        lin[i][2] = m[i][2];
        t[i] = m[i][3] + m[i][1] * ymid;
    }
    if (!set_quad(in, (const double(*)[3])lin, t, 1, vw))
        return 0;
    for (int i = 0; i < 3; i++) {
        in->p[i] = (float)m[i][3];
        for (int j = 0; j < 3; j++)
            in->p[4 * (i + 1) + j] = (float)inv[i][j];
    }
    in->p[3] = (float)pt->ylo;
    in->p[7] = (float)pt->yhi;
    in->tile = tile;
    return 1;
}


int rd_prim_count(const hm_geometry *g, int kind)
{
    return kind == RD_SPHERE ? g->n_spheres : kind == RD_CONE ? g->n_cones : g->n_patches;
}

int rd_fill(rd_inst *in, const hm_geometry *g, int kind, int i, int tile, const rd_view *vw)
{
    if (kind == RD_SPHERE)
        return fill_sphere(in, &g->spheres[i], tile, vw);
    if (kind == RD_CONE)
        return fill_cone(in, &g->cones[i], tile, vw);
    return fill_patch(in, &g->patches[i], tile, vw);
}
