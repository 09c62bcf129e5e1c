/* The paper's F(A, B) = (1/|B|) sum_b CV[b] (eq. 3) for a batch of poses in
 * one launch: the work-items of pose k read tile k of the rendered depth
 * (render.h's tile grid), back-project every pixel with Z > 0, look it up in
 * the distance volume and reduce to partial (sum, count) pairs for pose k;
 * the two-sided cost (cost_fd_trilinear) also sums its data term there.
 *
 * Built after kernels/lookup.cl (the lookups, in float and without
 * contraction, as src/cost_ref.c has them). */
#pragma OPENCL FP_CONTRACT OFF

/* Work-item (i, k) of a launch of global size (wg, n), local size (wg, 1),
 * reduces rows [i * rb, (i + 1) * rb) of tile k, rb = ceil(h / wg), to a
 * partial (sum, count) at k * wg + i; the host adds a pose's wg partials in
 * double. Each work-item scans whole rows of contiguous pixels with private
 * accumulators: no barriers and no local memory, which PoCL's CPU driver
 * (work-groups compiled into loops over the work-items) runs as plain loops.
 * A row goes 8 pixels at a time: a group with no model pixel costs one load
 * and a compare, the others one float8 lookup with the background lanes
 * dropped; the row's last w % 8 pixels go one by one.
 * Arguments:
 * tiles    the batch's depth in mm, 0 = no hand, tile grid `cols` wide,
 *          `pitch` floats a row, tiles of w x h at ROI corner (u0, v0);
 * cam      (cx, cy, 1/fx, 1/fy);
 * vol      the distance volume, padded layout, and its box (vparams), at
 *          most INT_MAX floats (int indices);
 * obs      the segmented observed depth (camera image, obs_w a row, mm,
 *          0 = no hand), read by FD only; tau its truncation (mm);
 * parts    wg partials per pose: (sum, the count's bits as a float, the
 *          data sum, 0), one buffer so that the host reads them back in
 *          one command. */
/* The tiles come fresh from the renderer, a tile row every `pitch` floats:
 * streams too short for the hardware prefetcher, so the scan of a row
 * waits on its loads (the hottest instruction in a perf profile of
 * tracking is the compare after a row's first load). On x86 CPUs each row
 * asks for the row COST_PREFETCH_ROWS ahead, one request per 64-byte line;
 * a prefetch never faults, past the tile or not. Elsewhere it is a no-op.
 * In interleaved runs of `httrack bench cost` it took F on fresh tiles
 * from 1.54 to 1.40 ms a 60-pose batch. */
#define COST_PREFETCH_ROWS 2
#if defined(__x86_64__) && defined(__has_builtin)
#if __has_builtin(__builtin_prefetch)
#define COST_PREFETCH_ROW(r, n)                                                \
    for (int q = 0; q < (n); q += 16)                                          \
        __builtin_prefetch((const __global void *)((r) + q), 0, 3)
#endif
#endif
#ifndef COST_PREFETCH_ROW
#define COST_PREFETCH_ROW(r, n) ((void)0)
#endif

/* The two-sided cost (FD) adds the data term's sum in the same pass: where
 * a model pixel also holds an observed hand pixel (obs > 0, the segmented
 * depth image, obs_w pixels a row, the ROI inside it), it adds
 * max(tau - |z_obs - z_model|, 0); the host turns that sum S into
 * D = (tau |O| - S) / |O|. One load more per group of 8 model pixels,
 * none for background groups. F's kernels take the same arguments and
 * leave the data sum at 0; their (sum, count) are the same bits as FD's. */
