/* Turns arbitrary bytes into a depth image, for the ht_track_frame() fuzz
 * target and its regression test. Byte 0 picks the layout (mod 4), the rest
 * are uint16 little-endian values:
 *   0 repeat: the values tiled over the whole image (no values: all 0);
 *   1 pad:    the values from pixel 0 on, the rest of the image 0;
 *   2 sparse: (x, y, depth) triples of uint16, x mod width, y mod height,
 *             on a zero image;
 *   3 patch:  byte 1 is a patch width pw (0 means 1); the values are a
 *             patch of pw columns, each value drawn as 2x2 pixels, centred
 *             in the image, on a zero image.
 * An empty input is an all-zero image. */
#ifndef HT_FUZZ_DEPTH_H
#define HT_FUZZ_DEPTH_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

static inline uint16_t fz_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static inline void fz_depth_from_bytes(const uint8_t *data, size_t size, uint16_t *depth,
                                int width, int height)
{
    const size_t npix = (size_t)width * (size_t)height;
    memset(depth, 0, npix * sizeof *depth);
    if (size == 0)
        return;
    const int mode = data[0] % 4;
    const uint8_t *v = data + 1;
    size_t nv = (size - 1) / 2;
    if (mode == 0) {
        if (nv == 0)
            return;
        for (size_t i = 0; i < npix; i++)
            depth[i] = fz_u16(v + 2 * (i % nv));
    } else if (mode == 1) {
        for (size_t i = 0; i < npix && i < nv; i++)
            depth[i] = fz_u16(v + 2 * i);
    } else if (mode == 2) {
        for (size_t k = 0; k + 6 <= size - 1; k += 6) {
            size_t x = fz_u16(v + k) % (size_t)width, y = fz_u16(v + k + 2) % (size_t)height;
            depth[y * (size_t)width + x] = fz_u16(v + k + 4);
        }
    } else {
        if (size < 2)
            return;
        size_t pw = data[1] ? data[1] : 1;
        v = data + 2;
        nv = (size - 2) / 2;
        size_t ph = nv / pw;
        long x0 = width / 2 - (long)pw, y0 = height / 2 - (long)ph;
        for (size_t py = 0; py < ph; py++)
            for (size_t px = 0; px < pw; px++)
                for (int dy = 0; dy < 2; dy++)
                    for (int dx = 0; dx < 2; dx++) {
                        long x = x0 + 2 * (long)px + dx, y = y0 + 2 * (long)py + dy;
                        if (x >= 0 && y >= 0 && x < width && y < height)
                            depth[(size_t)y * (size_t)width + (size_t)x] =
                                fz_u16(v + 2 * (py * pw + px));
                    }
    }
}

#endif
