/* libFuzzer target: ht_track_frame() on arbitrary depth content (see
 * fuzz_depth.h for how bytes become a 320x240 image), from the default pose.
 * One tracker for the whole run, plain-C backend (PoCL's JIT code is not
 * instrumented; the host paths are what bytes can break), prediction off so
 * that each input's result depends on that input only, and small
 * evaluation budgets so that a run gets through more inputs. */
#include <math.h>

#include "fuzz_common.h"
#include "fuzz_depth.h"
#include "handtrack.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static ht_tracker *fz_tracker;
static ht_camera fz_cam;
static uint16_t *fz_depth;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    ht_camera_default(&fz_cam);
    ht_options o;
    ht_options_default(&o);
    const char *be = getenv("HT_FUZZ_BACKEND");
    o.backend = be && !strcmp(be, "opencl") ? HT_BACKEND_OPENCL : HT_BACKEND_C;
    o.predict = 0;
    o.alternations = 1;
    o.max_evals_palm = 60;
    o.max_evals_fingers = 120;
    if (ht_tracker_create(&fz_cam, NULL, &o, &fz_tracker) != HT_OK)
        abort();
    fz_depth = malloc((size_t)fz_cam.width * fz_cam.height * sizeof *fz_depth);
    if (!fz_depth)
        abort();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_depth_from_bytes(data, size, fz_depth, fz_cam.width, fz_cam.height);
    ht_pose pose, start;
    ht_pose_default(&pose);
    start = pose;
    ht_frame_stats st;
    ht_status s = ht_track_frame(fz_tracker, fz_depth, &pose, &st);
    FZ_CHECK_STATUS(s);
    if (s == HT_OK) {
        ht_pose lo, hi;
        ht_pose_limits(&lo, &hi);
        for (int i = 0; i < HT_POSE_DOF; i++)
            if (!isfinite(pose.p[i]) || pose.p[i] < lo.p[i] || pose.p[i] > hi.p[i])
                abort(); /* a tracked pose is finite and within the limits */
    } else {
        /* documented for HT_ERR_NO_HAND; no error may leave half a pose */
        if (memcmp(&pose, &start, sizeof pose) != 0)
            abort();
        if (!ht_tracker_last_error(fz_tracker)[0] && s != HT_ERR_NO_HAND)
            abort();
    }
    return 0;
}
