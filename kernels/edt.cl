/* Exact 3D Euclidean distance transform of Meijster, Roerdink and Hesselink,
 * "A general algorithm for computing distance transforms in linear time"
 * (2000), one pass per axis, on a grid of squared integer distances.
 *
 * Layout: voxel (x, y, z) at g[(z * ny + y) * pitch + x]. The work grid holds
 * int squared distances in voxel units, EDT_INF for "no feature seen yet";
 * the last pass can turn them into float millimetres in place (the bits of a
 * float stored in the same 32-bit word), so one buffer is the whole volume.
 * EDT_INF is the bit pattern of +infinity: larger than any squared distance
 * as an int, +infinity as a float, so the row padding and untouched lines
 * read as +infinity without extra writes.
 *
 * The host passes the box of the feature voxels (y0..y1, z0..z1): lines
 * outside it hold no feature, so the column pass skips the rows outside
 * [y0, y1] x [z0, z1] and the row pass the slices outside [z0, z1]; they stay
 * EDT_INF and only the depth pass, which covers everything, reads them.
 *
 * Build options from the host (src/volume.c):
 *   EDT_LINE_MAX  longest line whose parabola stack fits in private memory;
 *                 longer lines use the *_scratch kernels and global memory.
 *   EDT_SITES_MAX the most sites edt_pass_sites() holds (the end of this
 *                 file).
 *
 * Every squared distance fits in an int: the host keeps each side <= 16384,
 * so u^2 + h(u) <= 3 * 16384^2 < 2^31 (see VOL_MAX_SIDE). */

#define EDT_INF 0x7f800000 /* as_int(INFINITY) */

#ifndef EDT_LINE_MAX
#error "EDT_LINE_MAX must be defined by the host"
#endif

/* The grid's fill with EDT_INF before the marks: work-item i writes the
 * run of `run` int4 from i * run (n4 in all). The host picks the run: a
 * long one on a CPU device (one work-item's contiguous stores, which
 * PoCL's clEnqueueFillBuffer and one int4 a work-item both took about
 * twice as long for), 1 on a GPU (neighbouring work-items, neighbouring
 * words). */
__kernel void edt_fill(__global int4 *g, uint n4, uint run)
{
    const size_t i0 = get_global_id(0) * (size_t)run, i1 = min(i0 + run, (size_t)n4);
    for (size_t i = i0; i < i1; i++)
        g[i] = (int4)EDT_INF;
}

/* Voxelization: the host has filled g with EDT_INF and computed the linear
 * (padded) index of every point's voxel, so that both backends pick exactly
 * the same feature voxels. Many points may share a voxel: a plain store of
 * the same value needs no atomics. */
__kernel void edt_mark(__global int *g, __global const uint *index, uint n)
{
    size_t i = get_global_id(0);
    if (i < n)
        g[index[i]] = 0;
}

/* Column pass (the paper's phase 1, along x): one work-item per (y, z) line.
 * In: 0 at feature voxels, EDT_INF elsewhere. Out: the squared 1D distance
 * to the nearest feature voxel on the line, EDT_INF when the line has none
 * (most lines of a hand volume: they are only read). */
__kernel void edt_pass_x(__global int *g, int nx, int ny, int y0, int y1, int z0, int z1,
                         int pitch)
{
    const int y = y0 + (int)get_global_id(0), z = z0 + (int)get_global_id(1);
    if (y > y1 || z > z1)
        return;
    __global int *line = g + ((size_t)z * (size_t)ny + (size_t)y) * (size_t)pitch;
    int first = -1;
    for (int x = 0; x < nx; x++)
        if (line[x] == 0) {
            first = x;
            break;
        }
    if (first < 0)
        return;
    /* Forward scan: distance to the nearest feature on the left. */
    int d = 0;
    for (int x = first + 1; x < nx; x++) {
        if (line[x] == 0)
            d = 0;
        else
            line[x] = ++d;
    }
    /* Backward scan: the nearest on the right, then square. Left of the first
     * feature there is none on the left (the value there is EDT_INF). */
    d = -1;
    for (int x = nx - 1; x >= 0; x--) {
        if (line[x] == 0) {
            d = 0;
            continue;
        }
        if (d >= 0)
            d++;
        int v = (x < first) ? d : ((d >= 0 && d < line[x]) ? d : line[x]);
        line[x] = v * v;
    }
}

