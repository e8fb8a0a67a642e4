#include "server/service/grounding_server.h"

#include <grpcpp/alarm.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <thread>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/net/access.h"
#include "common/util/host_port.h"
#include "common/util/logging.h"
#include "common/util/utf8.h"
#include "point2act/v1/grounding.grpc.pb.h"
#include "server/session/metrics.h"
#include "server/viewer/viewer_server.h"
// Last: it pulls <resolv.h>, whose _res macro breaks Eigen headers included after it.
#include <httplib.h>

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

// absl and gRPC number their status codes alike.
grpc::Status ToGrpc(const absl::Status& status) {
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), std::string(status.message()));
}

absl::Time DeadlineOf(const grpc::CallbackServerContext& context) {
  const auto deadline = context.deadline();
  // No deadline is the clock's far end, beyond what absl::Time holds.
  if (deadline - std::chrono::system_clock::now() > std::chrono::hours(24 * 365)) {
    return absl::InfiniteFuture();
  }
  return absl::FromChrono(deadline);
}

// What the calls share: the options, the grounding core, the advertised address; also what the
// viewer's requests call (ViewerCalls), so that they take the gRPC calls' paths.
struct Shared final : ViewerCalls {
  Shared(GroundingServerOptions options, std::unique_ptr<GroundingCore> core)
      : options(std::move(options)), core(std::move(core)) {}

  GroundingServerOptions options;
  std::unique_ptr<GroundingCore> core;
  // For SessionStarted.server_address; set once the port is known, which is after calls may
  // have begun to arrive.
  mutable absl::Mutex address_mu{};
  std::string advertised_address ABSL_GUARDED_BY(address_mu) = "";

  std::string AdvertisedAddress() const {
    absl::MutexLock lock(&address_mu);
    return advertised_address;
  }

  // The calling robot: empty without access control, UNAUTHENTICATED for a bad token.
  absl::StatusOr<std::string> Caller(const grpc::CallbackServerContext& context) const {
    if (options.tokens == nullptr) return std::string();
    return options.tokens->Authenticate(context.client_metadata());
  }
  absl::StatusOr<std::string> Authenticate(const std::string* authorization) const override {
    if (options.tokens == nullptr) return std::string();
    std::multimap<grpc::string_ref, grpc::string_ref> metadata;
    if (authorization != nullptr) metadata.emplace(net::kAuthorizationKey, *authorization);
    return options.tokens->Authenticate(metadata);
  }
  absl::StatusOr<std::shared_ptr<SessionPipeline>> Session(const std::string& caller,
                                                           const std::string& id) override {
    return core->Get(caller, id);
  }
  std::vector<std::shared_ptr<SessionPipeline>> ListSessions(const std::string& caller) override {
    return core->List(caller);
  }
  void AddPrompt(const std::string& caller, const v1::AddPromptRequest& request,
                 absl::Time deadline, SessionPipeline::AddPromptDone done) override {
    core->AddPrompt(caller, request, deadline, std::move(done));
  }
};

// One Ground call: reads requests one at a time and writes the session's events one at a time,
// finishing the call after the result or a fatal error has been written.
class GroundReactor final : public grpc::ServerBidiReactor<v1::GroundRequest, v1::GroundEvent> {
 public:
  GroundReactor(Shared* shared, grpc::CallbackServerContext* context)
      : shared_(shared), context_(context) {
    absl::StatusOr<std::string> caller = shared_->Caller(*context);
    if (!caller.ok()) {
      Finish(ToGrpc(caller.status()));
      return;
    }
    robot_ = *std::move(caller);
    if (shared_->core->draining()) {
      Finish(grpc::Status(grpc::StatusCode::UNAVAILABLE,
                          "the server is shutting down; open the session on another server"));
      return;
    }
    StartRead(&request_);
    absl::MutexLock lock(&mu_);
    last_message_ = absl::Now();
    ArmIdleAlarmLocked(last_message_ + shared_->options.stream_idle_timeout);
  }

