#include "client/lib/ground_capture.h"

#include <chrono>
#include <string>
#include <thread>

#include "absl/strings/str_format.h"
#include "common/io/ply.h"
#include "proto/api_convert.h"

namespace p2a::client {

namespace v1 = point2act::v1;

namespace {

bool NeedsDepth(v1::GroundingMode mode) {
  return mode == v1::GROUNDING_MODE_RGBD || mode == v1::GROUNDING_MODE_SINGLE_VIEW;
}

// The frames of a capture, loaded on demand: `where` names the capture in errors.
struct FrameSource {
  std::string where;
  size_t count = 0;
  std::function<absl::StatusOr<PosedFrame>(size_t)> load;
};

// Streams the frames of `source` on one session and gathers what the events carry.
absl::StatusOr<GroundedCapture> Stream(std::shared_ptr<grpc::Channel> channel,
                                       const v1::SessionConfig& config, const FrameSource& source,
                                       const EventCallback& on_event,
                                       const CaptureOptions& options) {
  // Written by the session's reader thread, read here only after Finish() has joined it.
  GroundedCapture out;
  std::string ply;
  auto gather = [&](const v1::GroundEvent& event) {
    if (event.has_points()) out.points.push_back(event.points());
    if (event.has_error() && !event.error().fatal()) out.frame_errors.push_back(event.error());
    if (event.has_cloud_ready()) {
      out.cloud_points = event.cloud_ready().num_points();
      ply = event.cloud_ready().ply();
    }
    if (on_event) on_event(event);
  };
  absl::StatusOr<std::unique_ptr<GroundingSession>> session = GroundingSession::Start(
      std::move(channel), config, gather, options.connect_timeout_s, options.call_timeout_s);
  if (!session.ok()) return session.status();

  const bool send_depth = NeedsDepth(config.mode());
  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < source.count; ++i) {
    if (i > 0 && options.frame_interval_s > 0) {
      std::this_thread::sleep_until(
          start + std::chrono::duration<double>(static_cast<double>(i) * options.frame_interval_s));
    }
    absl::StatusOr<PosedFrame> frame = source.load(i);
    if (!frame.ok()) return frame.status();  // the session is cancelled as it goes out of scope
    // A replayed frame is stamped with the time it is sent: the server's timings then measure
    // this replay, as they would a live scan.
    const double now_s =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    absl::StatusOr<v1::Frame> proto =
        MakeFrame(static_cast<int>(i), frame->color, send_depth ? frame->depth : cv::Mat(),
                  frame->pose, now_s, options.jpeg);
    if (!proto.ok()) {
      return absl::Status(
          proto.status().code(),
          absl::StrFormat("%s: frame '%s': %s", source.where, frame->id, proto.status().message()));
    }
    *proto->mutable_intrinsics() = CameraToProto(frame->camera);
    // A broken stream stops the sending; Finish() below says why.
    if (!(*session)->SendFrame(*proto).ok()) break;
    ++out.frames_sent;
    if (options.on_frame_sent) options.on_frame_sent(static_cast<int>(i));
  }
  absl::StatusOr<v1::GroundingResult> result = (*session)->Finish();
  if (!result.ok()) return result.status();
  out.result = *std::move(result);
  out.server_address = (*session)->server_address();
  if (!ply.empty()) {
    absl::StatusOr<PointCloud> cloud = DecodePly(ply, "PointCloudReady.ply");
    if (!cloud.ok()) return cloud.status();
    out.cloud = *std::move(cloud);
  }
  return out;
}

// The config as it is sent: intrinsics from the first frame where the caller gave none.
absl::Status Complete(const PinholeCamera& first_camera, v1::SessionConfig* config) {
  if (config->prompts().empty()) {
    return absl::InvalidArgumentError("config.prompts: empty; give at least one prompt");
  }
  if (!config->has_intrinsics()) *config->mutable_intrinsics() = CameraToProto(first_camera);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<GroundedCapture> GroundFrames(std::shared_ptr<grpc::Channel> channel,
                                             v1::SessionConfig config,
                                             const std::vector<PosedFrame>& frames,
                                             const EventCallback& on_event,
                                             const CaptureOptions& options) {
  if (frames.empty()) return absl::InvalidArgumentError("frames: empty; nothing to ground");
  for (size_t i = 0; i < frames.size(); ++i) {
    if (NeedsDepth(config.mode()) && frames[i].depth.empty()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "frames[%d] ('%s'): no depth, which mode %s needs (RGB-only frames: GROUNDING_MODE_RGB)",
          i, frames[i].id, v1::GroundingMode_Name(config.mode())));
    }
  }
  if (absl::Status s = Complete(frames[0].camera, &config); !s.ok()) return s;
  FrameSource source{"frames", frames.size(),
                     [&frames](size_t i) -> absl::StatusOr<PosedFrame> { return frames[i]; }};
  return Stream(std::move(channel), config, source, on_event, options);
}

absl::StatusOr<GroundedCapture> GroundDataset(std::shared_ptr<grpc::Channel> channel,
                                              v1::SessionConfig config, const Dataset& dataset,
                                              const EventCallback& on_event,
                                              const CaptureOptions& options) {
  const std::string where = dataset.dir().string();
  std::vector<size_t> indices = options.frame_indices;
  if (indices.empty()) {
    for (size_t i = 0; i < dataset.size(); ++i) indices.push_back(i);
  }
  if (indices.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat("%s: the data set has no frames", where));
  }
  for (size_t index : indices) {
    if (index >= dataset.size()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "frame_indices: %d is out of range; %s has %d frames", index, where, dataset.size()));
    }
    const FrameRecord& record = dataset.frames()[index];
    if (NeedsDepth(config.mode()) && record.depth_path.empty()) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "%s: frame '%s' has no depth, which mode %s needs (an RGB-only capture: use the RGB "
          "mode)",
          where, record.id, v1::GroundingMode_Name(config.mode())));
    }
  }
  if (absl::Status s = Complete(dataset.frames()[indices[0]].camera, &config); !s.ok()) return s;
  FrameSource source{where, indices.size(), [&](size_t i) { return dataset.Load(indices[i]); }};
  return Stream(std::move(channel), config, source, on_event, options);
}

}  // namespace p2a::client