/* Row and depth passes (phase 2, along y, then along z on its result): the
 * lower envelope of the parabolas f(u, i) = (u - i)^2 + h(i) of the finite
 * sites i of a line of n values h, h(i) = EDT_INF meaning "no site".
 *   s[q]: site of the q-th parabola of the envelope, sh[q] = h(s[q]);
 *   t[q]: first u where that parabola is the lowest.
 * Sep(i, u) = (u^2 - i^2 + h(u) - h(i)) div (2 (u - i)) is the last u where
 * site i is at least as low as site u; the numerator is >= 0 whenever it is
 * evaluated (the envelope test before it ensures f(t[q], s[q]) <= f(t[q], u)).
 * Lines are addressed as line[k * stride] for k = 0 .. n-1.
 * NAME_LAS_SAS: LAS is the address space of the line, SAS of the stacks. */
#define EDT_ENVELOPE(LAS, SAS)                                                         \
    static int edt_envelope_##LAS##_##SAS(const LAS int *line, int n, size_t stride,   \
                                          SAS int *s, SAS int *sh, SAS int *t)         \
    {                                                                                  \
        int q = -1;                                                                    \
        for (int u = 0; u < n; u++) {                                                  \
            const int hu = line[(size_t)u * stride];                                   \
            if (hu == EDT_INF)                                                         \
                continue;                                                              \
            while (q >= 0) {                                                           \
                const int a = t[q] - s[q], b = t[q] - u;                               \
                if (a * a + sh[q] > b * b + hu)                                        \
                    q--;                                                               \
                else                                                                   \
                    break;                                                             \
            }                                                                          \
            if (q < 0) {                                                               \
                q = 0;                                                                 \
                s[0] = u;                                                              \
                sh[0] = hu;                                                            \
                t[0] = 0;                                                              \
            } else {                                                                   \
                const int i = s[q];                                                    \
                const int num = u * u - i * i + hu - sh[q], den = 2 * (u - i);         \
                /* w = 1 + Sep < n  <=>  num < (n - 1) den: no division for the       \
                 * parabolas that start past the end of the line */                   \
                if (num < (n - 1) * den) {                                             \
                    q++;                                                               \
                    s[q] = u;                                                          \
                    sh[q] = hu;                                                        \
                    t[q] = 1 + edt_floor_div(num, den);                                \
                }                                                                      \
            }                                                                          \
        }                                                                              \
        return q;                                                                      \
    }

/* num div den for 0 <= num < 2^31, 0 < den: a float estimate, then exact
 * integer correction (the estimate is off by at most a few units for the
 * sizes the host allows, and the loops make it exact in any case). */
static int edt_floor_div(int num, int den)
{
    int w = (int)((float)num / (float)den);
    while (w > 0 && w * den > num)
        w--;
    while ((w + 1) * den <= num)
        w++;
    return w;
}

EDT_ENVELOPE(__global, __private)
EDT_ENVELOPE(__global, __global)
EDT_ENVELOPE(__local, __private)

/* Output over the envelope: parabola q is the lowest on u = t[q] ..
 * t[q+1]-1 (t[0] = 0), written one segment at a time so that the inner loop
 * carries no dependency. Squared distances, in place (int), or millimetres
 * (the float's bits, in place). A line without sites stays EDT_INF (int
 * mode; it cannot happen in the last pass of a non-empty grid). */
#define EDT_OUTPUT(LAS, SAS)                                                           \
    static void edt_output_##LAS##_##SAS(LAS int *line, int n, size_t stride, int q,   \
                                         const SAS int *s, const SAS int *sh,          \
                                         const SAS int *t, float voxel_mm)             \
    {                                                                                  \
        if (q < 0) {                                                                   \
            if (voxel_mm > 0.0f)                                                       \
                for (int u = 0; u < n; u++)                                            \
                    line[(size_t)u * stride] = EDT_INF;                                \
            return;                                                                    \
        }                                                                              \
        int end = n;                                                                   \
        for (; q >= 0; q--) {                                                          \
            const int sq = s[q], hq = sh[q], start = t[q];                             \
            if (voxel_mm > 0.0f) {                                                     \
                for (int u = start; u < end; u++) {                                    \
                    const int a = u - sq;                                              \
                    line[(size_t)u * stride] =                                         \
                        as_int(sqrt((float)(a * a + hq)) * voxel_mm);                  \
                }                                                                      \
            } else {                                                                   \
                for (int u = start; u < end; u++) {                                    \
                    const int a = u - sq;                                              \
                    line[(size_t)u * stride] = a * a + hq;                             \
                }                                                                      \
            }                                                                          \
            end = start;                                                               \
        }                                                                              \
    }