  void OnReadDone(bool ok) override {
    {
      absl::MutexLock lock(&mu_);
      last_message_ = absl::Now();
    }
    if (!ok) {
      // The client closed its side (or the call broke): without EndOfCapture that ends the scan.
      if (session_ == nullptr) {
        return FailCall(absl::InvalidArgumentError(
            "config: the stream ended before a SessionConfig (or its first message did not "
            "parse: every string must be valid UTF-8); send it first"));
      }
      if (!ended_) {
        ended_ = true;
        session_->EndCapture();
      }
      StopIdleWatch();
      return;
    }
    Handle(request_);
    if (ended_) StopIdleWatch();
    bool finishing;
    {
      absl::MutexLock lock(&mu_);
      finishing = final_queued_;
    }
    if (!finishing) StartRead(&request_);
  }

  void OnWriteDone(bool ok) override {
    std::optional<grpc::Status> finish;
    bool next = false;
    {
      absl::MutexLock lock(&mu_);
      if (!ok) {
        // The client is gone: the events left are dropped, and the call must still finish.
        writing_ = false;
        events_.clear();
        finish =
            FinishOnceLocked(grpc::Status(grpc::StatusCode::CANCELLED, "the client went away"));
      } else if (!events_.empty()) {
        current_ = std::move(events_.front());
        events_.pop_front();
        next = true;
      } else {
        writing_ = false;
        if (final_queued_) finish = FinishOnceLocked(final_status_);
      }
    }
    if (next) StartWrite(&current_);
    if (finish) Finish(*finish);
  }

  void OnCancel() override {
    // The client disconnected or its deadline passed: a running session is freed.
    const bool deadline = std::chrono::system_clock::now() >= context_->deadline();
    Abandon(deadline ? absl::DeadlineExceededError("the Ground call's deadline passed")
                     : absl::CancelledError("the client cancelled the Ground call"));
    std::optional<grpc::Status> finish;
    {
      absl::MutexLock lock(&mu_);
      // A write in progress fails and finishes the call in OnWriteDone.
      if (!writing_) {
        finish = FinishOnceLocked(grpc::Status(grpc::StatusCode::CANCELLED, "cancelled"));
      }
    }
    if (finish) Finish(*finish);
  }

  void OnDone() override {
    Abandon(absl::CancelledError("the Ground call ended before the result"));
    std::shared_ptr<SessionPipeline> session;
    {
      absl::MutexLock lock(&mu_);
      session = session_;
    }
    // Waits for an event being handed over; none comes after it.
    if (session != nullptr) session->DetachSink();
    {
      absl::MutexLock lock(&mu_);
      done_ = true;
      session_.reset();
      if (alarm_busy_) {
        idle_alarm_.Cancel();  // its callback, on another thread, deletes the reactor
        return;
      }
    }
    delete this;
  }

 private:
  void Abandon(const absl::Status& why) {
    std::shared_ptr<SessionPipeline> session;
    {
      absl::MutexLock lock(&mu_);
      session = session_;
    }
    shared_->core->Abandon(session, why);
  }

  void Handle(const v1::GroundRequest& request) {
    switch (request.message_case()) {
      case v1::GroundRequest::kConfig:
        if (session_ != nullptr) {
          return FailCall(absl::InvalidArgumentError("config: sent twice; send it once, first"));
        }
        return StartSession(request.config());
      case v1::GroundRequest::kFrame:
        if (session_ == nullptr) {
          return FailCall(absl::InvalidArgumentError(
              "config: a frame came before the SessionConfig; send the config first"));
        }
        if (ended_) {
          return NonFatal(
              absl::InvalidArgumentError(absl::StrFormat(
                  "frame: frame %d came after the end of capture", request.frame().index())),
              request.frame().index());
        }
        return session_->AddFrame(request.frame());
      case v1::GroundRequest::kEnd:
        if (session_ == nullptr) {
          return FailCall(absl::InvalidArgumentError(
              "config: the end of capture came before the SessionConfig"));
        }
        if (ended_) return NonFatal(absl::InvalidArgumentError("end: sent twice"), -1);
        ended_ = true;
        return session_->EndCapture();
      default:
        return NonFatal(absl::InvalidArgumentError("message: an empty GroundRequest"), -1);
    }
  }

  void StartSession(const v1::SessionConfig& config) {
    absl::StatusOr<std::shared_ptr<SessionPipeline>> session =
        shared_->core->StartSession(robot_, config);
    if (!session.ok()) return FailCall(session.status());
    {
      absl::MutexLock lock(&mu_);
      session_ = *session;
    }
    session_->Start(
        [this](v1::GroundEvent event) {
          // Where the follow-up calls of this session must go (docs/DEPLOYMENT.md).
          if (event.has_started()) {
            event.mutable_started()->set_server_address(shared_->AdvertisedAddress());
          }
          Send(event);
        },
        DeadlineOf(*context_));
  }

