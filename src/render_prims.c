/* The primitives of a batch of poses as the renderer's backends draw them:
 * for each sphere, cone side and ellipsoid patch, the float parameters of
 * its exact ray test and a screen quad that holds its outline (see
 * render_prims.h). Computed in double, stored in float. */
#include "render_prims.h"
#include "util.h"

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
        smin = ht_min2(smin, sv);
        smax = ht_max2(smax, sv);
        nmin = ht_min2(nmin, nv);
        nmax = ht_max2(nmax, nv);
    }
    smin -= RD_QUAD_PAD_PX;
    nmin -= RD_QUAD_PAD_PX;
    smax += RD_QUAD_PAD_PX;
    nmax += RD_QUAD_PAD_PX;
    if (axis < 0 || dy == 0) {
        /* image-aligned: clamp to the tile */
        smin = ht_max2(smin, 0);
        nmin = ht_max2(nmin, 0);
        smax = ht_min2(smax, vw->w);
        nmax = ht_min2(nmax, vw->h);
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
        xlo = ht_min2(xlo, x);
        xhi = ht_max2(xhi, x);
        ylo = ht_min2(ylo, y);
        yhi = ht_max2(yhi, y);
    }
    return xhi > 0 && xlo < vw->w && yhi > 0 && ylo < vw->h;
}

/* set_quad() for the cube c + r [-1,1]^3 of a sphere, image-aligned (axis
 * -1), by the same operations on the same values: a corner's projected x
 * depends only on its x and z signs and y only on its y and z signs, so
 * two divisions and four projections each make the eight corners' x and
 * y (set_quad() does eight of each). */
static int set_quad_sphere(rd_inst *in, const double c[3], double r, const rd_view *vw)
{
    double smin = HUGE_VAL, smax = -HUGE_VAL, nmin = HUGE_VAL, nmax = -HUGE_VAL;
    for (int sz = -1; sz <= 1; sz += 2) {
        const double Z = c[2] + (1 + RD_BOX_PAD) * (r * sz);
        if (!(Z > RD_MIN_Z_MM)) {
            const float full[8] = {0, 0, (float)vw->w, 0, 0, (float)vw->h, (float)vw->w,
                                   (float)vw->h};
            memcpy(in->quad, full, sizeof full);
            return 1;
        }
        const double iz = 1.0 / Z;
        for (int s = -1; s <= 1; s += 2) {
            const double X = c[0] + (1 + RD_BOX_PAD) * (r * s);
            const double Y = c[1] + (1 + RD_BOX_PAD) * (r * s);
            const double px = vw->fx * X * iz + vw->cx, py = vw->fy * Y * iz + vw->cy;
            smin = ht_min2(smin, px);
            smax = ht_max2(smax, px);
            nmin = ht_min2(nmin, py);
            nmax = ht_max2(nmax, py);
        }
    }
    smin = ht_max2(smin - RD_QUAD_PAD_PX, 0);
    nmin = ht_max2(nmin - RD_QUAD_PAD_PX, 0);
    smax = ht_min2(smax + RD_QUAD_PAD_PX, vw->w);
    nmax = ht_min2(nmax + RD_QUAD_PAD_PX, vw->h);
    if (!(smin < smax && nmin < nmax))
        return 0;
    const float q[8] = {(float)smin, (float)nmin, (float)smax, (float)nmin,
                        (float)smin, (float)nmax, (float)smax, (float)nmax};
    memcpy(in->quad, q, sizeof q);
    return smax > 0 && smin < vw->w && nmax > 0 && nmin < vw->h;
}

static int fill_sphere(rd_inst *in, const hm_sphere *sp, int tile, const rd_view *vw)
{
    if (!(sp->r > 0))
        return 0;
    if (!set_quad_sphere(in, sp->c, sp->r, vw))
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
            scale = ht_max2(scale, fabs(m[i][j]));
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
