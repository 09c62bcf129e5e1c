/* Depth tiles of a batch of poses, ray-cast on the OpenCL device: the
 * OpenCL backend of the depth renderer (src/render_cl.c).
 *
 * The same exact ray tests as the OSMesa backend's fragment shaders
 * (src/render_osmesa.c), on the same float parameters of each primitive
 * (src/render_prims.c): the ray through pixel u's centre is
 * d = ((u - cx) / fx, (v - cy) / fy, 1), so the ray parameter is camera z,
 * and each test re-bases the ray at t0, the point nearest the primitive's
 * centre, so that float keeps its precision.
 *
 * One work-item draws a block of 16 x RD_BLOCK_ROWS pixels of one tile,
 * 16 pixels of a row at once as float16 vectors (PoCL does not vectorise
 * across work-items for branchy code; the explicit width does). The
 * block first keeps the primitives of its tile whose pixel box meets it,
 * then ray-casts each row against those. The nearest hit wins; no hit is
 * depth 0.
 *
 * Primitive record (RD_CL_FLOATS floats): q0..q3 (16 floats, as the
 * shaders' q0..q3), then the pixel box x0, y0, x1, y1 (inclusive, tile
 * pixel coordinates), then the kind (0 sphere, 1 cone, 2 patch) and 3
 * floats of padding. tile_first[k] .. tile_first[k + 1] - 1 are tile k's
 * primitives. Both come in one buffer (the host's arena): the records at
 * at.x floats into it, the int offsets at at.y.
 *
 * A batch whose poses share primitives (a finger sweep moves one finger, a
 * finger step leaves the palm) is drawn in two launches: first the shared
 * primitives alone into one base tile, then each tile's own primitives
 * over that base (base_pitch > 0: every tile starts from the base's depth
 * instead of no hit). The nearest hit of a pixel is the same float either
 * way.
 *
 * Scoring (mode > 0): instead of writing depth, each block looks its model
 * pixels up in the distance volume where it finds them (the lookups of
 * kernels/lookup.cl, which this file follows in the program) and writes
 * one partial (F's sum, the model pixel count, the data sum or the pixels
 * both show, 0) per block: no depth tile is stored or read back. The host
 * adds a tile's partials in double. The per-pixel values are those of the
 * cost kernels (kernels/cost.cl) on the depth this kernel writes in mode
 * 0, operation for operation; only the order of the sums differs. */

/* lookup.cl turned contraction off; the ray tests are built with it on
 * (OpenCL's default), as they always were */
#pragma OPENCL FP_CONTRACT ON

#define RD_CL_FLOATS 24
#ifndef RD_BLOCK_ROWS /* the host's -D: 16 on a CPU device, else 4 */
#define RD_BLOCK_ROWS 4
#endif
#define RD_MAX_KEPT 64

typedef float16 vf;
typedef int16 vi;

/* Roots of A tau^2 + 2 B tau + C = 0 per lane, lo <= hi; ok where real. */
static vi roots16(vf A, vf B, vf C, vf *lo, vf *hi)
{
    const vf disc = B * B - A * C;
    vi ok = disc >= 0.0f;
    const vf sq = sqrt(fmax(disc, 0.0f));
    const vf q = -(B + select(-sq, sq, B >= 0.0f));
    ok &= q != 0.0f;
    const vf r1 = q / A, r2 = C / select((vf)1.0f, q, ok);
    *lo = fmin(r1, r2);
    *hi = fmax(r1, r2);
    return ok;
}

static void sphere16(__global const float *p, vf dx, float dy, vf dd, vf *z)
{
    const float cx = p[0], cy = p[1], cz = p[2], r = p[3];
    const vf t0 = (cx * dx + cy * dy + cz) / dd;
    const vf ox = t0 * dx - cx, oy = t0 * dy - cy, oz = t0 - cz;
    const vf disc = r * r - (ox * ox + oy * oy + oz * oz);
    const vf t = t0 - sqrt(fmax(disc, 0.0f) / dd);
    const vi hit = (disc >= 0.0f) & (t > 0.0f) & (t < *z);
    *z = select(*z, t, hit);
}