  // Queues an event; the result and fatal errors are the last, after which the call finishes.
  void Send(const v1::GroundEvent& event) {
    shared_->core->Observe(event);
    bool start = false;
    {
      absl::MutexLock lock(&mu_);
      if (final_queued_) return;
      if (event.has_result()) {
        final_queued_ = true;
        final_status_ = grpc::Status::OK;
      } else if (event.has_error() && event.error().fatal()) {
        final_queued_ = true;
        final_status_ = grpc::Status(static_cast<grpc::StatusCode>(event.error().code()),
                                     event.error().message());
      }
      if (writing_) {
        events_.push_back(event);
      } else {
        writing_ = true;
        current_ = event;
        start = true;
      }
    }
    if (start) StartWrite(&current_);
  }

  void NonFatal(const absl::Status& status, int frame_index) {
    v1::GroundEvent event;
    event.set_session_id(session_ != nullptr ? session_->id() : "");
    v1::GroundingError* error = event.mutable_error();
    error->set_code(static_cast<int>(status.code()));
    error->set_message(SanitizeUtf8(status.message()));
    error->set_field(FieldOf(status));
    error->set_frame_index(frame_index);
    error->set_fatal(false);
    Send(event);
  }

  // A problem with the call itself: a fatal error event, then the call ends with its code.
  void FailCall(const absl::Status& status) {
    spdlog::warn("Ground call rejected: {}", LogSafe(status.ToString(), 1000));
    if (const std::optional<absl::Duration> retry = RetryAfter(status)) {
      context_->AddTrailingMetadata("retry-after-ms",
                                    absl::StrCat(absl::ToInt64Milliseconds(*retry)));
    }
    std::shared_ptr<SessionPipeline> session;
    {
      absl::MutexLock lock(&mu_);  // the idle alarm's thread calls this too
      session = session_;
    }
    if (session != nullptr) {
      shared_->core->Abandon(session, status);  // its fatal event finishes the call
      return;
    }
    v1::GroundEvent event;
    v1::GroundingError* error = event.mutable_error();
    error->set_code(static_cast<int>(status.code()));
    error->set_message(SanitizeUtf8(status.message()));
    error->set_field(FieldOf(status));
    error->set_frame_index(-1);
    error->set_fatal(true);
    Send(event);
  }

  // A stream that sends nothing before its end of capture holds a session and a running place
  // for nothing: the alarm ends it once stream_idle_timeout has passed since its last message.
  void ArmIdleAlarmLocked(absl::Time due) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    alarm_busy_ = true;
    idle_alarm_.Set(absl::ToChronoTime(due), [this](bool fired) { OnIdleAlarm(fired); });
  }

  void OnIdleAlarm(bool fired) {
    bool idle = false;
    {
      absl::MutexLock lock(&mu_);
      if (!done_ && fired && watching_idle_ && !final_queued_) {
        const absl::Time due = last_message_ + shared_->options.stream_idle_timeout;
        if (absl::Now() < due) return ArmIdleAlarmLocked(due);
        idle = true;
      }
    }
    // The reactor stays alive meanwhile: OnDone leaves its deletion to this callback.
    if (idle) {
      FailCall(absl::DeadlineExceededError(
          absl::StrFormat("stream: no message for %s before the end of capture (the server's "
                          "stream_idle_timeout); the session is freed",
                          absl::FormatDuration(shared_->options.stream_idle_timeout))));
    }
    bool done;
    {
      absl::MutexLock lock(&mu_);
      alarm_busy_ = false;
      done = done_;
    }
    if (done) delete this;
  }

  void StopIdleWatch() {
    absl::MutexLock lock(&mu_);
    watching_idle_ = false;
  }

  // The status to finish with, the first time only; Finish itself is called outside the lock.
  std::optional<grpc::Status> FinishOnceLocked(grpc::Status status)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (finished_) return std::nullopt;
    finished_ = true;
    final_queued_ = true;
    return status;
  }

  Shared* const shared_;
  grpc::CallbackServerContext* const context_;
  std::string robot_;  // the caller, empty without access control
  v1::GroundRequest request_;
  bool ended_ = false;

  absl::Mutex mu_;
  // Set on the read path (which reads it without the lock), read under it by OnCancel and OnDone.
  std::shared_ptr<SessionPipeline> session_;
  std::deque<v1::GroundEvent> events_ ABSL_GUARDED_BY(mu_);
  v1::GroundEvent current_;  // being written
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool final_queued_ ABSL_GUARDED_BY(mu_) = false;
  bool finished_ ABSL_GUARDED_BY(mu_) = false;
  grpc::Status final_status_ ABSL_GUARDED_BY(mu_);
  grpc::Alarm idle_alarm_;
  absl::Time last_message_ ABSL_GUARDED_BY(mu_);
  bool watching_idle_ ABSL_GUARDED_BY(mu_) = true;  // until the end of capture
  bool alarm_busy_ ABSL_GUARDED_BY(mu_) = false;    // its callback is pending or running
  bool done_ ABSL_GUARDED_BY(mu_) = false;          // OnDone has run
};

