/* The primitives of a batch of poses as both renderer backends draw them
 * (render_osmesa.c's shaders, render_cl.c's kernels/render.cl): one
 * record per sphere, truncated cone side and ellipsoid patch, holding the
 * float parameters of its exact ray test and a screen quad that surely
 * holds its outline. One packing for both backends, so that they test the
 * same floats. */
#ifndef HT_RENDER_PRIMS_H
#define HT_RENDER_PRIMS_H

#include <stdint.h>

#include "hand_model.h"
#include "render.h"

enum { RD_SPHERE = 0, RD_CONE, RD_PATCH, RD_KINDS };

/* One instance: the quad's corners in ROI window coordinates (ROI pixel
 * (x, y) has its centre at (x + .5, y + .5)), in triangle-strip order; four
 * parameter vectors whose meaning depends on the kind (see the fragment
 * shaders); the tile index. */
typedef struct rd_inst {
    float quad[8];
    float p[16];
    int32_t tile;
} rd_inst;

/* Where a primitive goes: camera, ROI and the tile size. */
typedef struct rd_view {
    double fx, fy, cx, cy; /* cx, cy already in ROI window coordinates */
    double w, h;
} rd_view;

rd_view rd_view_of(const ht_camera *cam, const rd_roi *roi);

/* How many primitives of kind (RD_SPHERE, RD_CONE, RD_PATCH) g holds. */
int rd_prim_count(const hm_geometry *g, int kind);

/* Fill *in for primitive i of that kind of g, drawn in tile `tile`: 1, or 0
 * when it draws nothing in the tile (degenerate, or its quad misses it).
 * Both backends walk a pose's primitives kind by kind, i = 0, 1, ...
 * Parameters (as the shaders' q0..q3):
 *   sphere: q0 = (centre, radius)
 *   cone:   q0 = (a, ra), q1 = (unit axis e, length L), q2 = (midpoint, k =
 *           (rb - ra) / L)
 *   patch:  q0 = (translation c of the map, ylo), q1..q3 = rows of the
 *           inverse of the linear part, q1.w = yhi */
int rd_fill(rd_inst *in, const hm_geometry *g, int kind, int i, int tile, const rd_view *vw);

#endif
