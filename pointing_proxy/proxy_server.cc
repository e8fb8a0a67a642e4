#include "pointing_proxy/proxy_server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include <chrono>
#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/str_format.h"
#include "common/io/image_codec.h"
#include "common/net/access.h"
#include "common/util/logging.h"
#include "common/util/utf8.h"
#include "common/util/work_queue.h"
#include "point2act/v1/pointing.grpc.pb.h"
#include "proto/api_convert.h"

namespace p2a::proxy {
namespace {

namespace v1 = point2act::v1;

// Longer status messages are cut: they travel in a trailer, which clients limit in size.
constexpr size_t kMaxStatusMessageBytes = 1024;

// absl and gRPC number their status codes alike. Messages may quote the MLLM host, whose bytes
// must not make the status unreadable (clients expect UTF-8).
grpc::Status ToGrpc(const absl::Status& status) {
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()),
                      SafeText(status.message(), kMaxStatusMessageBytes));
}

// Characters of UTF-8 text (bytes that do not continue a character).
int64_t Utf8Length(std::string_view text) {
  int64_t n = 0;
  for (unsigned char c : text) n += (c & 0xC0) != 0x80;
  return n;
}

absl::StatusOr<PointingQuery> MakeQuery(const v1::PointRequest& request,
                                        const ServerOptions& options, const PointingCore& core) {
  PointingQuery query;
  const std::string& image = request.image();
  if (image.empty()) return absl::InvalidArgumentError("image: empty; send JPEG or PNG bytes");
  if (static_cast<int64_t>(image.size()) > options.max_image_bytes) {
    return absl::InvalidArgumentError(absl::StrFormat("image: %d bytes, at most %d accepted",
                                                      image.size(), options.max_image_bytes));
  }
  absl::StatusOr<cv::Mat> decoded =
      DecodeColor(image, kMaxDecodedSide, options.max_decoded_image_bytes);
  if (!decoded.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("image: %d bytes refused (%s)", image.size(), decoded.status().message()));
  }
  query.image = image;
  query.width = decoded->cols;
  query.height = decoded->rows;

  query.prompt = std::string(absl::StripAsciiWhitespace(request.prompt()));
  if (query.prompt.empty()) return absl::InvalidArgumentError("prompt: empty");
  if (const int64_t n = Utf8Length(query.prompt); n > options.max_prompt_chars) {
    return absl::InvalidArgumentError(
        absl::StrFormat("prompt: %d characters, at most %d", n, options.max_prompt_chars));
  }

  absl::StatusOr<const ModelInfo*> model = core.ResolveModel(request.model());
  if (!model.ok()) return model.status();
  query.model = (*model)->name;

  if (request.has_x_wc()) {
    absl::StatusOr<RigidTransform> X_WC = RigidTransformFromProto(request.x_wc(), "X_WC");
    if (!X_WC.ok()) return X_WC.status();
    query.pose = CameraPose::FromWorldFromCamera(*X_WC);
  }
  if (request.has_intrinsics()) {
    absl::StatusOr<PinholeCamera> camera = CameraFromProto(request.intrinsics(), "intrinsics");
    if (!camera.ok()) return camera.status();
    if (camera->width() != query.width || camera->height() != query.height) {
      return absl::InvalidArgumentError(absl::StrFormat("intrinsics: %dx%d, but the image is %dx%d",
                                                        camera->width(), camera->height(),
                                                        query.width, query.height));
    }
    query.camera = *camera;
  }
  query.simulated_scene = request.simulated_scene();
  return query;
}

absl::Time DeadlineOf(const grpc::CallbackServerContext& context) {
  const auto deadline = context.deadline();
  // No deadline is the clock's far end, beyond what absl::Time holds.
  if (deadline - std::chrono::system_clock::now() > std::chrono::hours(24 * 365)) {
    return absl::InfiniteFuture();
  }
  return absl::FromChrono(deadline);
}

class PointingService final : public v1::Pointing::CallbackService {
 public:
  PointingService(const ServerOptions& options, PointingCore* core, WorkQueue* queue)
      : options_(options), core_(core), queue_(queue) {}

  grpc::ServerUnaryReactor* Point(grpc::CallbackServerContext* context,
                                  const v1::PointRequest* request,
                                  v1::PointResponse* response) override {
    grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
    if (absl::Status st = Authenticate(*context); !st.ok()) {
      reactor->Finish(ToGrpc(st));
      return reactor;
    }
    const bool queued = queue_->TrySubmit([this, context, request, response, reactor] {
      reactor->Finish(ToGrpc(Answer(*context, *request, response)));
    });
    if (!queued) {
      reactor->Finish(grpc::Status(
          grpc::StatusCode::RESOURCE_EXHAUSTED,
          absl::StrFormat("the proxy's queue of %d requests is full", options_.max_queue)));
    }
    return reactor;
  }

