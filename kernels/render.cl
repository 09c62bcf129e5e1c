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
 * a row's 16 pixels at once as vectors (PoCL does not vectorise across
 * work-items for branchy code; the explicit width does). The block first
 * keeps the primitives of its tile whose pixel box meets it; on each row
 * it tests those whose quad meets the row, as two half-rows of 8 lanes
 * (one AVX2 register each), each only where the quad's x-range on the
 * row reaches it. The nearest hit wins; no hit is depth 0.
 *
 * Primitive record (RD_CL_FLOATS floats): q0..q3 (16 floats, as the
 * shaders' q0..q3), then the pixel box x0, y0, x1, y1 (inclusive, tile
 * pixel coordinates), then the kind (0 sphere, 1 cone, 2 patch), then the
 * quad's x-range on a row through window y, as two pairs of its opposite
 * edges: x in [r[21] + r[23] y, r[22] + r[23] y] and [r[24] + r[26] y,
 * r[25] + r[26] y] (src/render_cl.c's edge_pair()), and 5 floats of
 * padding. tile_first[k] .. tile_first[k + 1] - 1 are tile k's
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
 * 0, operation for operation; only the order of the sums differs.
 *
 * A scored batch whose poses differ in a few primitives (a finger step
 * moves one finger a pose) comes as differences from a reference pose
 * (dl.w = RD_DELTA, see render_tiles()): the reference is one tile,
 * scored whole; every other tile casts only where its own primitives or
 * the reference's that they replace may draw, both depths there, and
 * scores the pixels whose depth changed, plus and minus. On a CPU device
 * such a batch goes to score_deltas() instead (the end of this file): a
 * work-item takes a block through every tile, casting the reference once
 * and then each tile's own primitives only. */

/* lookup.cl turned contraction off; the ray tests are built with it on
 * (OpenCL's default), as they always were */
#pragma OPENCL FP_CONTRACT ON

#define RD_CL_FLOATS 32
#ifndef RD_BLOCK_ROWS /* the host's -D: 16 on a CPU device, else 4 */
#define RD_BLOCK_ROWS 4
#endif
#define RD_MAX_KEPT 64

typedef float16 vf;
typedef int16 vi;

/* The exact ray tests, 8 lanes (one half-row of a block) at once: a
 * float8 is one AVX2 register, and a record whose quad misses a half-row
 * is not tested there. */
typedef float8 hv;
typedef int8 hi8;

/* Roots of A tau^2 + 2 B tau + C = 0 per lane, lo <= hi; ok where real. */
static hi8 roots8(hv A, hv B, hv C, hv *lo, hv *hi)
{
    const hv disc = B * B - A * C;
    hi8 ok = disc >= 0.0f;
    const hv sq = sqrt(fmax(disc, 0.0f));
    const hv q = -(B + select(-sq, sq, B >= 0.0f));
    ok &= q != 0.0f;
    const hv r1 = q / A, r2 = C / select((hv)1.0f, q, ok);
    *lo = fmin(r1, r2);
    *hi = fmax(r1, r2);
    return ok;
}

/* Each kind's exact test on one half-row: the lanes it hits (hit) and the
 * depth there (*t); the nearest-hit update is the caller's. */
static hi8 sphere8_t(__global const float *p, hv dx, float dy, hv dd, hv *t)
{
    const float cx = p[0], cy = p[1], cz = p[2], r = p[3];
    const hv t0 = (cx * dx + cy * dy + cz) / dd;
    const hv ox = t0 * dx - cx, oy = t0 * dy - cy, oz = t0 - cz;
    const hv disc = r * r - (ox * ox + oy * oy + oz * oz);
    *t = t0 - sqrt(fmax(disc, 0.0f) / dd);
    return (disc >= 0.0f) & (*t > 0.0f);
}

static hi8 cone8_t(__global const float *p, hv dx, float dy, hv dd, hv *t)
{
    /* q0 = (a, ra), q1 = (unit axis e, length L), q2 = (midpoint, k) */
    const float ax = p[0], ay = p[1], az = p[2], ra = p[3];
    const float ex = p[4], ey = p[5], ez = p[6], L = p[7];
    const float mx = p[8], my = p[9], mz = p[10], k = p[11];
    const hv t0 = (mx * dx + my * dy + mz) / dd;
    const hv ox = t0 * dx - ax, oy = t0 * dy - ay, oz = t0 - az;
    const hv oe = ox * ex + oy * ey + oz * ez, de = dx * ex + dy * ey + ez;
    const hv opx = ox - oe * ex, opy = oy - oe * ey, opz = oz - oe * ez;
    const hv dpx = dx - de * ex, dpy = dy - de * ey, dpz = 1.0f - de * ez;
    const hv rr = ra + k * oe;
    hv lo, hi;
    const hi8 ok = roots8(dpx * dpx + dpy * dpy + dpz * dpz - k * k * de * de,
                          opx * dpx + opy * dpy + opz * dpz - k * de * rr,
                          opx * opx + opy * opy + opz * opz - rr * rr, &lo, &hi);
    const hv s1 = oe + lo * de, t1 = t0 + lo;
    const hi8 in1 = (t1 > 0.0f) & (s1 >= 0.0f) & (s1 <= L);
    const hv s2 = oe + hi * de, t2 = t0 + hi;
    const hi8 in2 = (t2 > 0.0f) & (s2 >= 0.0f) & (s2 <= L);
    *t = select(t2, t1, in1);
    return ok & (in1 | in2);
}

static hi8 patch8_t(__global const float *p, hv dx, float dy, hv dd, hv *t)
{
    /* q0 = (translation c, ylo), q1..q3 = rows of the inverse linear part,
     * q1.w = yhi */
    const float cx = p[0], cy = p[1], cz = p[2], ylo = p[3], yhi = p[7];
    const hv t0 = (cx * dx + cy * dy + cz) / dd;
    const hv wx = t0 * dx - cx, wy = t0 * dy - cy, wz = t0 - cz;
    const hv osx = p[4] * wx + p[5] * wy + p[6] * wz;
    const hv osy = p[8] * wx + p[9] * wy + p[10] * wz;
    const hv osz = p[12] * wx + p[13] * wy + p[14] * wz;
    const hv dsx = p[4] * dx + p[5] * dy + p[6];
    const hv dsy = p[8] * dx + p[9] * dy + p[10];
    const hv dsz = p[12] * dx + p[13] * dy + p[14];
    hv lo, hi;
    const hi8 ok = roots8(dsx * dsx + dsy * dsy + dsz * dsz, osx * dsx + osy * dsy + osz * dsz,
                          osx * osx + osy * osy + osz * osz - 1.0f, &lo, &hi);
    const hv y1 = osy + lo * dsy, t1 = t0 + lo;
    const hi8 in1 = (t1 > 0.0f) & (y1 >= ylo) & (y1 <= yhi);
    const hv y2 = osy + hi * dsy, t2 = t0 + hi;
    const hi8 in2 = (t2 > 0.0f) & (y2 >= ylo) & (y2 <= yhi);
    *t = select(t2, t1, in1);
    return ok & (in1 | in2);
}

/* What a scoring launch reduces (mode): F with nearest or trilinear
 * lookups, FD (trilinear, plus the data term against the observed depth),
 * the silhouette's pixel counts. Mode 0 writes depth. As src/render_cl.c. */
#define RD_MODE_DEPTH 0
#define RD_MODE_F_NEAREST 1
#define RD_MODE_F_TRILINEAR 2
#define RD_MODE_FD 3
#define RD_MODE_SILHOUETTE 4

/* What a scoring launch's tiles are (dl.w, the host's RD_CL_*): whole
 * poses, or differences from a reference pose (one tile of the launch
 * being the reference itself, scored whole). */
#define RD_WHOLE 0
#define RD_DELTA 1

/* The records of the set bits of lo (records 0-31) and hi (32-63), in
 * ascending order, into list; returns how many. */
static int list_bits(__global const float *refs, uint lo, uint hi, __global const float **list)
{
    int n = 0;
    for (int h = 0; h < 2; h++)
        for (uint m = h ? hi : lo; m != 0; m &= m - 1) {
            const int r = 32 * h + 31 - (int)clz(m & (0u - m));
            list[n++] = refs + (size_t)r * RD_CL_FLOATS;
        }
    return n;
}

/* Whether record p's pixel box meets the block at (bx, by) (the host's
 * block masks test the same, src/render_cl.c's block_masks()). */
static int box_meets(__global const float *p, int bx, int by)
{
    return !(p[16] > (float)(bx + 15) || p[18] < (float)bx || p[17] > (float)(by + RD_BLOCK_ROWS - 1) ||
             p[19] < (float)by);
}

/* 16 floats of row `row` (w pixels a row, pitch floats apart) from column
 * bx, 0 past w. */
static vf load_row(__global const float *t, size_t pitch, int row, int bx, int w)
{
    __global const float *b = t + (size_t)row * pitch + bx;
    if (bx + 16 <= w)
        return vload16(0, b);
    float zz[16];
    for (int x = 0; x < 16; x++)
        zz[x] = bx + x < w ? b[x] : 0.0f;
    return vload16(0, zz);
}

/* Whether any lane of a 16-lane mask is set (lanes_set8, not any()). */
static int any16(const vi m)
{
    return lanes_set8(m.lo | m.hi) != 0;
}

static float sum8(const float8 v)
{
    return ((v.s0 + v.s1) + (v.s2 + v.s3)) + ((v.s4 + v.s5) + (v.s6 + v.s7));
}

/* The lookups of a half-row's lanes m at depth z (first image column ub,
 * fy = v - cy), back-projected as cost.cl's: (u - cx) z / fx, (v - cy) z / fy. */
static inline __attribute__((always_inline)) float8 lookups8(const int mode, const float8 z, const int8 m, const int ub,
                              const float fy, const float4 cam, const float2 inv_f,
                              const vparams *vp, __global const float *vol)
{
    const float8 lane8 = (float8)(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f);
    const float8 u = (float)ub + lane8;
    const float8 px = (u - cam.z) * z * inv_f.x;
    const float8 py = fy * z * inv_f.y;
    return mode == RD_MODE_F_NEAREST ? lookup_nearest8(vp, vol, px, py, z, m)
                                     : lookup_trilinear8(vp, vol, px, py, z, m);
}

/* The lookups of a row's lanes m at depth z (ROI row fy = v - cy, first
 * image column ub), by half-row; 0 in a half-row without lanes and under
 * the silhouette, which looks nothing up. */
static inline __attribute__((always_inline)) vf lookups16(const int mode, const vf z, const vi m, const int ub, const float fy,
                           const float4 cam, const float2 inv_f, const vparams *vp,
                           __global const float *vol)
{
    vf v = 0.0f;
    if (mode == RD_MODE_SILHOUETTE)
        return v;
    if (lanes_set8(m.lo))
        v.lo = lookups8(mode, z.lo, m.lo, ub, fy, cam, inv_f, vp, vol);
    if (lanes_set8(m.hi))
        v.hi = lookups8(mode, z.hi, m.hi, ub + 8, fy, cam, inv_f, vp, vol);
    return v;
}

/* The scoring values of one row's lanes m at depth z, their lookups v
 * given (lookups16()), added to the accumulators (zo: the observed depth
 * there, FD and the silhouette). */
static inline __attribute__((always_inline)) void score_given(const int mode, const vf z, const vi m,
                                                              const vf zo, const vf v,
                                                              const float tau, float8 *s8,
                                                              vf *d16, int *count, int *both)
{
    const int nm = lanes_set8(m.lo) + lanes_set8(m.hi);
    if (nm == 0)
        return;
    *count += nm;
    if (mode == RD_MODE_FD || mode == RD_MODE_SILHOUETTE) {
        const vi mo = m & (zo > 0.0f);
        if (mode == RD_MODE_SILHOUETTE) {
            *both += lanes_set8(mo.lo) + lanes_set8(mo.hi);
            return;
        }
        *d16 += select((vf)0.0f, fmax(tau - fabs(zo - z), 0.0f), mo);
    }
    for (int hf = 0; hf < 2; hf++) {
        const int8 mh = hf ? m.hi : m.lo;
        if (lanes_set8(mh) == 0)
            continue;
        *s8 += select((float8)0.0f, hf ? v.hi : v.lo, mh);
    }
}

/* The same, the lookups made here (ub: the block's first image column). */
static inline __attribute__((always_inline)) void score_lanes(const int mode, const vf z, const vi m, const vf zo, const int ub,
                        const float fy, const float4 cam, const float2 inv_f,
                        const vparams *vp, __global const float *vol, const float tau,
                        float8 *s8, vf *d16, int *count, int *both)
{
    if (!any16(m))
        return;
    const vf v = lookups16(mode, z, m, ub, fy, cam, inv_f, vp, vol);
    score_given(mode, z, m, zo, v, tau, s8, d16, count, both);
}

/* Which half-rows of row y (pixel centres xc0 .. xc0 + 7: bit 0, xc0 + 8
 * .. xc0 + 15: bit 1) record p's quad meets: its pixel rows, then its
 * x-range on the row (the edge pairs of src/render_cl.c's put_record()). */
static inline int row_halves(__global const float *p, const int y, const float xc0)
{
    if (p[17] > (float)y || p[19] < (float)y)
        return 0;
    const float yc = (float)y + 0.5f;
    const float xr = fmin(p[22] + p[23] * yc, p[25] + p[26] * yc);
    const float xl = fmax(p[21] + p[23] * yc, p[24] + p[26] * yc);
    return (xl <= xc0 + 7.0f && xr >= xc0 ? 1 : 0) | (xl <= xc0 + 15.0f && xr >= xc0 + 8.0f ? 2 : 0);
}

/* A difference tile's half-rows of row y (bits as row_halves()) where
 * its own records or the reference's that they replace may draw. */
static int changed_halves(__global const float *const *own, const int no,
                          __global const float *const *rep, const int nrep, const int y,
                          const float xc0)
{
    int halves = 0;
    for (int j = 0; j < no && halves != 3; j++)
        halves |= row_halves(own[j], y, xc0);
    for (int j = 0; j < nrep && halves != 3; j++)
        halves |= row_halves(rep[j], y, xc0);
    return halves;
}

/* Record p's exact test (its kind: 0 sphere, 1 cone, 2 patch) on one
 * half-row: the lanes it hits, and the depth there into *t. */
static inline __attribute__((always_inline)) hi8 hit8(__global const float *p, const int kind,
                                                      const hv dx, const float dy, const hv dd,
                                                      hv *t)
{
    return kind == 0   ? sphere8_t(p, dx, dy, dd, t)
           : kind == 1 ? cone8_t(p, dx, dy, dd, t)
                       : patch8_t(p, dx, dy, dd, t);
}

/* The same test kept where it is nearer than *z. */
static inline __attribute__((always_inline)) void test8(__global const float *p, const int kind,
                                                        const hv dx, const float dy,
                                                        const hv dd, hv *z)
{
    hv t;
    const hi8 hit = hit8(p, kind, dx, dy, dd, &t);
    *z = select(*z, t, hit & (t < *z));
}

/* The records of a list cast over the half-rows `halves` of row y (bits as
 * row_halves()), each against those its quad meets, the nearest hits into
 * z0 and z1. */
static inline __attribute__((always_inline)) void
cast_row(__global const float *const *list, const int n, const int y, const float xc0,
         const int halves, const vf dx, const float dy, const vf dd, hv *z0, hv *z1)
{
    for (int j = 0; j < n; j++) {
        __global const float *p = list[j];
        const int hm = row_halves(p, y, xc0) & halves;
        if (hm == 0)
            continue;
        const int kind = (int)p[20];
        if (hm & 1)
            test8(p, kind, dx.lo, dy, dd.lo, z0);
        if (hm & 2)
            test8(p, kind, dx.hi, dy, dd.hi, z1);
    }
}

/* The observed depth of row y's 16 pixels from ROI column bx (0 past w). */
static vf obs_row(__global const ushort *obs, const int obs_w, const int4 roi, const int y,
                  const int bx)
{
    const int w = roi.z;
    __global const ushort *orow = obs + (size_t)(roi.y + y) * (size_t)obs_w + (size_t)(roi.x + bx);
    if (bx + 16 <= w)
        return convert_float16(vload16(0, orow));
    float zz[16];
    for (int x = 0; x < 16; x++)
        zz[x] = bx + x < w ? (float)orow[x] : 0.0f;
    return vload16(0, zz);
}

/* The rows by .. by1 of a block that records list[0 .. n - 1] may draw on
 * (their pixel boxes' rows), into *y0 .. *y1 (*y0 > *y1: none). */
static void list_rows(__global const float *const *list, const int n, const int by,
                      const int by1, int *y0, int *y1)
{
    float lo = (float)by1 + 1.0f, hi = (float)by - 1.0f;
    for (int j = 0; j < n; j++) {
        lo = fmin(lo, list[j][17]);
        hi = fmax(hi, list[j][19]);
    }
    *y0 = max(by, (int)lo);
    *y1 = min(by1, (int)hi);
}

/* A block's partial (as render_tiles() writes it): the sum of lookups, the
 * model pixel count's bits, FD's data sum or the silhouette's pixels that
 * both show, as bits, and 0. */
static float4 block_partial(const int mode, const float s, const int count, const int both,
                            const float ds)
{
    return (float4)(s, as_float(count), mode == RD_MODE_SILHOUETTE ? as_float(both) : ds, 0.0f);
}

/* The partial of a block that scores nothing (block_partial() of zeros,
 * in any mode). */
#define RD_NO_PARTIAL ((float4)(0.0f, as_float(0), 0.0f, 0.0f))

/* Depth from two half-rows of nearest hits: no hit is 0. */
static vf depth_of(const hv z0, const hv z1)
{
    const vf z = (vf)(z0, z1);
    return select(z, (vf)0.0f, isinf(z));
}

/* Global size (ceil(w / 16), ceil(h / RD_BLOCK_ROWS), tiles).
 * cam: fx, fy, cx, cy (image pixels); roi: u0, v0, w, h; grid: cols,
 * pitch (floats per output row); base: the base tile (w x h, base_pitch
 * floats a row, 0 = no hit), read when base_pitch > 0; out: the depth
 * tiles (mode 0). A tile has at most RD_MAX_KEPT records, and so has
 * the reference (the host's PER_POSE).
 * Scoring (mode > 0) reads: inv_f (1 / fx, 1 / fy, as float, the cost
 * kernels' cam.zw), the volume vol and its box (lo_inv, hi, dims: as
 * cost.cl's), the observed depth obs (the whole image, obs_w a row, mm,
 * 0 = no hand; FD and the silhouette), tau (FD's truncation, mm); it
 * writes block b of tile k's partial at parts[k * blocks + b], blocks =
 * the launch's first two global sizes' product, b = id1 * size0 + id0:
 * (sum of lookups, the model pixel count's bits, FD's data sum or the
 * silhouette's pixels that both show, as bits, 0).
 * dl (scoring): dl.w = RD_WHOLE, or RD_DELTA: the reference's records at
 * dl.x floats into the arena, dl.y of them, and each tile's int4 at dl.z:
 * the mask of the reference records it replaces (x: 0-31, y: 32-63) and
 * z = 1 for the tile that is the reference itself (scored whole, no own
 * records); and at bm_at floats into the arena, an int2 a block (blocks
 * in the partials' order): the mask of the reference records whose pixel
 * box meets the block, the same for every tile (the host's
 * block_masks(), which spares each tile's blocks that test). Tile k is
 * then the reference with the masked records replaced by its own, and its
 * partials are the differences from the reference: only the rows where
 * a replacing or replaced record may draw are cast, both depths there
 * (the unchanged records once), and only the pixels whose depth changed
 * are scored, plus and minus. */
__kernel void render_tiles(__global const float *arena, const int2 at, const float4 cam, const int4 roi, const int2 grid,
                           __global const float *base, const int base_pitch,
                           __global float *out, const int mode, const float2 inv_f,
                           __global const float *vol, const float4 lo_inv, const float4 hi,
                           const int4 dims, __global const ushort *obs, const int obs_w,
                           const float tau, __global float4 *parts, const int4 dl,
                           const int bm_at)
{
    __global const float *prims = arena + at.x;
    __global const int *tile_first = (__global const int *)(arena + at.y);
    __global const float *refs = arena + dl.x;
    const int bx = (int)get_global_id(0) * 16, by = (int)get_global_id(1) * RD_BLOCK_ROWS;
    const int k = (int)get_global_id(2);
    const int w = roi.z, h = roi.w;
    const size_t blocks = get_global_size(0) * get_global_size(1);
    const size_t part = (size_t)k * blocks + get_global_id(1) * get_global_size(0) +
                        get_global_id(0);
    const int4 tile = mode != RD_MODE_DEPTH && dl.w == RD_DELTA
                          ? ((__global const int4 *)(arena + dl.z))[k]
                          : (int4)(0, 0, 0, 0);
    /* a difference tile (the reference tile itself is scored whole) */
    const int delta = mode != RD_MODE_DEPTH && dl.w == RD_DELTA && tile.z == 0;
    if (bx >= w || by >= h) {
        if (mode != RD_MODE_DEPTH)
            parts[part] = RD_NO_PARTIAL;
        return;
    }
    const int by1 = by + RD_BLOCK_ROWS - 1;

    /* this block's records: kept (a whole tile's own, or the reference's
     * that a difference tile keeps), own (a difference tile's) and rep
     * (the reference's it replaces) */
    __global const float *kept[RD_MAX_KEPT], *own[RD_MAX_KEPT], *rep[RD_MAX_KEPT];
    int nk = 0, no = 0, nrep = 0;
    const int p0 = tile_first[k], p1 = tile_first[k + 1];
    for (int i = p0; i < p1; i++) {
        __global const float *p = prims + (size_t)i * RD_CL_FLOATS;
        if (!box_meets(p, bx, by))
            continue;
        if (delta)
            own[no++] = p;
        else
            kept[nk++] = p;
    }
    if (dl.w == RD_DELTA && mode != RD_MODE_DEPTH) {
        /* the reference's records whose box meets this block: the host's
         * mask of the block (bits 0-31, 32-63), split by the tile's */
        const int2 bm = ((__global const int2 *)(arena + bm_at))[part - (size_t)k * blocks];
        const uint rl = (uint)(bm.x & tile.x), rh = (uint)(bm.y & tile.y);
        if (delta && no == 0 && (rl | rh) == 0) { /* nothing changed here */
            parts[part] = RD_NO_PARTIAL;
            return;
        }
        nrep = list_bits(refs, rl, rh, rep);
        nk += list_bits(refs, (uint)(bm.x & ~tile.x), (uint)(bm.y & ~tile.y), kept + nk);
    }

    const vf lane = (vf)(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f, 8.0f, 9.0f, 10.0f,
                         11.0f, 12.0f, 13.0f, 14.0f, 15.0f);
    const vf dx = ((float)(roi.x + bx) + lane - cam.z) / cam.x;
    const vf dx2 = dx * dx;
    const float xc0 = (float)bx + 0.5f; /* the block's first pixel centre */
    const int col = k % grid.x, row = k / grid.x;
    /* scoring: the lanes inside the ROI, the volume, the accumulators
     * (a difference tile's pixels that lost their value in the minus ones) */
    const vi inside = lane < (float)(w - bx);
    const vparams vp = {lo_inv.x, lo_inv.y, lo_inv.z, hi.x, hi.y, hi.z,
                        lo_inv.w, dims.x, dims.y, dims.z, dims.w};
    float8 s8 = 0.0f, s8m = 0.0f;
    vf d16 = 0.0f, d16m = 0.0f;
    int count = 0, both = 0, count_m = 0, both_m = 0;
    /* a whole tile scored with no base: only the rows of its kept records
     * can hold model pixels (none: nothing to score) */
    int y0 = by, y1 = by1;
    if (mode != RD_MODE_DEPTH && !delta && base_pitch == 0) {
        list_rows(kept, nk, by, by1, &y0, &y1);
        if (y0 > y1) {
            parts[part] = RD_NO_PARTIAL;
            return;
        }
    }
    for (int y = y0; y <= y1 && y < h; y++) {
        /* a difference tile: only the half-rows where a replacing or
         * replaced record may draw (elsewhere both depths are the
         * unchanged records': no difference) */
        int halves = 3;
        if (delta && !(halves = changed_halves(own, no, rep, nrep, y, xc0)))
            continue;
        const float dy = ((float)(roi.y + y) - cam.w) / cam.y;
        const vf dd = dx2 + (dy * dy + 1.0f);
        vf zi = (vf)INFINITY;
        if (base_pitch > 0) {
            const vf zb = load_row(base, (size_t)base_pitch, y, bx, w);
            zi = select(zb, zi, zb == 0.0f);
        }
        hv z0 = zi.lo, z1 = zi.hi;
        cast_row(kept, nk, y, xc0, halves, dx, dy, dd, &z0, &z1);
        vf zr = 0.0f; /* a difference tile: the reference's depth */
        if (delta) {
            hv r0 = z0, r1 = z1;
            cast_row(rep, nrep, y, xc0, halves, dx, dy, dd, &r0, &r1);
            cast_row(own, no, y, xc0, halves, dx, dy, dd, &z0, &z1);
            zr = depth_of(r0, r1);
        }
        const vf z = depth_of(z0, z1);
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
        vi m = (z > 0.0f) & inside;
        vi mr = (vi)0;
        if (delta) {
            const vi changed = (z != zr) & inside;
            m &= changed;
            mr = changed & (zr > 0.0f);
            if (!any16(m | mr))
                continue;
        } else if (!any16(m)) {
            continue;
        }
        const vf zo = mode == RD_MODE_FD || mode == RD_MODE_SILHOUETTE
                          ? obs_row(obs, obs_w, roi, y, bx)
                          : (vf)0.0f;
        const float fy = (float)(roi.y + y) - cam.w;
        score_lanes(mode, z, m, zo, roi.x + bx, fy, cam, inv_f, &vp, vol, tau, &s8, &d16,
                    &count, &both);
        if (delta)
            score_lanes(mode, zr, mr, zo, roi.x + bx, fy, cam, inv_f, &vp, vol, tau, &s8m,
                        &d16m, &count_m, &both_m);
    }
    if (mode == RD_MODE_DEPTH)
        return;
    const float s = sum8(s8), ds = sum8(d16.lo + d16.hi);
    parts[part] = delta ? block_partial(mode, s - sum8(s8m), count - count_m, both - both_m,
                                        ds - sum8(d16m.lo + d16m.hi))
                        : block_partial(mode, s, count, both, ds);
}

/* How many nearest hits of the reference a block keeps a pixel (the
 * record of each): a difference tile's unchanged depth is the nearest of
 * them whose record it keeps. */
#define RD_NEAR_K 4

/* Record p's hits on one half-row inserted into the lanes' sorted lists
 * of the RD_NEAR_K nearest (zk: depths, INFINITY where none; rk: record
 * numbers, -1), record number r. The list's first is the nearest hit, the
 * float that the nearest-hit update of test8() keeps. */
static inline __attribute__((always_inline)) void insert_near(__global const float *p,
                                                              const int kind, const int r,
                                                              const hv dx, const float dy,
                                                              const hv dd, hv *zk, hi8 *rk)
{
    hv t;
    const hi8 hit = hit8(p, kind, dx, dy, dd, &t);
    hv tc = select((hv)INFINITY, t, hit);
    hi8 rc = (hi8)r;
    for (int i = 0; i < RD_NEAR_K; i++) {
        const hi8 sw = tc < zk[i];
        const hv tz = zk[i];
        const hi8 tr = rk[i];
        zk[i] = select(zk[i], tc, sw);
        rk[i] = select(rk[i], rc, sw);
        tc = select(tc, tz, sw);
        rc = select(rc, tr, sw);
    }
}

/* The nearest of a lane's listed hits whose record is not in the mask
 * (lo: records 0-31, hi: 32-63); *open: the lanes where every listed hit
 * is in it (the unchanged depth there is not known from the list). */
static inline hv nearest_kept(const hv *zk, const hi8 *rk, const uint lo, const uint hi,
                              hi8 *open)
{
    hv z = (hv)INFINITY;
    hi8 found = (hi8)0;
    for (int i = 0; i < RD_NEAR_K; i++) {
        const hi8 r = rk[i];
        const hi8 word = select((hi8)(int)lo, (hi8)(int)hi, r >= 32);
        const hi8 in = (r >= 0) & (((word >> (r & 31)) & 1) != 0);
        const hi8 take = ~found & ~in;
        z = select(z, zk[i], take);
        found |= take;
    }
    *open = ~found;
    return z;
}

/* A batch scored as differences from its reference, as render_tiles()
 * scores one with dl.w = RD_DELTA (the same arguments, tile `tiles - 1`
 * the reference), but one work-item a block of the ROI over `per_item`
 * of the tiles: one dimension, gx * gy * ceil(tiles / per_item)
 * work-items (gx = ceil(w / 16), gy = ceil(h / RD_BLOCK_ROWS)). The
 * block casts the reference once, keeping each pixel's RD_NEAR_K nearest
 * hits with their records and the lookups at the nearest; each of its
 * difference tiles then casts only its own records, over the nearest
 * listed hit of a record that it keeps (its kept records cast only where
 * every listed hit is one it replaces), and takes the reference's depth
 * and lookups from the block. render_tiles() casts every record that
 * meets a changed half-row twice or three times (the kept ones, then the
 * replaced and its own); here a tile tests its own. The same depths and
 * values, added in the same order: the same partials, bit for bit. */
__kernel void score_deltas(__global const float *arena, const int2 at, const float4 cam,
                           const int4 roi, const int mode, const float2 inv_f,
                           __global const float *vol, const float4 lo_inv, const float4 hi,
                           const int4 dims, __global const ushort *obs, const int obs_w,
                           const float tau, __global float4 *parts, const int4 dl,
                           const int bm_at, const int tiles, const int per_item,
                           const int gx, const int gy, const int stride)
{
    /* one dimension: the block, then the chunk of tiles; blocks taken
     * `stride` apart (coprime to their count), so that any run of
     * work-items, as the device hands them out, spreads over the ROI */
    const int id = (int)get_global_id(0), nbk = gx * gy;
    const int bi = (int)(((long)(id % nbk) * stride) % nbk);
    const int ix = bi % gx, iy = bi / gx, iz = id / nbk;
    __global const float *prims = arena + at.x;
    __global const int *tile_first = (__global const int *)(arena + at.y);
    __global const float *refs = arena + dl.x;
    __global const int4 *tmask = (__global const int4 *)(arena + dl.z);
    const int bx = ix * 16, by = iy * RD_BLOCK_ROWS;
    const int w = roi.z, h = roi.w;
    const size_t blocks = (size_t)gx * (size_t)gy;
    const size_t b = (size_t)iy * (size_t)gx + (size_t)ix;
    const int k0 = iz * per_item;
    const int k1 = min(k0 + per_item, tiles);
    if (bx >= w || by >= h) {
        for (int k = k0; k < k1; k++)
            parts[(size_t)k * blocks + b] = RD_NO_PARTIAL;
        return;
    }
    const int by1 = min(by + RD_BLOCK_ROWS - 1, h - 1);
    const int2 bm = ((__global const int2 *)(arena + bm_at))[b];
    const vf lane = (vf)(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f, 8.0f, 9.0f, 10.0f,
                         11.0f, 12.0f, 13.0f, 14.0f, 15.0f);
    const vf dx = ((float)(roi.x + bx) + lane - cam.z) / cam.x;
    const vf dx2 = dx * dx;
    const float xc0 = (float)bx + 0.5f;
    const vi inside = lane < (float)(w - bx);
    const vparams vp = {lo_inv.x, lo_inv.y, lo_inv.z, hi.x, hi.y, hi.z,
                        lo_inv.w, dims.x, dims.y, dims.z, dims.w};

    /* the reference over the block: every row's lists and lookups */
    hv zk[RD_BLOCK_ROWS][2][RD_NEAR_K];
    hi8 rk[RD_BLOCK_ROWS][2][RD_NEAR_K];
    vf vref[RD_BLOCK_ROWS];
    __global const float *kept[RD_MAX_KEPT];
    const int nk = list_bits(refs, (uint)bm.x, (uint)bm.y, kept);
    int y0, y1;
    list_rows(kept, nk, by, by1, &y0, &y1);
    float8 s8 = 0.0f;
    vf d16 = 0.0f;
    int count = 0, both = 0;
    for (int y = by; y <= by1; y++) {
        const int yi = y - by;
        for (int hf = 0; hf < 2; hf++)
            for (int i = 0; i < RD_NEAR_K; i++) {
                zk[yi][hf][i] = (hv)INFINITY;
                rk[yi][hf][i] = (hi8)-1;
            }
        vref[yi] = 0.0f;
        if (y < y0 || y > y1)
            continue;
        const float dy = ((float)(roi.y + y) - cam.w) / cam.y;
        const vf dd = dx2 + (dy * dy + 1.0f);
        for (int j = 0; j < nk; j++) {
            __global const float *p = kept[j];
            const int hm = row_halves(p, y, xc0);
            if (hm == 0)
                continue;
            const int kind = (int)p[20], r = (int)((p - refs) / RD_CL_FLOATS);
            if (hm & 1)
                insert_near(p, kind, r, dx.lo, dy, dd.lo, zk[yi][0], rk[yi][0]);
            if (hm & 2)
                insert_near(p, kind, r, dx.hi, dy, dd.hi, zk[yi][1], rk[yi][1]);
        }
        const vf z = depth_of(zk[yi][0][0], zk[yi][1][0]);
        const vi m = (z > 0.0f) & inside;
        if (!any16(m))
            continue;
        const vf zo = mode == RD_MODE_FD || mode == RD_MODE_SILHOUETTE
                          ? obs_row(obs, obs_w, roi, y, bx)
                          : (vf)0.0f;
        const float fy = (float)(roi.y + y) - cam.w;
        const vf v = lookups16(mode, z, m, roi.x + bx, fy, cam, inv_f, &vp, vol);
        vref[yi] = v;
        score_given(mode, z, m, zo, v, tau, &s8, &d16, &count, &both);
    }
    if (k1 == tiles) /* the reference's own partial */
        parts[(size_t)(tiles - 1) * blocks + b] =
            block_partial(mode, sum8(s8), count, both, sum8(d16.lo + d16.hi));

    /* each difference tile */
    for (int k = k0; k < k1 && k < tiles - 1; k++) {
        const int4 tile = tmask[k];
        const uint rl = (uint)(bm.x & tile.x), rh = (uint)(bm.y & tile.y);
        __global const float *own[RD_MAX_KEPT], *rep[RD_MAX_KEPT], *keep[RD_MAX_KEPT];
        int no = 0;
        for (int i = tile_first[k]; i < tile_first[k + 1]; i++) {
            __global const float *p = prims + (size_t)i * RD_CL_FLOATS;
            if (box_meets(p, bx, by))
                own[no++] = p;
        }
        const size_t part = (size_t)k * blocks + b;
        if (no == 0 && (rl | rh) == 0) {
            parts[part] = RD_NO_PARTIAL;
            continue;
        }
        const int nrep = list_bits(refs, rl, rh, rep);
        int nkeep = -1; /* the kept records' list, made where first needed */
        float8 sp = 0.0f, sm = 0.0f;
        vf dp = 0.0f, dm = 0.0f;
        int cp = 0, bp = 0, cm = 0, bmn = 0;
        for (int y = by; y <= by1; y++) {
            const int halves = changed_halves(own, no, rep, nrep, y, xc0);
            if (!halves)
                continue;
            const int yi = y - by;
            const float dy = ((float)(roi.y + y) - cam.w) / cam.y;
            const vf dd = dx2 + (dy * dy + 1.0f);
            hv z0, z1;
            hi8 open0, open1;
            z0 = nearest_kept(zk[yi][0], rk[yi][0], rl, rh, &open0);
            z1 = nearest_kept(zk[yi][1], rk[yi][1], rl, rh, &open1);
            /* where every listed hit is replaced: the kept records cast */
            const int need = ((halves & 1) && lanes_set8(open0) ? 1 : 0) |
                             ((halves & 2) && lanes_set8(open1) ? 2 : 0);
            if (need) {
                if (nkeep < 0)
                    nkeep = list_bits(refs, (uint)(bm.x & ~tile.x), (uint)(bm.y & ~tile.y), keep);
                hv c0 = (hv)INFINITY, c1 = (hv)INFINITY;
                cast_row(keep, nkeep, y, xc0, need, dx, dy, dd, &c0, &c1);
                z0 = select(z0, c0, open0);
                z1 = select(z1, c1, open1);
            }
            cast_row(own, no, y, xc0, halves, dx, dy, dd, &z0, &z1);
            const vf z = depth_of(z0, z1);
            const vf zr = depth_of(zk[yi][0][0], zk[yi][1][0]);
            /* the half-rows cast (elsewhere both depths are the reference's) */
            const vi hv16 = (vi)((int8)((halves & 1) ? -1 : 0), (int8)((halves & 2) ? -1 : 0));
            const vi changed = (z != zr) & inside & hv16;
            const vi m = changed & (z > 0.0f), mr = changed & (zr > 0.0f);
            if (!any16(m | mr))
                continue;
            const vf zo = mode == RD_MODE_FD || mode == RD_MODE_SILHOUETTE
                              ? obs_row(obs, obs_w, roi, y, bx)
                              : (vf)0.0f;
            const float fy = (float)(roi.y + y) - cam.w;
            score_lanes(mode, z, m, zo, roi.x + bx, fy, cam, inv_f, &vp, vol, tau, &sp, &dp, &cp,
                        &bp);
            score_given(mode, zr, mr, zo, vref[yi], tau, &sm, &dm, &cm, &bmn);
        }
        parts[part] = block_partial(mode, sum8(sp) - sum8(sm), cp - cm, bp - bmn,
                                    sum8(dp.lo + dp.hi) - sum8(dm.lo + dm.hi));
    }
}
