/* Read-only name tables of the pose parameters and keypoints, used by the
 * CSV headers and by every printout. */
#include "handtrack.h"

static const char *const param_names[HT_POSE_DOF] = {
    "palm_tx",         "palm_ty",        "palm_tz",         "palm_rx",
    "palm_ry",         "palm_rz",        "thumb_cmc_flex",  "thumb_cmc_abd",
    "thumb_mcp_flex",  "thumb_ip_flex",  "index_mcp_flex",  "index_mcp_abd",
    "index_pip_flex",  "index_dip_flex", "middle_mcp_flex", "middle_mcp_abd",
    "middle_pip_flex", "middle_dip_flex", "ring_mcp_flex",  "ring_mcp_abd",
    "ring_pip_flex",   "ring_dip_flex",  "little_mcp_flex", "little_mcp_abd",
    "little_pip_flex", "little_dip_flex",
};

static const char *const keypoint_names[HT_NUM_KEYPOINTS] = {
    "wrist",      "thumb_cmc",  "thumb_mcp",  "thumb_ip",   "thumb_tip",
    "index_mcp",  "index_pip",  "index_dip",  "index_tip",  "middle_mcp",
    "middle_pip", "middle_dip", "middle_tip", "ring_mcp",   "ring_pip",
    "ring_dip",   "ring_tip",   "little_mcp", "little_pip", "little_dip",
    "little_tip",
};

const char *ht_pose_param_name(int i)
{
    return (i >= 0 && i < HT_POSE_DOF) ? param_names[i] : 0;
}

const char *ht_keypoint_name(int i)
{
    return (i >= 0 && i < HT_NUM_KEYPOINTS) ? keypoint_names[i] : 0;
}
