/* libFuzzer target: the JSON readers, camera.json (ht_camera_read_json())
 * and the hand-shape file (ht_hand_shape_read_json()), both on every input.
 * HT_OK must come with values that pass the matching check. */
#include "fuzz_common.h"
#include "handtrack.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fz_write_temp(data, size, ".json");
    char err[256], err2[256];

    ht_camera cam;
    ht_camera_default(&cam);
    ht_status s = ht_camera_read_json(path, &cam, err, sizeof err);
    FZ_CHECK_STATUS(s);
    fz_check_message(err, sizeof err);
    if (s == HT_OK && ht_camera_check(&cam, err2, sizeof err2) != HT_OK)
        abort();

    ht_hand_shape shape, before;
    ht_hand_shape_default(&shape);
    before = shape;
    s = ht_hand_shape_read_json(path, &shape, err, sizeof err);
    FZ_CHECK_STATUS(s);
    fz_check_message(err, sizeof err);
    if (s == HT_OK && ht_hand_shape_check(&shape, err2, sizeof err2) != HT_OK)
        abort();
    /* documented: *shape is untouched on failure */
    if (s != HT_OK && memcmp(&shape, &before, sizeof shape) != 0)
        abort();
    return 0;
}
