/* libFuzzer target: the 16-bit PNG depth reader (ht_depth_png_size() and
 * ht_depth_png_read(), with the file's own size and with a wrong one). */
#include <zlib.h>

#include "fuzz_common.h"
#include "handtrack.h"

/* Images larger than this many pixels are only read with a wrong size:
 * allocating 8192^2 uint16 per input would make the run crawl. */
#define FZ_MAX_PIXELS (1 << 22)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* libpng rejects a chunk whose CRC does not match, so random mutations
 * would almost never get past the first chunk: rewrite every complete
 * chunk's CRC before the read (bad CRCs are libpng's own code path). */
static uint8_t *fix_crcs(const uint8_t *data, size_t size)
{
    uint8_t *d = malloc(size ? size : 1);
    if (!d)
        abort();
    memcpy(d, data, size);
    size_t off = 8; /* after the signature */
    while (off + 12 <= size) {
        uint32_t len = (uint32_t)d[off] << 24 | (uint32_t)d[off + 1] << 16 |
                       (uint32_t)d[off + 2] << 8 | d[off + 3];
        if (len > size - off - 12)
            break;
        uLong crc = crc32(0L, d + off + 4, (uInt)(4 + len));
        uint8_t *c = d + off + 8 + len;
        c[0] = (uint8_t)(crc >> 24);
        c[1] = (uint8_t)(crc >> 16);
        c[2] = (uint8_t)(crc >> 8);
        c[3] = (uint8_t)crc;
        off += 12 + (size_t)len;
    }
    return d;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t *fixed = fix_crcs(data, size);
    const char *path = fz_write_temp(fixed, size, ".png");
    free(fixed);
    char err[256];
    int w = -1, h = -1;
    ht_status s = ht_depth_png_size(path, &w, &h, err, sizeof err);
    FZ_CHECK_STATUS(s);
    if (s != HT_OK) {
        fz_check_message(err, sizeof err);
        return 0;
    }
    if (w <= 0 || h <= 0 || w > HT_MAX_IMAGE_SIDE || h > HT_MAX_IMAGE_SIDE)
        abort(); /* HT_OK promises a size within the cap */
    /* a wrong size must be refused without writing past the buffer */
    uint16_t small[4];
    s = ht_depth_png_read(path, small, w == 2 ? 1 : 2, 2, err, sizeof err);
    FZ_CHECK_STATUS(s);
    if ((size_t)w * (size_t)h > FZ_MAX_PIXELS)
        return 0;
    uint16_t *d = malloc((size_t)w * (size_t)h * sizeof *d);
    if (!d)
        return 0;
    s = ht_depth_png_read(path, d, w, h, err, sizeof err);
    FZ_CHECK_STATUS(s);
    fz_check_message(err, sizeof err);
    /* touch every pixel so that MSan/ASan see uninitialised or short writes */
    volatile unsigned sum = 0;
    if (s == HT_OK)
        for (size_t i = 0; i < (size_t)w * (size_t)h; i++)
            sum += d[i];
    free(d);
    return 0;
}