EDT_OUTPUT(__global, __private)
EDT_OUTPUT(__global, __global)
EDT_OUTPUT(__local, __private)

/* One work-item per line; the 2D id (a, b) picks the line starting at
 * a + b * b_stride. Row pass: a = x, b = z, b_stride = ny * pitch,
 * stride = pitch, n = ny. Depth pass: a = x, b = y, b_stride = pitch,
 * stride = ny * pitch, n = nz. voxel_mm > 0 writes millimetres, else squared
 * voxel distances. Lines b < b0 are left alone (the host's range). The
 * stacks are private (n <= EDT_LINE_MAX). */
__kernel void edt_pass_lines(__global int *g, int na, int nb, int b_stride, int n,
                             int stride, float voxel_mm, int b0)
{
    const int a = (int)get_global_id(0), b = b0 + (int)get_global_id(1);
    if (a >= na || b >= nb)
        return;
    __global int *line = g + (size_t)a + (size_t)b * (size_t)b_stride;
    int s[EDT_LINE_MAX], sh[EDT_LINE_MAX], t[EDT_LINE_MAX];
    const int q = edt_envelope___global___private(line, n, (size_t)stride, s, sh, t);
    edt_output___global___private(line, n, (size_t)stride, q, s, sh, t, voxel_mm);
}

/* The same, with the work-group's lines staged in local memory: the group
 * (L work-items along a, one b) copies its L neighbouring lines into a tile
 * of n x L values, row by row (each row is L contiguous values in global
 * memory), runs the envelopes on the tile and copies it back. Every global
 * cache line is then read and written once, whatever the stride. tile holds
 * n * L ints. */