// ExportSession: the data set's files in chunks of at most 1 MB, one write at a time.
class ExportReactor final : public grpc::ServerWriteReactor<v1::DatasetFileChunk> {
 public:
  static constexpr size_t kChunkBytes = 1 << 20;

  void Begin(absl::StatusOr<std::vector<ExportedFile>> files) {
    if (!files.ok()) return Finish(ToGrpc(files.status()));
    files_ = *std::move(files);
    Next();
  }

  void OnWriteDone(bool ok) override {
    if (!ok) return Finish(grpc::Status(grpc::StatusCode::CANCELLED, "the client went away"));
    Next();
  }

  void OnDone() override { delete this; }

 private:
  // Writes the next chunk (an empty file gets one empty chunk), or finishes after the last.
  void Next() {
    if (file_ >= files_.size()) return Finish(grpc::Status::OK);
    const ExportedFile& f = files_[file_];
    const size_t n = std::min(kChunkBytes, f.bytes.size() - offset_);
    chunk_.set_path(f.path);
    chunk_.set_offset(static_cast<int64_t>(offset_));
    chunk_.set_data(f.bytes.substr(offset_, n));
    chunk_.set_file_size(static_cast<int64_t>(f.bytes.size()));
    offset_ += n;
    chunk_.set_last(offset_ >= f.bytes.size());
    if (chunk_.last()) {
      ++file_;
      offset_ = 0;
    }
    StartWrite(&chunk_);
  }

  std::vector<ExportedFile> files_;
  size_t file_ = 0, offset_ = 0;
  v1::DatasetFileChunk chunk_;
};

class GroundingService final : public v1::Grounding::CallbackService {
 public:
  explicit GroundingService(Shared* shared) : shared_(shared) {}

  grpc::ServerBidiReactor<v1::GroundRequest, v1::GroundEvent>* Ground(
      grpc::CallbackServerContext* context) override {
    return new GroundReactor(shared_, context);
  }

  grpc::ServerUnaryReactor* GetResult(grpc::CallbackServerContext* context,
                                      const v1::GetResultRequest* request,
                                      v1::GroundingResult* response) override {
    return Unary(context, [&](const std::string& caller) -> absl::Status {
      absl::StatusOr<v1::GroundingResult> result =
          shared_->core->Result(caller, request->session_id());
      if (result.ok()) *response = *std::move(result);
      return result.status();
    });
  }

  grpc::ServerUnaryReactor* ListSessions(grpc::CallbackServerContext* context,
                                         const v1::ListSessionsRequest* request,
                                         v1::ListSessionsResponse* response) override {
    return Unary(context, [&](const std::string& caller) {
      for (const std::shared_ptr<SessionPipeline>& s : shared_->core->List(caller)) {
        *response->add_sessions() = s->Summary();
      }
      return absl::OkStatus();
    });
  }

  grpc::ServerUnaryReactor* CancelSession(grpc::CallbackServerContext* context,
                                          const v1::CancelSessionRequest* request,
                                          v1::CancelSessionResponse* response) override {
    return Unary(context, [&](const std::string& caller) -> absl::Status {
      absl::StatusOr<v1::SessionState> state = shared_->core->Cancel(caller, request->session_id());
      if (state.ok()) response->set_state(*state);
      return state.status();
    });
  }

