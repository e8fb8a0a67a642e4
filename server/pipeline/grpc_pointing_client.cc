#include "server/pipeline/grpc_pointing_client.h"

#include <grpcpp/grpcpp.h>

#include <chrono>

#include "common/net/access.h"
#include "point2act/v1/pointing.grpc.pb.h"
#include "proto/api_convert.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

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
  absl::StatusOr<std::shared_ptr<grpc::Channel>> channel = net::MakeChannel(target, access);
  if (!channel.ok()) return channel.status();
  return std::make_unique<GrpcPointingClient>(*std::move(channel));
}

}  // namespace p2a::server
