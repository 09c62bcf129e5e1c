/* Lookups in the distance volume CV of the observed cloud, shared by the
 * cost kernels (kernels/cost.cl, which read rendered depth tiles) and the
 * ray caster's scoring mode (kernels/render.cl, which looks its hits up
 * where it finds them): each program is built from this file followed by
 * its own.
 *
 * The lookups repeat src/cost_ref.c operation for operation, in float and
 * without contraction, so the C reference gets the same value per point;
 * only the order of the sum differs. Keep the two in step. */
#pragma OPENCL FP_CONTRACT OFF

typedef struct {
    float lox, loy, loz, hix, hiy, hiz, inv_voxel;
    int nx, ny, nz, pitch;
} vparams;

/* Clamp x to the box; returns |x - q| and leaves q in voxel units from the
 * box corner (the same numbers cost_ref.c gets). */
static inline float to_box(const vparams *p, float x, float y, float z,
                           float *gx, float *gy, float *gz)
{
    float qx = fmin(fmax(x, p->lox), p->hix);
    float qy = fmin(fmax(y, p->loy), p->hiy);
    float qz = fmin(fmax(z, p->loz), p->hiz);
    float dx = x - qx, dy = y - qy, dz = z - qz;
    *gx = (qx - p->lox) * p->inv_voxel;
    *gy = (qy - p->loy) * p->inv_voxel;
    *gz = (qz - p->loz) * p->inv_voxel;
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static inline float lookup_nearest(const vparams *p, __global const float *vol,
                                   float x, float y, float z)
{
    float gx, gy, gz;
    float out = to_box(p, x, y, z, &gx, &gy, &gz);
    int ix = clamp((int)floor(gx), 0, p->nx - 1);
    int iy = clamp((int)floor(gy), 0, p->ny - 1);
    int iz = clamp((int)floor(gz), 0, p->nz - 1);
    return out + vol[((size_t)iz * (size_t)p->ny + (size_t)iy) * (size_t)p->pitch + (size_t)ix];
}

static inline float lerp_axis(float g, int n, int *i0, int *i1)
{
    float c = fmin(fmax(g - 0.5f, 0.0f), (float)(n - 1));
    *i0 = clamp((int)floor(c), 0, n - 1);
    *i1 = *i0 + 1 < n ? *i0 + 1 : *i0;
    return c - (float)*i0;
}

static inline float lookup_trilinear(const vparams *p, __global const float *vol,
                                     float x, float y, float z)
{
    float gx, gy, gz;
    float out = to_box(p, x, y, z, &gx, &gy, &gz);
    int x0, x1, y0, y1, z0, z1;
    float tx = lerp_axis(gx, p->nx, &x0, &x1);
    float ty = lerp_axis(gy, p->ny, &y0, &y1);
    float tz = lerp_axis(gz, p->nz, &z0, &z1);
    const size_t row = (size_t)p->pitch, slab = (size_t)p->pitch * (size_t)p->ny;
    __global const float *s0 = vol + (size_t)z0 * slab, *s1 = vol + (size_t)z1 * slab;
    const size_t r0 = (size_t)y0 * row, r1 = (size_t)y1 * row;
    float c00 = s0[r0 + x0] + tx * (s0[r0 + x1] - s0[r0 + x0]);
    float c10 = s0[r1 + x0] + tx * (s0[r1 + x1] - s0[r1 + x0]);
    float c01 = s1[r0 + x0] + tx * (s1[r0 + x1] - s1[r0 + x0]);
    float c11 = s1[r1 + x0] + tx * (s1[r1 + x1] - s1[r1 + x0]);
    float c0 = c00 + ty * (c10 - c00);
    float c1 = c01 + ty * (c11 - c01);
    return out + (c0 + tz * (c1 - c0));
}

/* The same lookups on 8 points at once (one float8 lane each, the same
 * float operations as the scalar ones above). Every lane's indices are
 * clamped into the grid, so lanes that hold no model point still read
 * inside the volume; their values are dropped by the caller. */
#define GATHER8(v, i)                                                          \
    ((float8)((v)[(i).s0], (v)[(i).s1], (v)[(i).s2], (v)[(i).s3],             \
              (v)[(i).s4], (v)[(i).s5], (v)[(i).s6], (v)[(i).s7]))

static inline float8 to_box8(const vparams *p, float8 x, float8 y, float8 z,
                             float8 *gx, float8 *gy, float8 *gz)
{
    float8 qx = fmin(fmax(x, p->lox), p->hix);
    float8 qy = fmin(fmax(y, p->loy), p->hiy);
    float8 qz = fmin(fmax(z, p->loz), p->hiz);
    float8 dx = x - qx, dy = y - qy, dz = z - qz;
    *gx = (qx - p->lox) * p->inv_voxel;
    *gy = (qy - p->loy) * p->inv_voxel;
    *gz = (qz - p->loz) * p->inv_voxel;
    return sqrt(dx * dx + dy * dy + dz * dz);
}

/* The number of set lanes of a comparison mask (lanes are 0 or -1), by a
 * tree of adds: PoCL's any() and all() test lane by lane with a branch each. */
static inline int lanes_set8(int8 m)
{
    const int4 a = m.lo + m.hi;
    const int2 b = a.lo + a.hi;
    return -(b.x + b.y);
}

/* Lanes whose grid coordinate g = (x - lo) / s lies in [0.5, n - 0.5) on
 * every axis are inside the box by half a voxel, far beyond rounding: there
 * the general lookups' clamps all pass their input through, the outside
 * distance is sqrt(0) = 0, floor is truncation and x0 + 1 < n. The fast
 * paths below drop those operations only when every model lane (m) is such
 * a lane, so they return the general path's bits; the other lanes read
 * voxel 0 and are dropped by the caller. */
static inline int all_inside8(const vparams *p, float8 gx, float8 gy, float8 gz, int8 m)
{
    const int8 in = isgreaterequal(gx, 0.5f) & isless(gx, (float)p->nx - 0.5f) &
                    isgreaterequal(gy, 0.5f) & isless(gy, (float)p->ny - 0.5f) &
                    isgreaterequal(gz, 0.5f) & isless(gz, (float)p->nz - 0.5f);
    return lanes_set8(in | ~m) == 8;
}

static inline float8 lookup_nearest8(const vparams *p, __global const float *vol,
                                     float8 x, float8 y, float8 z, int8 m)
{
    {
        const float8 gx = (x - p->lox) * p->inv_voxel;
        const float8 gy = (y - p->loy) * p->inv_voxel;
        const float8 gz = (z - p->loz) * p->inv_voxel;
        if (all_inside8(p, gx, gy, gz, m)) {
            const int8 at = select((int8)0,
                                   (convert_int8(gz) * p->ny + convert_int8(gy)) * p->pitch +
                                       convert_int8(gx),
                                   m);
            return GATHER8(vol, at);
        }
    }
    float8 gx, gy, gz;
    float8 out = to_box8(p, x, y, z, &gx, &gy, &gz);
    int8 ix = clamp(convert_int8(floor(gx)), 0, p->nx - 1);
    int8 iy = clamp(convert_int8(floor(gy)), 0, p->ny - 1);
    int8 iz = clamp(convert_int8(floor(gz)), 0, p->nz - 1);
    int8 at = (iz * p->ny + iy) * p->pitch + ix;
    return out + GATHER8(vol, at);
}

static inline float8 lerp_axis8(float8 g, int n, int8 *i0, int8 *i1)
{
    float8 c = fmin(fmax(g - 0.5f, 0.0f), (float)(n - 1));
    *i0 = clamp(convert_int8(floor(c)), 0, n - 1);
    *i1 = select(*i0, *i0 + 1, *i0 + 1 < n);
    return c - convert_float8(*i0);
}

static inline float8 lookup_trilinear8(const vparams *p, __global const float *vol,
                                       float8 x, float8 y, float8 z, int8 m)
{
    {
        const float8 gx = (x - p->lox) * p->inv_voxel;
        const float8 gy = (y - p->loy) * p->inv_voxel;
        const float8 gz = (z - p->loz) * p->inv_voxel;
        if (all_inside8(p, gx, gy, gz, m)) {
            const float8 cx = gx - 0.5f, cy = gy - 0.5f, cz = gz - 0.5f;
            const int8 x0 = convert_int8(cx), y0 = convert_int8(cy), z0 = convert_int8(cz);
            const float8 tx = cx - convert_float8(x0);
            const float8 ty = cy - convert_float8(y0);
            const float8 tz = cz - convert_float8(z0);
            const int row = p->pitch, slab = p->pitch * p->ny;
            /* lanes without a model point read voxel 0 */
            const int8 at = select((int8)0, (z0 * p->ny + y0) * row + x0, m);
            __global const float *b1 = vol + 1, *br = vol + row, *br1 = vol + row + 1;
            __global const float *bs = vol + slab, *bs1 = vol + slab + 1;
            __global const float *bsr = vol + slab + row, *bsr1 = vol + slab + row + 1;
            const float8 v000 = GATHER8(vol, at), v100 = GATHER8(b1, at);
            const float8 v010 = GATHER8(br, at), v110 = GATHER8(br1, at);
            const float8 v001 = GATHER8(bs, at), v101 = GATHER8(bs1, at);
            const float8 v011 = GATHER8(bsr, at), v111 = GATHER8(bsr1, at);
            const float8 c00 = v000 + tx * (v100 - v000);
            const float8 c10 = v010 + tx * (v110 - v010);
            const float8 c01 = v001 + tx * (v101 - v001);
            const float8 c11 = v011 + tx * (v111 - v011);
            const float8 c0 = c00 + ty * (c10 - c00);
            const float8 c1 = c01 + ty * (c11 - c01);
            return c0 + tz * (c1 - c0);
        }
    }
    float8 gx, gy, gz;
    float8 out = to_box8(p, x, y, z, &gx, &gy, &gz);
    int8 x0, x1, y0, y1, z0, z1;
    float8 tx = lerp_axis8(gx, p->nx, &x0, &x1);
    float8 ty = lerp_axis8(gy, p->ny, &y0, &y1);
    float8 tz = lerp_axis8(gz, p->nz, &z0, &z1);
    const int slab = p->pitch * p->ny;
    int8 s0 = z0 * slab, s1 = z1 * slab;
    int8 r0 = y0 * p->pitch, r1 = y1 * p->pitch;
    float8 v000 = GATHER8(vol, s0 + r0 + x0), v100 = GATHER8(vol, s0 + r0 + x1);
    float8 v010 = GATHER8(vol, s0 + r1 + x0), v110 = GATHER8(vol, s0 + r1 + x1);
    float8 v001 = GATHER8(vol, s1 + r0 + x0), v101 = GATHER8(vol, s1 + r0 + x1);
    float8 v011 = GATHER8(vol, s1 + r1 + x0), v111 = GATHER8(vol, s1 + r1 + x1);
    float8 c00 = v000 + tx * (v100 - v000);
    float8 c10 = v010 + tx * (v110 - v010);
    float8 c01 = v001 + tx * (v101 - v001);
    float8 c11 = v011 + tx * (v111 - v011);
    float8 c0 = c00 + ty * (c10 - c00);
    float8 c1 = c01 + ty * (c11 - c01);
    return out + (c0 + tz * (c1 - c0));
}