  grpc::ServerUnaryReactor* AddPrompt(grpc::CallbackServerContext* context,
                                      const v1::AddPromptRequest* request,
                                      v1::AddPromptResponse* response) override {
    grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
    absl::StatusOr<std::string> caller = shared_->Caller(*context);
    if (!caller.ok()) {
      reactor->Finish(ToGrpc(caller.status()));
      return reactor;
    }
    shared_->core->AddPrompt(*caller, *request, DeadlineOf(*context),
                             [reactor, response](absl::StatusOr<v1::AddPromptResponse> result) {
                               if (result.ok()) *response = *std::move(result);
                               reactor->Finish(ToGrpc(result.status()));
                             });
    return reactor;
  }

  grpc::ServerWriteReactor<v1::DatasetFileChunk>* ExportSession(
      grpc::CallbackServerContext* context, const v1::ExportSessionRequest* request) override {
    auto* reactor = new ExportReactor;
    absl::StatusOr<std::string> caller = shared_->Caller(*context);
    if (!caller.ok()) {
      reactor->Begin(caller.status());
      return reactor;
    }
    shared_->core->Export(*caller, *request,
                          [reactor](absl::StatusOr<std::vector<ExportedFile>> files) {
                            reactor->Begin(std::move(files));
                          });
    return reactor;
  }

 private:
  // A unary call answered at once: the caller's identity, then `call` with it.
  template <typename Call>
  grpc::ServerUnaryReactor* Unary(grpc::CallbackServerContext* context, Call&& call) {
    grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
    absl::StatusOr<std::string> caller = shared_->Caller(*context);
    reactor->Finish(ToGrpc(caller.ok() ? call(*caller) : caller.status()));
    return reactor;
  }

  Shared* const shared_;
};

}  // namespace

// Members in the order they must be built; destroyed in reverse, the server first, while the
// sessions and the pointing client its calls use still exist.
struct GroundingServer::Impl {
  Impl(const GroundingServerOptions& options, std::unique_ptr<GroundingCore> core)
      : shared(options, std::move(core)), service(&shared) {}
  ~Impl() {
    viewer.reset();  // its requests use the sessions
    StopMetrics();
    if (server != nullptr) {
      server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
    }
  }

  absl::Status StartMetrics(const std::string& listen) {
    absl::StatusOr<HostPort> address = MetricsListenAddress(listen);
    if (!address.ok()) return address.status();
    const std::string host = address->BareHost();
    const int port = address->port;
    // Off loopback the sessions' counts reach the network: with tokens, only a robot's scrape.
    const bool guarded = !IsLoopbackHost(host) && shared.options.tokens != nullptr;
    if (!IsLoopbackHost(host)) {
      spdlog::warn(
          "metrics_listen \"{}\" is not a loopback address: the metrics are open to "
          "the network{}",
          listen, guarded ? ", to scrapes that carry a robot's token" : "");
    }
    metrics_http.Get(
        "/metrics", [this, guarded](const httplib::Request& request, httplib::Response& response) {
          if (absl::Status st = guarded ? ScrapeAllowed(request) : absl::OkStatus(); !st.ok()) {
            response.status = 401;
            response.set_header("WWW-Authenticate", "Bearer");
            return response.set_content(absl::StrCat(st.message(), "\n"), "text/plain");
          }
          response.set_content(shared.core->RenderMetrics(), "text/plain; version=0.0.4");
        });
    // httplib's default adds SO_REUSEPORT, with which a second server's endpoint shares the port.
    metrics_http.set_socket_options([](socket_t sock) {
      const int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
    });
    metrics_port = port == 0 ? metrics_http.bind_to_any_port(host) : port;
    if (metrics_port <= 0 || (port != 0 && !metrics_http.bind_to_port(host, port))) {
      metrics_port = 0;
      return absl::UnavailableError(
          absl::StrFormat("metrics_listen: cannot serve on \"%s\"", listen));
    }
    metrics_thread = std::thread([this] { metrics_http.listen_after_bind(); });
    return absl::OkStatus();
  }

  // A scrape of a guarded endpoint: a robot's token in "Authorization: Bearer <token>".
  absl::Status ScrapeAllowed(const httplib::Request& request) const {
    if (!request.has_header("Authorization")) {
      return absl::UnauthenticatedError(
          "Authorization: missing; these metrics ask for a robot's token (Bearer <token>)");
    }
    const std::string authorization = request.get_header_value("Authorization");
    return shared.Authenticate(&authorization).status();
  }

