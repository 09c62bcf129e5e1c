// The public header compiles as C++ and its functions link with C linkage.
#include <handtrack.h>

#include <cstdio>
#include <cstring>
#include <type_traits>

static_assert(std::is_trivially_copyable<ht_pose>::value, "ht_pose is plain old data");
static_assert(sizeof(ht_pose) == HT_POSE_DOF * sizeof(double), "26 doubles");
static_assert(HT_FINGER_PARAM(HT_LITTLE) + 3 == HT_POSE_DOF - 1, "pose layout");

int main()
{
    ht_camera cam;
    ht_camera_default(&cam);
    ht_tracker *t = nullptr;
    if (ht_tracker_create(&cam, nullptr, nullptr, &t) != HT_OK)
        return 1;
    ht_tracker_destroy(t);
    if (std::strcmp(ht_status_name(HT_ERR_INVALID_ARG), "HT_ERR_INVALID_ARG") != 0)
        return 1;
    std::printf("C++: libhandtrack %s\n", ht_version_string());
    return 0;
}
