/* The renderer tests' independent oracle: the nearest intersection of a
 * pixel's ray with a pose's quadrics (hm_geometry), solved here in double
 * precision from the surfaces' definitions in hand_model.h, with none of
 * render_prims.c's packing or the backends' float arithmetic.
 * test_render compares each backend's tiles with it; test_track_oracle
 * renders whole frames with it and tracks them. */
#ifndef HT_TEST_RAYCAST_ORACLE_H
#define HT_TEST_RAYCAST_ORACLE_H

#include <math.h>

#include "hand_model.h"

/* A pixel may differ in coverage only where its ray passes within this
 * relative distance of the surface's outline (radius, length, cut plane). */
#ifndef GRAZE_REL
#define GRAZE_REL 1e-3
#endif

/* ---------------------------------------------------------------------- */
/* Oracle: ray (d = ((u - cx) / fx, (v - cy) / fy, 1), t = camera z)      */
/* ---------------------------------------------------------------------- */

static inline double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Smallest t > 0 among the roots of A t^2 + 2 B t + C for which ok(t). */
typedef int (*root_ok)(double t, const void *ctx);

static inline int first_root(double A, double B, double C, root_ok ok, const void *ctx,
                      double *t)
{
    double r[2];
    if (fabs(A) < 1e-14) {
        if (B == 0)
            return 0;
        r[0] = r[1] = -C / (2 * B);
    } else {
        double disc = B * B - A * C;
        if (disc < 0)
            return 0;
        double sq = sqrt(disc);
        r[0] = (-B - sq) / A;
        r[1] = (-B + sq) / A;
        if (r[0] > r[1]) {
            double x = r[0];
            r[0] = r[1];
            r[1] = x;
        }
    }
    for (int i = 0; i < 2; i++)
        if (r[i] > 0 && ok(r[i], ctx)) {
            *t = r[i];
            return 1;
        }
    return 0;
}

static inline int always(double t, const void *ctx)
{
    (void)t;
    (void)ctx;
    return 1;
}

static inline int sphere_ray(const double d[3], const double c[3], double r, double *t)
{
    return first_root(dot3(d, d), -dot3(d, c), dot3(c, c) - r * r, always, NULL, t);
}

typedef struct cone_ctx {
    double oe, de, len;
} cone_ctx;

static inline int cone_s_ok(double t, const void *ctx)
{
    const cone_ctx *c = ctx;
    double s = c->oe + t * c->de;
    return s >= 0 && s <= c->len;
}

/* Cone side from a (ra) to b (rb), solved in camera coordinates. */
static inline int cone_ray(const double d[3], const double a[3], const double b[3], double ra,
                    double rb, double *t)
{
    double e[3], o[3];
    for (int i = 0; i < 3; i++) {
        e[i] = b[i] - a[i];
        o[i] = -a[i];
    }
    double len = sqrt(dot3(e, e));
    for (int i = 0; i < 3; i++)
        e[i] /= len;
    double k = (rb - ra) / len;
    cone_ctx cc = {dot3(o, e), dot3(d, e), len};
    double rr = ra + k * cc.oe;
    double A = dot3(d, d) - cc.de * cc.de - k * k * cc.de * cc.de;
    double B = dot3(o, d) - cc.oe * cc.de - k * cc.de * rr;
    double C = dot3(o, o) - cc.oe * cc.oe - rr * rr;
    return first_root(A, B, C, cone_s_ok, &cc, t);
}

typedef struct patch_ctx {
    double osy, dsy, ylo, yhi;
} patch_ctx;

static inline int patch_y_ok(double t, const void *ctx)
{
    const patch_ctx *p = ctx;
    double sy = p->osy + t * p->dsy;
    return sy >= p->ylo && sy <= p->yhi;
}