  // Shutdown's first part: no new sessions, health NOT_SERVING (clients that check health pick
  // another server), then the running sessions get until the drain timeout.
  void Drain() {
    server->GetHealthCheckService()->SetServingStatus(false);
    shared.core->Drain(shared.options.drain_timeout);
  }

  void StopMetrics() {
    if (!metrics_thread.joinable()) return;
    metrics_http.stop();
    metrics_thread.join();
  }

  Shared shared;
  GroundingService service;
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  httplib::Server metrics_http;
  std::thread metrics_thread;
  int metrics_port = 0;
  std::unique_ptr<ViewerServer> viewer;
};

absl::StatusOr<std::unique_ptr<GroundingServer>> GroundingServer::Start(
    const GroundingServerOptions& options, std::unique_ptr<PointingClient> pointing,
    std::unique_ptr<GraspPlanner> grasps) {
  absl::StatusOr<std::unique_ptr<GroundingCore>> core =
      GroundingCore::Create({.limits = options.limits,
                             .store = options.store,
                             .scheduling = options.scheduling,
                             .session_dir = options.session_dir},
                            std::move(pointing), std::move(grasps));
  if (!core.ok()) return core.status();
  auto impl = std::make_unique<Impl>(options, *std::move(core));
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      net::MakeServerCredentials(options.tls);
  if (!credentials.ok()) return credentials.status();
  builder.AddListeningPort(options.listen, *credentials, &impl->port);
  builder.RegisterService(&impl->service);
  builder.SetMaxReceiveMessageSize(static_cast<int>(options.max_message_bytes));
  // A second server on the port must fail, not share it and answer for the first at random.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  impl->server = builder.BuildAndStart();
  if (impl->server == nullptr || impl->port == 0) {
    return absl::UnavailableError(
        absl::StrFormat("listen: cannot serve on \"%s\"", options.listen));
  }
  {
    absl::MutexLock lock(&impl->shared.address_mu);
    impl->shared.advertised_address =
        AdvertisedAddress(options.advertise_address, options.listen, impl->port);
  }
  if (!options.metrics_listen.empty()) {
    if (absl::Status st = impl->StartMetrics(options.metrics_listen); !st.ok()) return st;
  }
  if (!options.viewer_listen.empty()) {
    ViewerOptions viewer;
    viewer.listen = options.viewer_listen;
    viewer.allowed_hosts = options.viewer_allowed_hosts;
    viewer.tls_cert_file = options.tls.cert_file;
    viewer.tls_key_file = options.tls.key_file;
    // A prompt added from the page has the MLLM calls' time, as a gRPC client without a
    // deadline gets.
    viewer.add_prompt_timeout = options.limits.pointing_timeout;
    absl::StatusOr<std::unique_ptr<ViewerServer>> started =
        ViewerServer::Start(viewer, &impl->shared);
    if (!started.ok()) return started.status();
    impl->viewer = *std::move(started);
  }
  return std::unique_ptr<GroundingServer>(new GroundingServer(std::move(impl)));
}

GroundingServer::GroundingServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GroundingServer::~GroundingServer() = default;

int GroundingServer::port() const { return impl_->port; }
int GroundingServer::metrics_port() const { return impl_->metrics_port; }
int GroundingServer::viewer_port() const {
  return impl_->viewer != nullptr ? impl_->viewer->port() : 0;
}
GroundingCore& GroundingServer::core() { return *impl_->shared.core; }
SessionStore& GroundingServer::sessions() { return impl_->shared.core->sessions(); }
Scheduler& GroundingServer::scheduler() { return impl_->shared.core->scheduler(); }
std::string GroundingServer::advertised_address() const {
  return impl_->shared.AdvertisedAddress();
}
void GroundingServer::Wait() { impl_->server->Wait(); }
void GroundingServer::Shutdown() {
  impl_->Drain();
  impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
}

std::string AdvertisedAddress(const std::string& advertise, const std::string& listen, int port) {
  if (!advertise.empty()) return advertise;
  std::string host = listen.substr(0, listen.rfind(':'));
  if (host.empty() || host == "0.0.0.0" || host == "[::]" || host == "[::0]") {
    char name[256] = {};
    host = gethostname(name, sizeof(name) - 1) == 0 && name[0] != 0 ? name : "localhost";
  }
  return absl::StrFormat("%s:%d", host, port);
}

}  // namespace p2a::server
