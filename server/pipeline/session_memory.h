// The memory a session will hold, estimated from its config before it starts, for the
// scheduler's admission: its field (on the field's device) and its stored frames (host memory).
#pragma once

#include <cstdint>

#include "server/pipeline/session_settings.h"

namespace p2a::server {

struct SessionMemory {
  int64_t field_bytes = 0;  // the field's arrays, on the session's device
  int64_t host_bytes = 0;   // the frames the session may keep (limits.max_frames of them)
};

// RGB-D: the TSDF volume (12 bytes a voxel plus 8 a prompt, the workspace and the floor margin
// in whole blocks). RGB: the NeRF's hash tables with their gradients and Adam moments, and a
// batch's sample records. Single view: no field. Frames at the config's intrinsics (the largest
// frame accepted without them): colour, depth and the encoded image, 11 bytes a pixel.
SessionMemory EstimateSessionMemory(const SessionSettings& settings, const ServerLimits& limits);

}  // namespace p2a::server
