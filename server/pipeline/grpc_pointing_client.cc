#include "server/pipeline/grpc_pointing_client.h"

#include <grpcpp/grpcpp.h>

#include <chrono>

#include "common/net/access.h"
#include "point2act/v1/pointing.grpc.pb.h"
#include "proto/api_convert.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

// A proxy that restarts (or is not up yet) is waited for within each question's deadline, and a
// question that it drops as it goes down (UNAVAILABLE) is asked again, twice at most; the
// reconnection attempts stay a second or two apart, so that a proxy back on its port is found
// soon.
constexpr char kServiceConfig[] = R"({
  "methodConfig": [{
    "name": [{"service": "point2act.v1.Pointing"}],
    "waitForReady": true,
    "retryPolicy": {
      "maxAttempts": 3,
      "initialBackoff": "0.2s",
      "maxBackoff": "1s",
      "backoffMultiplier": 2,
      "retryableStatusCodes": ["UNAVAILABLE"]
    }
  }]
})";

class GrpcPointingClient final : public PointingClient {
 public:
  explicit GrpcPointingClient(std::shared_ptr<grpc::Channel> channel)
      : stub_(v1::Pointing::NewStub(std::move(channel))) {}

  void Ask(PointingQuestion question, PointingCallback done) override {
    // The call's state lives until its callback, which frees it.
    struct Call {
      grpc::ClientContext context;
      v1::PointRequest request;
      v1::PointResponse response;
      PointingCallback done;
    };
    auto* call = new Call;
    call->done = std::move(done);
    call->request.set_image(std::move(question.image));
    call->request.set_prompt(question.prompt);
    call->request.set_model(question.model);
    *call->request.mutable_x_wc() = RigidTransformToProto(question.pose.X_WC());
    *call->request.mutable_intrinsics() = CameraToProto(question.camera);
    call->request.set_simulated_scene(question.simulated_scene);
    call->context.set_wait_for_ready(true);
    if (question.deadline != absl::InfiniteFuture()) {
      call->context.set_deadline(absl::ToChronoTime(question.deadline));
    }
    stub_->async()->Point(&call->context, &call->request, &call->response,
                          [call](grpc::Status status) {
                            call->done(ToAnswer(status, call->response));
                            delete call;
                          });
  }

 private:
  static absl::StatusOr<PointingAnswer> ToAnswer(const grpc::Status& status,
                                                 const v1::PointResponse& response) {
    // absl and gRPC number their status codes alike.
    if (!status.ok()) {
      return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                          "pointing proxy: " + status.error_message());
    }
    PointingAnswer answer;
    for (const v1::ImagePoint& p : response.points()) answer.points.emplace_back(p.x(), p.y());
    answer.raw_text = response.raw_text();
    answer.latency_s = response.latency_s();
    answer.cached = response.cached();
    return answer;
  }

  std::unique_ptr<v1::Pointing::Stub> stub_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<PointingClient>> MakeGrpcPointingClient(
    const std::string& target, const net::ClientAccess& access) {
  grpc::ChannelArguments args;
  args.SetServiceConfigJSON(kServiceConfig);
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = net::MakeChannel(target, access, args);
  if (!channel.ok()) return channel.status();
  return std::make_unique<GrpcPointingClient>(*std::move(channel));
}

}  // namespace p2a::server