static void cone16(__global const float *p, vf dx, float dy, vf dd, vf *z)
{
    /* q0 = (a, ra), q1 = (unit axis e, length L), q2 = (midpoint, k) */
    const float ax = p[0], ay = p[1], az = p[2], ra = p[3];
    const float ex = p[4], ey = p[5], ez = p[6], L = p[7];
    const float mx = p[8], my = p[9], mz = p[10], k = p[11];
    const vf t0 = (mx * dx + my * dy + mz) / dd;
    const vf ox = t0 * dx - ax, oy = t0 * dy - ay, oz = t0 - az;
    const vf oe = ox * ex + oy * ey + oz * ez, de = dx * ex + dy * ey + ez;
    const vf opx = ox - oe * ex, opy = oy - oe * ey, opz = oz - oe * ez;
    const vf dpx = dx - de * ex, dpy = dy - de * ey, dpz = 1.0f - de * ez;
    const vf rr = ra + k * oe;
    vf lo, hi;
    const vi ok = roots16(dpx * dpx + dpy * dpy + dpz * dpz - k * k * de * de,
                          opx * dpx + opy * dpy + opz * dpz - k * de * rr,
                          opx * opx + opy * opy + opz * opz - rr * rr, &lo, &hi);
    const vf s1 = oe + lo * de, t1 = t0 + lo;
    const vi in1 = (t1 > 0.0f) & (s1 >= 0.0f) & (s1 <= L);
    const vf s2 = oe + hi * de, t2 = t0 + hi;
    const vi in2 = (t2 > 0.0f) & (s2 >= 0.0f) & (s2 <= L);
    const vf t = select(t2, t1, in1);
    const vi hit = ok & (in1 | in2) & (t < *z);
    *z = select(*z, t, hit);
}

static void patch16(__global const float *p, vf dx, float dy, vf dd, vf *z)
{
    /* q0 = (translation c, ylo), q1..q3 = rows of the inverse linear part,
     * q1.w = yhi */
    const float cx = p[0], cy = p[1], cz = p[2], ylo = p[3], yhi = p[7];
    const vf t0 = (cx * dx + cy * dy + cz) / dd;
    const vf wx = t0 * dx - cx, wy = t0 * dy - cy, wz = t0 - cz;
    const vf osx = p[4] * wx + p[5] * wy + p[6] * wz;
    const vf osy = p[8] * wx + p[9] * wy + p[10] * wz;
    const vf osz = p[12] * wx + p[13] * wy + p[14] * wz;
    const vf dsx = p[4] * dx + p[5] * dy + p[6];
    const vf dsy = p[8] * dx + p[9] * dy + p[10];
    const vf dsz = p[12] * dx + p[13] * dy + p[14];
    vf lo, hi;
    const vi ok = roots16(dsx * dsx + dsy * dsy + dsz * dsz, osx * dsx + osy * dsy + osz * dsz,
                          osx * osx + osy * osy + osz * osz - 1.0f, &lo, &hi);
    const vf y1 = osy + lo * dsy, t1 = t0 + lo;
    const vi in1 = (t1 > 0.0f) & (y1 >= ylo) & (y1 <= yhi);
    const vf y2 = osy + hi * dsy, t2 = t0 + hi;
    const vi in2 = (t2 > 0.0f) & (y2 >= ylo) & (y2 <= yhi);
    const vf t = select(t2, t1, in1);
    const vi hit = ok & (in1 | in2) & (t < *z);
    *z = select(*z, t, hit);
}

/* What a scoring launch reduces (mode): F with nearest or trilinear
 * lookups, FD (trilinear, plus the data term against the observed depth),
 * the silhouette's pixel counts. Mode 0 writes depth. As src/render_cl.c. */
#define RD_MODE_DEPTH 0
#define RD_MODE_F_NEAREST 1
#define RD_MODE_F_TRILINEAR 2
#define RD_MODE_FD 3
#define RD_MODE_SILHOUETTE 4

