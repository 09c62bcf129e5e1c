/* Short synthetic sequences for the tracker-level tests (test_threads,
 * test_noplatform): ground-truth poses rendered with ht_render_depth(), and
 * a helper that tracks them with a fresh tracker; and the largest keypoint
 * distance between two poses (test_tracker, test_init). Budgets are small so that
 * the sanitized suite stays quick; the tests compare runs with each other,
 * bit for bit, not with the ground truth. */
#ifndef HT_TEST_TRACK_SEQ_H
#define HT_TEST_TRACK_SEQ_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "handtrack.h"

enum { TS_MAX_FRAMES = 8 };

/* The largest distance (mm) between the 21 keypoints of two poses of the
 * default hand. */
static inline double ts_max_keypoint_error_mm(const ht_pose *a, const ht_pose *b)
{
    double ka[HT_NUM_KEYPOINTS * 3], kb[HT_NUM_KEYPOINTS * 3], worst = 0;
    ht_pose_keypoints(NULL, a, ka);
    ht_pose_keypoints(NULL, b, kb);
    for (int k = 0; k < HT_NUM_KEYPOINTS; k++) {
        const double dx = ka[3 * k] - kb[3 * k], dy = ka[3 * k + 1] - kb[3 * k + 1],
                     dz = ka[3 * k + 2] - kb[3 * k + 2];
        worst = fmax(worst, sqrt(dx * dx + dy * dy + dz * dz));
    }
    return worst;
}

typedef struct ts_seq {
    ht_camera cam;
    int frames;
    ht_pose truth[TS_MAX_FRAMES];
    uint16_t *depth; /* frames * width * height */
} ts_seq;

/* kind 0: the index and middle fingers curl while the palm drifts right;
 * kind 1: the ring and little fingers spread and curl while the palm turns
 * and comes nearer. */
static inline ht_status ts_seq_make(int kind, int frames, ts_seq *s)
{
    memset(s, 0, sizeof *s);
    ht_camera_default(&s->cam);
    s->frames = frames;
    for (int k = 0; k < frames; k++) {
        ht_pose *p = &s->truth[k];
        ht_pose_default(p);
        const double a = 0.12 * k;
        if (kind == 0) {
            p->p[HT_PALM_TX] = 2.0 * k;
            p->p[HT_INDEX_MCP_FLEX] = a;
            p->p[HT_INDEX_PIP_FLEX] = 1.5 * a;
            p->p[HT_MIDDLE_PIP_FLEX] = a;
        } else {
            p->p[HT_PALM_TZ] = 450.0 - 3.0 * k;
            p->p[HT_PALM_RZ] = 0.02 * k;
            p->p[HT_RING_MCP_ABD] = -0.5 * a;
            p->p[HT_LITTLE_MCP_ABD] = -0.8 * a;
            p->p[HT_RING_PIP_FLEX] = a;
            p->p[HT_LITTLE_PIP_FLEX] = 1.2 * a;
        }
    }
    const size_t npix = (size_t)s->cam.width * s->cam.height;
    s->depth = malloc((size_t)frames * npix * sizeof *s->depth);
    if (!s->depth)
        return HT_ERR_NO_MEMORY;
    ht_options o;
    ht_options_default(&o);
    o.backend = HT_BACKEND_C;
    ht_tracker *t = NULL;
    ht_status st = ht_tracker_create(&s->cam, NULL, &o, &t);
    if (st == HT_OK)
        st = ht_render_depth(t, s->truth, (size_t)frames, s->depth);
    ht_tracker_destroy(t);
    return st;
}

static inline void ts_seq_free(ts_seq *s)
{
    free(s->depth);
    s->depth = NULL;
}

static inline void ts_options(ht_options *o, ht_backend backend)
{
    ht_options_default(o);
    o->backend = backend;
    o->alternations = 1;
    o->max_evals_palm = 120;
    o->max_evals_fingers = 240;
}

/* Tracks every frame of s with a new tracker, from the first true pose
 * moved 5 mm and with the fingers straight; out[k] gets frame k's pose and
 * status[k] its status. Returns the first failure of create, else HT_OK. */
static inline ht_status ts_track(const ts_seq *s, ht_backend backend, ht_pose *out,
                          ht_status *status, char *device, size_t device_len)
{
    ht_options o;
    ts_options(&o, backend);
    ht_tracker *t = NULL;
    ht_status st = ht_tracker_create(&s->cam, NULL, &o, &t);
    if (st != HT_OK)
        return st;
    if (device)
        snprintf(device, device_len, "%s", ht_tracker_device(t));
    ht_pose p;
    ht_pose_default(&p);
    for (int i = 0; i < 6; i++)
        p.p[i] = s->truth[0].p[i];
    p.p[HT_PALM_TX] += 5.0;
    const size_t npix = (size_t)s->cam.width * s->cam.height;
    for (int k = 0; k < s->frames; k++) {
        status[k] = ht_track_frame(t, s->depth + (size_t)k * npix, &p, NULL);
        out[k] = p;
    }
    ht_tracker_destroy(t);
    return HT_OK;
}

#endif
