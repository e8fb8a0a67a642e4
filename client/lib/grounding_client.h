// The C++ client of the grounding server: one Ground stream per session, frames sent as they are
// captured, every server event handed to a callback as it arrives, the result returned at the
// end. gRPC stays out of this header.
#pragma once

#include <functional>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"
#include "common/net/access_options.h"
#include "point2act/v1/grounding.pb.h"

namespace grpc {
class Channel;
}

namespace p2a::client {

// Called on the stream's reader thread, one event at a time, in order.
using EventCallback = std::function<void(const point2act::v1::GroundEvent&)>;

// A channel to `servers` (a grounding server or an agent; ServerTarget: host:port, a list
// "h1:p1,h2:p2", or a URI such as dns:///name:port), with TLS and a token as `access` says,
// message limits for 1280x720 colour plus depth out and a streamed point cloud in, and round_robin
// over the servers with health checking (BalancedServiceConfig). INVALID_ARGUMENT for a bad
// server list, NOT_FOUND for unreadable TLS roots.
absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToServer(const std::string& servers,
                                                               const net::ClientAccess& access);
// The channel for the calls that name a session (GetResult, AddPrompt, ExportSession,
// CancelSession): to `server_address`, the server that holds it (SessionStarted's), or to
// `servers` where that is empty (a server that names no address: one server only).
absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToSessionServer(
    const std::string& server_address, const std::string& servers, const net::ClientAccess& access);

class GroundingSession {
 public:
  // Opens the stream and sends the config; fails when the server is unreachable within
  // connect_timeout_s. A config the server refuses ends the stream: SendFrame then fails and
  // Finish returns the server's error, which names the field. The whole call ends with
  // DEADLINE_EXCEEDED after call_timeout_s, whatever the server does (no client waits forever).
  static absl::StatusOr<std::unique_ptr<GroundingSession>> Start(
      std::shared_ptr<grpc::Channel> channel, const point2act::v1::SessionConfig& config,
      EventCallback on_event, double connect_timeout_s = 10,
      double call_timeout_s = kDefaultCallTimeoutS);
  static constexpr double kDefaultCallTimeoutS = 600;
  ~GroundingSession();  // cancels the call if Finish was not reached

  // Sends one frame; fails once the stream is broken (then Finish tells why).
  absl::Status SendFrame(const point2act::v1::Frame& frame);
  // Ends the capture and waits for the result (or the server's error).
  absl::StatusOr<point2act::v1::GroundingResult> Finish();
  const std::string& session_id() const;
  // Where the calls that name this session go (SessionStarted.server_address); empty before
  // the server's SessionStarted or when it names none.
  std::string server_address() const;

 private:
  struct State;
  explicit GroundingSession(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// A capture as the API wants it: colour as PNG or JPEG, depth (optional) as 16-bit PNG in mm.
absl::StatusOr<point2act::v1::Frame> MakeFrame(int index, const cv::Mat& color_bgr,
                                               const cv::Mat& depth_m, const CameraPose& pose,
                                               double capture_time_s, bool jpeg = false);

}  // namespace p2a::client