/* Global size (ceil(w / 16), ceil(h / RD_BLOCK_ROWS), tiles).
 * cam: fx, fy, cx, cy (image pixels); roi: u0, v0, w, h; grid: cols,
 * pitch (floats per output row); base: the base tile (w x h, base_pitch
 * floats a row, 0 = no hit), read when base_pitch > 0; out: the depth
 * tiles (mode 0).
 * Scoring (mode > 0) reads: inv_f (1 / fx, 1 / fy, as float, the cost
 * kernels' cam.zw), the volume vol and its box (lo_inv, hi, dims: as
 * cost.cl's), the observed depth obs (the whole image, obs_w a row, mm,
 * 0 = no hand; FD and the silhouette), tau (FD's truncation, mm); it
 * writes block b of tile k's partial at parts[k * blocks + b], blocks =
 * the launch's first two global sizes' product, b = id1 * size0 + id0:
 * (sum of lookups, the model pixel count's bits, FD's data sum or the
 * silhouette's pixels that both show, as bits, 0). */
__kernel void render_tiles(__global const float *arena, const int2 at, const float4 cam, const int4 roi, const int2 grid,
                           __global const float *base, const int base_pitch,
                           __global float *out, const int mode, const float2 inv_f,
                           __global const float *vol, const float4 lo_inv, const float4 hi,
                           const int4 dims, __global const ushort *obs, const int obs_w,
                           const float tau, __global float4 *parts)
{
    __global const float *prims = arena + at.x;
    __global const int *tile_first = (__global const int *)(arena + at.y);
    const int bx = (int)get_global_id(0) * 16, by = (int)get_global_id(1) * RD_BLOCK_ROWS;
    const int k = (int)get_global_id(2);
    const int w = roi.z, h = roi.w;
    const size_t blocks = get_global_size(0) * get_global_size(1);
    const size_t part = (size_t)k * blocks + get_global_id(1) * get_global_size(0) +
                        get_global_id(0);
    if (bx >= w || by >= h) {
        if (mode != RD_MODE_DEPTH)
            parts[part] = (float4)(0.0f, as_float(0), 0.0f, 0.0f);
        return;
    }
    const int bx1 = bx + 15, by1 = by + RD_BLOCK_ROWS - 1;

    /* this block's primitives */
    int kept[RD_MAX_KEPT];
    int nk = 0, overflow = 0;
    const int p0 = tile_first[k], p1 = tile_first[k + 1];
    for (int i = p0; i < p1; i++) {
        __global const float *b = prims + (size_t)i * RD_CL_FLOATS + 16;
        if (b[0] > (float)bx1 || b[2] < (float)bx || b[1] > (float)by1 || b[3] < (float)by)
            continue;
        if (nk < RD_MAX_KEPT)
            kept[nk++] = i;
        else
            overflow = 1;
    }

    const vf lane = (vf)(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f, 8.0f, 9.0f, 10.0f,
                         11.0f, 12.0f, 13.0f, 14.0f, 15.0f);
    const vf dx = ((float)(roi.x + bx) + lane - cam.z) / cam.x;
    const vf dx2 = dx * dx;
    const int col = k % grid.x, row = k / grid.x;
    /* scoring: the lanes inside the ROI, the volume, the accumulators */
    const vi inside = lane < (float)(w - bx);
    const vparams vp = {lo_inv.x, lo_inv.y, lo_inv.z, hi.x, hi.y, hi.z,
                        lo_inv.w, dims.x, dims.y, dims.z, dims.w};
    const float8 lane8 = lane.lo;
    float8 s8 = 0.0f;
    vf d16 = 0.0f;
    int count = 0, both = 0;
    for (int y = by; y <= by1 && y < h; y++) {
        const float dy = ((float)(roi.y + y) - cam.w) / cam.y;
        const vf dd = dx2 + (dy * dy + 1.0f);
        vf z = (vf)INFINITY;
        if (base_pitch > 0) {
            __global const float *b = base + (size_t)y * (size_t)base_pitch + bx;
            vf zb;
            if (bx + 16 <= w) {
                zb = vload16(0, b);
            } else {
                float zz[16];
                for (int x = 0; x < 16; x++)
                    zz[x] = bx + x < w ? b[x] : 0.0f;
                zb = vload16(0, zz);
            }
            z = select(zb, z, zb == 0.0f);
        }
        const int n = overflow ? p1 - p0 : nk;
        for (int j = 0; j < n; j++) {
            const int i = overflow ? p0 + j : kept[j];
            __global const float *p = prims + (size_t)i * RD_CL_FLOATS;
            if (p[17] > (float)y || p[19] < (float)y)
                continue;
            const int kind = (int)p[20];
            if (kind == 0)
                sphere16(p, dx, dy, dd, &z);
            else if (kind == 1)
                cone16(p, dx, dy, dd, &z);
            else
                patch16(p, dx, dy, dd, &z);
        }
        z = select(z, (vf)0.0f, isinf(z));
        if (mode == RD_MODE_DEPTH) {
            __global float *o = out + (size_t)(row * h + y) * grid.y + col * w + bx;
            if (bx + 16 <= w) {
                vstore16(z, 0, o);
            } else {
                float zz[16];
                vstore16(z, 0, zz);
                for (int x = 0; bx + x < w; x++)
                    o[x] = zz[x];
            }
            continue;
        }
        const vi m = (z > 0.0f) & inside;
        const int nm = lanes_set8(m.lo) + lanes_set8(m.hi);
        if (nm == 0)
            continue;
        count += nm;
        if (mode == RD_MODE_FD || mode == RD_MODE_SILHOUETTE) {
            __global const ushort *orow =
                obs + (size_t)(roi.y + y) * (size_t)obs_w + (size_t)(roi.x + bx);
            vf zo;
            if (bx + 16 <= w) {
                zo = convert_float16(vload16(0, orow));
            } else {
                float zz[16];
                for (int x = 0; x < 16; x++)
                    zz[x] = bx + x < w ? (float)orow[x] : 0.0f;
                zo = vload16(0, zz);
            }
            const vi mo = m & (zo > 0.0f);
            if (mode == RD_MODE_SILHOUETTE) {
                both += lanes_set8(mo.lo) + lanes_set8(mo.hi);
                continue;
            }
            d16 += select((vf)0.0f, fmax(tau - fabs(zo - z), 0.0f), mo);
        }
        /* back-projection as cost.cl's: (u - cx) z / fx, (v - cy) z / fy */
        const float fy = (float)(roi.y + y) - cam.w;
        for (int hf = 0; hf < 2; hf++) {
            const int8 mh = hf ? m.hi : m.lo;
            if (lanes_set8(mh) == 0)
                continue;
            const float8 zh = hf ? z.hi : z.lo;
            const float8 u = (float)(roi.x + bx + 8 * hf) + lane8;
            const float8 px = (u - cam.z) * zh * inv_f.x;
            const float8 py = fy * zh * inv_f.y;
            const float8 v = mode == RD_MODE_F_NEAREST ? lookup_nearest8(&vp, vol, px, py, zh, mh)
                                                       : lookup_trilinear8(&vp, vol, px, py, zh, mh);
            s8 += select((float8)0.0f, v, mh);
        }
    }
    if (mode == RD_MODE_DEPTH)
        return;
    const float s = ((s8.s0 + s8.s1) + (s8.s2 + s8.s3)) + ((s8.s4 + s8.s5) + (s8.s6 + s8.s7));
    const float8 d8 = d16.lo + d16.hi;
    const float ds = ((d8.s0 + d8.s1) + (d8.s2 + d8.s3)) + ((d8.s4 + d8.s5) + (d8.s6 + d8.s7));
    parts[part] = (float4)(s, as_float(count), mode == RD_MODE_SILHOUETTE ? as_float(both) : ds,
                           0.0f);
}
