#include "client/lib/grounding_client.h"

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <mutex>
#include <thread>

#include "absl/strings/str_format.h"
#include "client/lib/server_target.h"
#include "common/io/image_codec.h"
#include "common/net/access.h"
#include "common/util/utf8.h"
#include "point2act/v1/grounding.grpc.pb.h"
#include "proto/api_convert.h"

namespace p2a::client {

namespace v1 = point2act::v1;

namespace {
// 1280x720 colour as PNG (at most ~2.8 MB) plus 16-bit depth (~1.8 MB), with room to spare.
constexpr int kMaxSendBytes = 16 << 20;
// A streamed point cloud (PointCloudReady.ply: position, normal, colour and one float per prompt,
// 31 bytes a point with one) of a 2 mm field is 3 MB for breakfast_table's 97k points, and a
// fuller table or more prompts pass gRPC's 4 MB default.
constexpr int kMaxReceiveBytes = 64 << 20;

absl::Status FromGrpc(const grpc::Status& s) {
  return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
}

// The server cannot parse a message with a string that is not UTF-8: say which one, here.
absl::Status CheckStrings(const v1::SessionConfig& config) {
  for (int i = 0; i < config.prompts_size(); ++i) {
    if (const std::optional<size_t> at = FirstInvalidUtf8(config.prompts(i))) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "config.prompts[%d]: not valid UTF-8 (byte 0x%02X at offset %d): \"%s\"", i,
          static_cast<unsigned char>(config.prompts(i)[*at]), *at, LogSafe(config.prompts(i))));
    }
  }
  if (FirstInvalidUtf8(config.session_id())) {
    return absl::InvalidArgumentError(absl::StrFormat("config.session_id: not valid UTF-8: \"%s\"",
                                                      LogSafe(config.session_id())));
  }
  return absl::OkStatus();
}
}  // namespace

absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToServer(const std::string& servers,
                                                               const net::ClientAccess& access) {
  absl::StatusOr<std::string> target = ServerTarget(servers);
  if (!target.ok()) return target.status();
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxReceiveBytes);
  args.SetMaxSendMessageSize(kMaxSendBytes);
  args.SetServiceConfigJSON(BalancedServiceConfig());
  return net::MakeChannel(*target, access, args);
}

absl::StatusOr<std::shared_ptr<grpc::Channel>> ConnectToSessionServer(
    const std::string& server_address, const std::string& servers,
    const net::ClientAccess& access) {
  return ConnectToServer(server_address.empty() ? servers : server_address, access);
}

struct GroundingSession::State {
  std::unique_ptr<v1::Grounding::Stub> stub;
  grpc::ClientContext context;
  std::unique_ptr<grpc::ClientReaderWriter<v1::GroundRequest, v1::GroundEvent>> stream;
  EventCallback on_event;
  std::thread reader;
  std::mutex mutex;
  std::string session_id;
  std::string server_address;
  bool have_result = false;
  v1::GroundingResult result;
  bool finished = false;
  bool writes_done = false;

  void Read() {
    v1::GroundEvent event;
    while (stream->Read(&event)) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (event.has_started()) {
          session_id = event.started().session_id();
          server_address = event.started().server_address();
        }
        if (event.has_result()) {
          result = event.result();
          have_result = true;
        }
      }
      if (on_event) on_event(event);
    }
  }
};

GroundingSession::GroundingSession(std::unique_ptr<State> state) : state_(std::move(state)) {}

GroundingSession::~GroundingSession() {
  if (!state_) return;
  if (!state_->finished) state_->context.TryCancel();
  if (state_->reader.joinable()) state_->reader.join();
  if (!state_->finished) state_->stream->Finish().ok();
}

absl::StatusOr<std::unique_ptr<GroundingSession>> GroundingSession::Start(
    std::shared_ptr<grpc::Channel> channel, const v1::SessionConfig& config, EventCallback on_event,
    double connect_timeout_s, double call_timeout_s) {
  if (absl::Status st = CheckStrings(config); !st.ok()) return st;
  const auto now = std::chrono::system_clock::now();
  const auto deadline =
      now + std::chrono::milliseconds(static_cast<int64_t>(connect_timeout_s * 1e3));
  if (!channel->WaitForConnected(deadline)) {
    return absl::UnavailableError(
        absl::StrFormat("grounding server not reachable within %.1f s", connect_timeout_s));
  }
  auto state = std::make_unique<State>();
  state->context.set_deadline(
      now + std::chrono::milliseconds(static_cast<int64_t>(call_timeout_s * 1e3)));
  state->stub = v1::Grounding::NewStub(channel);
  state->on_event = std::move(on_event);
  state->stream = state->stub->Ground(&state->context);
  v1::GroundRequest request;
  *request.mutable_config() = config;
  std::unique_ptr<GroundingSession> session(new GroundingSession(std::move(state)));
  State& s = *session->state_;
  s.reader = std::thread([&s] { s.Read(); });
  if (!s.stream->Write(request)) {
    s.reader.join();
    s.finished = true;
    return FromGrpc(s.stream->Finish());
  }
  return session;
}

absl::Status GroundingSession::SendFrame(const v1::Frame& frame) {
  v1::GroundRequest request;
  *request.mutable_frame() = frame;
  if (state_->finished || state_->writes_done || !state_->stream->Write(request)) {
    return absl::UnavailableError(absl::StrFormat(
        "frame %d: the stream has ended; Finish() returns the server's reason", frame.index()));
  }
  return absl::OkStatus();
}

absl::StatusOr<v1::GroundingResult> GroundingSession::Finish() {
  State& s = *state_;
  if (s.finished) return absl::FailedPreconditionError("Finish() was already called");
  if (!s.writes_done) {
    v1::GroundRequest request;
    request.mutable_end();
    s.stream->Write(request);
    s.stream->WritesDone();
    s.writes_done = true;
  }
  s.reader.join();
  s.finished = true;
  const grpc::Status status = s.stream->Finish();
  if (!status.ok()) return FromGrpc(status);
  std::lock_guard<std::mutex> lock(s.mutex);
  if (!s.have_result) return absl::InternalError("the server ended the session without a result");
  return s.result;
}

const std::string& GroundingSession::session_id() const { return state_->session_id; }

std::string GroundingSession::server_address() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->server_address;
}

absl::StatusOr<v1::Frame> MakeFrame(int index, const cv::Mat& color_bgr, const cv::Mat& depth_m,
                                    const CameraPose& pose, double capture_time_s, bool jpeg) {
  v1::Frame frame;
  frame.set_index(index);
  absl::StatusOr<std::string> color =
      EncodeColor(color_bgr, jpeg ? ImageFormat::kJpeg : ImageFormat::kPng);
  if (!color.ok()) return color.status();
  frame.set_color(std::move(*color));
  if (!depth_m.empty()) {
    constexpr double kMetresPerUnit = 1e-3;
    absl::StatusOr<std::string> depth = EncodeDepthPng(depth_m, kMetresPerUnit);
    if (!depth.ok()) return depth.status();
    frame.mutable_depth()->set_png(std::move(*depth));
    frame.mutable_depth()->set_metres_per_unit(kMetresPerUnit);
  }
  *frame.mutable_x_wc() = RigidTransformToProto(pose.X_WC());
  frame.set_capture_time_s(capture_time_s);
  return frame;
}

}  // namespace p2a::client