static inline void inverse3(const double m[3][4], double inv[3][3])
{
    /* Gauss-Jordan with partial pivoting on [M | I] */
    double a[3][6];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 6; j++)
            a[i][j] = j < 3 ? m[i][j] : (j - 3 == i);
    for (int c = 0; c < 3; c++) {
        int p = c;
        for (int i = c + 1; i < 3; i++)
            if (fabs(a[i][c]) > fabs(a[p][c]))
                p = i;
        for (int j = 0; j < 6; j++) {
            double x = a[c][j];
            a[c][j] = a[p][j];
            a[p][j] = x;
        }
        double piv = a[c][c];
        for (int j = 0; j < 6; j++)
            a[c][j] /= piv;
        for (int i = 0; i < 3; i++)
            if (i != c) {
                double f = a[i][c];
                for (int j = 0; j < 6; j++)
                    a[i][j] -= f * a[c][j];
            }
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            inv[i][j] = a[i][j + 3];
}

/* Ellipsoid patch m * (s, 1), |s| = radius, ylo <= s_y <= yhi. */
static inline int patch_ray(const double d[3], const hm_patch *p, double radius, double ylo,
                     double yhi, double *t)
{
    double inv[3][3], os[3] = {0, 0, 0}, ds[3] = {0, 0, 0};
    inverse3(p->m, inv);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            os[i] -= inv[i][j] * p->m[j][3];
            ds[i] += inv[i][j] * d[j];
        }
    patch_ctx pc = {os[1], ds[1], ylo, yhi};
    return first_root(dot3(ds, ds), dot3(os, ds), dot3(os, os) - radius * radius,
                      patch_y_ok, &pc, t);
}

/* Nearest hit of the ray with the geometry; *ambiguous when some primitive's
 * coverage changes between shrinking and growing it by GRAZE_REL. */
static inline int geometry_ray(const hm_geometry *g, const double d[3], double *z,
                        int *ambiguous)
{
    int hit = 0;
    double best = INFINITY, t;
    *ambiguous = 0;
    for (int i = 0; i < g->n_spheres; i++) {
        const hm_sphere *s = &g->spheres[i];
        if (sphere_ray(d, s->c, s->r, &t) && t < best) {
            best = t;
            hit = 1;
        }
        double tt;
        if (sphere_ray(d, s->c, s->r * (1 + GRAZE_REL), &tt) !=
            sphere_ray(d, s->c, s->r * (1 - GRAZE_REL), &tt))
            *ambiguous = 1;
    }
    for (int i = 0; i < g->n_cones; i++) {
        const hm_cone *c = &g->cones[i];
        if (cone_ray(d, c->a, c->b, c->ra, c->rb, &t) && t < best) {
            best = t;
            hit = 1;
        }
        double ag[3], bg[3], as[3], bs[3], tt;
        for (int k = 0; k < 3; k++) {
            double e = GRAZE_REL * (c->b[k] - c->a[k]);
            ag[k] = c->a[k] - e;
            bg[k] = c->b[k] + e;
            as[k] = c->a[k] + e;
            bs[k] = c->b[k] - e;
        }
        if (cone_ray(d, ag, bg, c->ra * (1 + GRAZE_REL), c->rb * (1 + GRAZE_REL), &tt) !=
            cone_ray(d, as, bs, c->ra * (1 - GRAZE_REL), c->rb * (1 - GRAZE_REL), &tt))
            *ambiguous = 1;
    }
    for (int i = 0; i < g->n_patches; i++) {
        const hm_patch *p = &g->patches[i];
        if (patch_ray(d, p, 1.0, p->ylo, p->yhi, &t) && t < best) {
            best = t;
            hit = 1;
        }
        double tt;
        if (patch_ray(d, p, 1 + GRAZE_REL, p->ylo - GRAZE_REL, p->yhi + GRAZE_REL, &tt) !=
            patch_ray(d, p, 1 - GRAZE_REL, p->ylo + GRAZE_REL, p->yhi - GRAZE_REL, &tt))
            *ambiguous = 1;
    }
    *z = hit ? best : 0;
    return hit;
}

#endif