#define COST_KERNEL(NAME, LOOKUP, LOOKUP8, FD)                                 \
    __kernel void NAME(__global const float *tiles, int cols, int pitch,       \
                       int w, int h, int u0, int v0, float4 cam,               \
                       __global const float *vol, float4 lo_inv, float4 hi,    \
                       int4 dims, __global const ushort *obs, int obs_w,       \
                       float tau, __global float4 *parts)                      \
    {                                                                          \
        const int i = (int)get_global_id(0), wg = (int)get_global_size(0);     \
        const int k = (int)get_global_id(1);                                   \
        const vparams p = {lo_inv.x, lo_inv.y, lo_inv.z, hi.x, hi.y, hi.z,     \
                           lo_inv.w, dims.x, dims.y, dims.z, dims.w};          \
        __global const float *tile =                                           \
            tiles + (size_t)(k / cols) * (size_t)h * (size_t)pitch +           \
            (size_t)(k % cols) * (size_t)w;                                    \
        const int rb = (h + wg - 1) / wg;                                      \
        const int y0 = i * rb, y1 = min(h, y0 + rb);                           \
        const int w8 = w & ~7;                                                 \
        const float8 lane = (float8)(0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f,       \
                                     6.0f, 7.0f);                              \
        float8 s8 = 0.0f, d8 = 0.0f;                                           \
        float s = 0.0f, ds = 0.0f;                                             \
        int c = 0;                                                             \
        for (int y = y0; y < y1; y++) {                                        \
            __global const float *row = tile + (size_t)y * (size_t)pitch;      \
            __global const ushort *orow =                                      \
                FD ? obs + (size_t)(v0 + y) * (size_t)obs_w + (size_t)u0 : obs; \
            COST_PREFETCH_ROW(row + (size_t)COST_PREFETCH_ROWS * (size_t)pitch, w); \
            const float fy = (float)(v0 + y) - cam.y;                          \
            for (int x = 0; x < w8; x += 8) {                                  \
                const float8 z = vload8(0, row + x);                           \
                const int8 m = isgreater(z, 0.0f) & isless(z, INFINITY);       \
                const int nm = lanes_set8(m);                                  \
                if (nm == 0)                                                   \
                    continue;                                                  \
                /* (float)(u0 + x + j) is exact for |u| < 2^24 */              \
                const float8 u = (float)(u0 + x) + lane;                       \
                const float8 bx = (u - cam.x) * z * cam.z;                     \
                const float8 by = fy * z * cam.w;                              \
                const float8 v = LOOKUP8(&p, vol, bx, by, z, m);               \
                s8 += select((float8)0.0f, v, m);                              \
                c += nm;                                                       \
                if (FD) {                                                      \
                    const float8 zo = convert_float8(vload8(0, orow + x));     \
                    const int8 mo = m & isgreater(zo, 0.0f);                   \
                    d8 += select((float8)0.0f, fmax(tau - fabs(zo - z), 0.0f), mo); \
                }                                                              \
            }                                                                  \
            for (int x = w8; x < w; x++) {                                     \
                const float z = row[x];                                        \
                if (z > 0.0f && z < INFINITY) {                                \
                    const float bx = ((float)(u0 + x) - cam.x) * z * cam.z;    \
                    const float by = fy * z * cam.w;                           \
                    s += LOOKUP(&p, vol, bx, by, z);                           \
                    c++;                                                       \
                    if (FD) {                                                  \
                        const float zo = (float)orow[x];                       \
                        if (zo > 0.0f)                                         \
                            ds += fmax(tau - fabs(zo - z), 0.0f);              \
                    }                                                          \
                }                                                              \
            }                                                                  \
        }                                                                      \
        s += ((s8.s0 + s8.s1) + (s8.s2 + s8.s3)) +                             \
             ((s8.s4 + s8.s5) + (s8.s6 + s8.s7));                              \
        ds += ((d8.s0 + d8.s1) + (d8.s2 + d8.s3)) +                            \
              ((d8.s4 + d8.s5) + (d8.s6 + d8.s7));                             \
        parts[(size_t)k * (size_t)wg + (size_t)i] =                            \
            (float4)(s, as_float(c), ds, 0.0f);                                \
    }

COST_KERNEL(cost_f_nearest, lookup_nearest, lookup_nearest8, 0)
COST_KERNEL(cost_f_trilinear, lookup_trilinear, lookup_trilinear8, 0)
COST_KERNEL(cost_fd_trilinear, lookup_trilinear, lookup_trilinear8, 1)
