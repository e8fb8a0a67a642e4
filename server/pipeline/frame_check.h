// A Frame from the wire checked and decoded for the pipeline: the image's size is read from its
// header before it is decoded (a small PNG can expand to gigabytes) and must fit the size the
// session was admitted for, then colour, depth, camera and pose are checked against each other
// and the server's limits (a camera within kMaxDistanceFromBaseM of W's origin). Errors are
// INVALID_ARGUMENT with a message that starts with the field, e.g.
// "frame.depth.metres_per_unit: 0 ...".
#pragma once

#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "common/io/posed_frame.h"
#include "point2act/v1/grounding.pb.h"
#include "server/pipeline/session_settings.h"

namespace p2a::server {

struct CheckedFrame {
  int index = 0;            // the client's Frame.index
  std::string color_bytes;  // as sent, for the MLLM and the export
  PosedFrame frame;         // decoded; id "frame_NNNNN" from the index
};

absl::StatusOr<CheckedFrame> CheckFrame(const point2act::v1::Frame& frame,
                                        const SessionSettings& settings,
                                        const ServerLimits& limits);

}  // namespace p2a::server