  grpc::ServerUnaryReactor* GetInfo(grpc::CallbackServerContext* context,
                                    const v1::GetInfoRequest* request,
                                    v1::GetInfoResponse* response) override {
    if (absl::Status st = Authenticate(*context); !st.ok()) {
      grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
      reactor->Finish(ToGrpc(st));
      return reactor;
    }
    const PointingBackend& backend = core_->backend();
    response->set_backend(std::string(backend.name()));
    response->set_default_model(backend.models().front().name);
    for (const ModelInfo& m : backend.models()) {
      response->add_models(m.name);
      (*response->mutable_point_formats())[m.name] = std::string(PointFormatName(m.format));
    }
    grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
    reactor->Finish(grpc::Status::OK);
    return reactor;
  }

 private:
  absl::Status Authenticate(const grpc::CallbackServerContext& context) const {
    if (options_.tokens == nullptr) return absl::OkStatus();
    return options_.tokens->Authenticate(context.client_metadata()).status();
  }

  absl::Status Answer(const grpc::CallbackServerContext& context, const v1::PointRequest& request,
                      v1::PointResponse* response) {
    if (context.IsCancelled()) return absl::CancelledError("the client cancelled the call");
    absl::StatusOr<PointingQuery> query = MakeQuery(request, options_, *core_);
    if (!query.ok()) {
      spdlog::warn("pointing request rejected: {}", LogSafe(query.status().ToString(), 400));
      return query.status();
    }
    absl::StatusOr<PointResult> result =
        core_->Point(*query, DeadlineOf(context), request.skip_cache());
    if (!result.ok()) {
      spdlog::warn("pointing \"{}\" failed: {}", LogSafe(query->prompt),
                   LogSafe(result.status().ToString(), 400));
      return result.status();
    }
    for (const Eigen::Vector2d& p : result->points) {
      v1::ImagePoint* point = response->add_points();
      point->set_x(p.x());
      point->set_y(p.y());
    }
    response->set_raw_text(SanitizeUtf8(result->raw_text));  // for any backend
    response->set_latency_s(result->latency_s);
    response->set_cached(result->cached);
    response->set_model(result->model);
    response->set_attempts(result->attempts);
    spdlog::debug("pointed \"{}\" with {}: {} points in {:.3f} s{}", query->prompt, result->model,
                  result->points.size(), result->latency_s, result->cached ? " (cached)" : "");
    return absl::OkStatus();
  }

  const ServerOptions options_;
  PointingCore* const core_;
  WorkQueue* const queue_;
};

}  // namespace

// Members in the order they must be built; destroyed in reverse, the server first, while the
// workers that finish its calls still run.
struct ProxyServer::Impl {
  Impl(const ServerOptions& options, std::unique_ptr<PointingCore> core)
      : core(std::move(core)),
        queue(options.workers, options.max_queue),
        service(options, this->core.get(), &queue) {}
  ~Impl() {
    if (server != nullptr)
      server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
  }

  std::unique_ptr<PointingCore> core;
  WorkQueue queue;
  PointingService service;
  std::unique_ptr<grpc::Server> server;
  int port = 0;
};

absl::StatusOr<std::unique_ptr<ProxyServer>> ProxyServer::Start(
    const ServerOptions& options, std::unique_ptr<PointingCore> core) {
  auto impl = std::make_unique<Impl>(options, std::move(core));
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      net::MakeServerCredentials(options.tls);
  if (!credentials.ok()) return credentials.status();
  // gRPC's default SO_REUSEPORT would let a second proxy share the port, and clients would
  // reach either one at random.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(options.listen, *credentials, &impl->port);
  builder.RegisterService(&impl->service);
  // Room for the largest image accepted and the rest of the request.
  builder.SetMaxReceiveMessageSize(static_cast<int>(options.max_image_bytes + (1 << 20)));
  impl->server = builder.BuildAndStart();
  if (impl->server == nullptr || impl->port == 0) {
    return absl::UnavailableError(absl::StrFormat(
        "listen: cannot serve on \"%s\" (in use, or not an address here)", options.listen));
  }
  return std::unique_ptr<ProxyServer>(new ProxyServer(std::move(impl)));
}

ProxyServer::ProxyServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ProxyServer::~ProxyServer() = default;

int ProxyServer::port() const { return impl_->port; }
PointingCore& ProxyServer::core() { return *impl_->core; }
void ProxyServer::Wait() { impl_->server->Wait(); }
void ProxyServer::Shutdown() {
  impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
}

}  // namespace p2a::proxy
