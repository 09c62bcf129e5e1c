/* libFuzzer target: the CSV readers, poses.csv (ht_poses_csv_read()) and
 * keypoints.csv (ht_keypoints_csv_read()), both on every input: first
 * counting (capacity 0), then into a buffer smaller than the count, then
 * into one that fits. */
#include "fuzz_common.h"
#include "handtrack.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Rows beyond this are only counted, to keep each run fast. */
#define FZ_MAX_ROWS 4096

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fz_write_temp(data, size, ".csv");
    char err[256];
    size_t count = 0, count2 = 0;

    ht_status s = ht_poses_csv_read(path, NULL, 0, &count, err, sizeof err);
    FZ_CHECK_STATUS(s);
    fz_check_message(err, sizeof err);
    if (s == HT_OK && count > 0 && count <= FZ_MAX_ROWS) {
        ht_pose *p = malloc(count * sizeof *p);
        if (!p)
            return 0;
        s = ht_poses_csv_read(path, p, count - 1, &count2, err, sizeof err);
        FZ_CHECK_STATUS(s);
        s = ht_poses_csv_read(path, p, count, &count2, err, sizeof err);
        FZ_CHECK_STATUS(s);
        if (s != HT_OK || count2 != count)
            abort(); /* the same file read twice must give the same answer */
        free(p);
    }

    s = ht_keypoints_csv_read(path, NULL, 0, &count, err, sizeof err);
    FZ_CHECK_STATUS(s);
    fz_check_message(err, sizeof err);
    if (s == HT_OK && count > 0 && count <= FZ_MAX_ROWS) {
        double *k = malloc(count * HT_NUM_KEYPOINTS * 3 * sizeof *k);
        if (!k)
            return 0;
        s = ht_keypoints_csv_read(path, k, count - 1, &count2, err, sizeof err);
        FZ_CHECK_STATUS(s);
        s = ht_keypoints_csv_read(path, k, count, &count2, err, sizeof err);
        FZ_CHECK_STATUS(s);
        if (s != HT_OK || count2 != count)
            abort();
        free(k);
    }
    return 0;
}
