// Grounds a recorded capture on a grounding server: a vector of posed frames, or a data set
// folder in any format common/io opens (nerfstudio transforms.json with or without depth,
// tsdf-fusion, Redwood). Frames are streamed in order on one Ground call, at a chosen pace, every
// server event is handed to a callback as it arrives, and the result comes back with what the
// events carried (the MLLM's answers, the point cloud). gRPC stays out of this header.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/lib/grounding_client.h"
#include "common/geometry/point_cloud.h"
#include "common/io/dataset.h"
#include "common/io/posed_frame.h"
#include "point2act/v1/grounding.pb.h"

namespace p2a::client {

struct CaptureOptions {
  // Pause between frames, seconds: a live scan's pace (0: as fast as the stream takes them).
  double frame_interval_s = 0;
  double connect_timeout_s = 10;
  double call_timeout_s = GroundingSession::kDefaultCallTimeoutS;  // the whole Ground call
  bool jpeg = false;  // colour as JPEG (smaller, lossy) instead of PNG
  // Data sets: the frames to send, indices into Dataset::frames(), in this order; empty: all.
  std::vector<size_t> frame_indices;
  // Called on the caller's thread after frame `index` (0, 1, ... in sending order) has gone out.
  std::function<void(int index)> on_frame_sent;
};

// What a session produced: the result and what its events carried.
struct GroundedCapture {
  point2act::v1::GroundingResult result;
  // The server that ran the session, for the calls that name it (ConnectToSessionServer).
  std::string server_address;
  int frames_sent = 0;
  // Every MLLM answer (FramePoints), in the order they arrived.
  std::vector<point2act::v1::FramePoints> points;
  // The server's non-fatal errors: frames it refused, MLLM calls that failed; the session went
  // on without them.
  std::vector<point2act::v1::GroundingError> frame_errors;
  int64_t cloud_points = -1;        // PointCloudReady's count; -1: no cloud (single-view mode)
  std::optional<PointCloud> cloud;  // decoded when config.options.stream_point_cloud was set
};

// Checks the frames against the config before anything is sent (every frame needs depth in the
// RGB-D and single-view modes), fills config.intrinsics from the first frame where unset, streams
// them and waits for the result. Errors name the frame or the field: the server's own errors
// come back with its status code and message.
absl::StatusOr<GroundedCapture> GroundFrames(std::shared_ptr<grpc::Channel> channel,
                                             point2act::v1::SessionConfig config,
                                             const std::vector<PosedFrame>& frames,
                                             const EventCallback& on_event,
                                             const CaptureOptions& options = {});

// The same for a data set folder, loading one frame at a time as it is sent (a capture of many
// high-resolution frames is not held in memory). Errors name the folder and the frame.
absl::StatusOr<GroundedCapture> GroundDataset(std::shared_ptr<grpc::Channel> channel,
                                              point2act::v1::SessionConfig config,
                                              const Dataset& dataset, const EventCallback& on_event,
                                              const CaptureOptions& options = {});

}  // namespace p2a::client