__kernel void edt_pass_lines_tile(__global int *g, int na, int nb, int b_stride, int n,
                                  int stride, float voxel_mm, int b0, __local int *tile)
{
    const int lid = (int)get_local_id(0), L = (int)get_local_size(0);
    const int a0 = (int)get_group_id(0) * L, b = b0 + (int)get_global_id(1);
    const int w = min(L, na - a0); /* lines of this group inside the grid */
    __global int *base = g + (size_t)a0 + (size_t)b * (size_t)b_stride;
    if (b < nb)
        for (int k = lid; k < n; k += L)
            for (int c = 0; c < w; c++)
                tile[k * L + c] = base[(size_t)k * (size_t)stride + (size_t)c];
    barrier(CLK_LOCAL_MEM_FENCE);
    if (b < nb && lid < w) {
        int s[EDT_LINE_MAX], sh[EDT_LINE_MAX], t[EDT_LINE_MAX];
        __local int *line = tile + lid;
        const int q = edt_envelope___local___private(line, n, (size_t)L, s, sh, t);
        /* squared distances here; the millimetres in the copy back, where
         * the square roots run on contiguous rows (SIMD on a CPU) */
        edt_output___local___private(line, n, (size_t)L, q, s, sh, t, 0.0f);
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    if (b < nb) {
        if (voxel_mm > 0.0f) {
            for (int k = lid; k < n; k += L)
                for (int c = 0; c < w; c++) {
                    const int d2 = tile[k * L + c];
                    base[(size_t)k * (size_t)stride + (size_t)c] =
                        d2 == EDT_INF ? EDT_INF : as_int(sqrt((float)d2) * voxel_mm);
                }
        } else {
            for (int k = lid; k < n; k += L)
                for (int c = 0; c < w; c++)
                    base[(size_t)k * (size_t)stride + (size_t)c] = tile[k * L + c];
        }
    }
}

/* For lines longer than EDT_LINE_MAX: the stacks live in global scratch,
 * 3 * n ints per line. The host runs it in chunks of lines b0 ..
 * b0 + get_global_size(1) - 1 so that the scratch stays small; line (a, b)
 * uses the stacks at ((b - b0) * na + a) * 3 * n. */
__kernel void edt_pass_lines_scratch(__global int *g, int na, int nb, int b_stride, int n,
                                     int stride, float voxel_mm, __global int *scratch,
                                     int b0)
{
    const int a = (int)get_global_id(0), bl = (int)get_global_id(1), b = b0 + bl;
    if (a >= na || b >= nb)
        return;
    __global int *line = g + (size_t)a + (size_t)b * (size_t)b_stride;
    __global int *s = scratch + ((size_t)bl * (size_t)na + (size_t)a) * 3 * (size_t)n;
    __global int *sh = s + n, *t = s + 2 * (size_t)n;
    const int q = edt_envelope___global___global(line, n, (size_t)stride, s, sh, t);
    edt_output___global___global(line, n, (size_t)stride, q, s, sh, t, voxel_mm);
}

#ifndef EDT_SITES_MAX
#error "EDT_SITES_MAX must be defined by the host"
#endif

/* The row or the depth pass (Meijster's second phase) on 16 neighbouring
 * lines at once, the lanes of an int16, for a CPU device: the lines are
 * a = 16 id0 .. 16 id0 + 15 (inside the rows' pitch, a multiple of 16; a
 * lane past the grid's side reads and writes the row's padding, EDT_INF
 * either way) of b = b0 + id1. A line's sites lie in s0 .. s1, the feature
 * box's range along the pass (every h outside it is EDT_INF), at most
 * EDT_SITES_MAX of them, and the 16 lines' own range within it starts
 * and ends where one of them first and last has a site (a row pass's
 * slice holds the hand's rows at its depth only); each output u is the
 * least h(i) + (u - i)^2 over them, the lower envelope that
 * edt_envelope_*() builds, found by trying every site (m of them for each
 * of the n outputs, where the envelope is linear in n; with no branch on
 * the data, 16 lines an instruction, it is the faster on short ranges).
 * The same integers: an EDT_INF site gives EDT_INF + (u - i)^2, above
 * every finite value and below 2^31 for n < 2897 (the host's bound), and
 * the least is clamped back to EDT_INF, so a line without a site stays
 * EDT_INF. voxel_mm > 0: millimetres, as edt_pass_lines_tile() writes
 * them. */
__kernel void edt_pass_sites(__global int *g, int na, int nb, int b_stride, int n,
                             int stride, float voxel_mm, int b0, int s0, int s1)
{
    const int a = 16 * (int)get_global_id(0), b = b0 + (int)get_global_id(1);
    if (a >= na || b >= nb)
        return;
    __global int *base = g + (size_t)a + (size_t)b * (size_t)b_stride;
    int16 h[EDT_SITES_MAX];
    int m = 0, lo = s1 + 1; /* these 16 lines' sites: lo .. lo + m - 1 */
    for (int i = s0; i <= s1; i++) {
        const int16 hi = vload16(0, base + (size_t)i * (size_t)stride);
        const int has = any(hi != (int16)EDT_INF);
        if (lo > s1 && !has)
            continue; /* none yet */
        if (lo > s1)
            lo = i;
        h[i - lo] = hi;
        if (has)
            m = i - lo + 1;
    }
    /* four outputs a sweep over the sites (each site loaded once for the
     * four; eight in an array were slower, spilled) */
    for (int u = 0; u < n; u += 4) {
        int16 c0 = (int16)EDT_INF, c1 = c0, c2 = c0, c3 = c0;
        for (int j = 0; j < m; j++) {
            const int d = u - (lo + j);
            const int16 hj = h[j];
            c0 = min(c0, hj + d * d);
            c1 = min(c1, hj + (d + 1) * (d + 1));
            c2 = min(c2, hj + (d + 2) * (d + 2));
            c3 = min(c3, hj + (d + 3) * (d + 3));
        }
        const int16 c[4] = {c0, c1, c2, c3};
        for (int k = 0; k < 4 && u + k < n; k++) {
            int16 best = min(c[k], (int16)EDT_INF);
            if (voxel_mm > 0.0f) {
                const int16 mm = as_int16(sqrt(convert_float16(best)) * voxel_mm);
                best = select(mm, best, best == (int16)EDT_INF);
            }
            vstore16(best, 0, base + (size_t)(u + k) * (size_t)stride);
        }
    }
}
