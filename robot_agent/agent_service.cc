#include "robot_agent/agent_service.h"

#include <arpa/inet.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <mutex>

#include "absl/strings/match.h"
#include "absl/strings/str_format.h"
#include "common/net/access.h"
#include "common/util/host_port.h"
#include "common/util/utf8.h"
#include "point2act/v1/agent.grpc.pb.h"
#include "robot_agent/task_request.h"

namespace p2a::agent {
namespace {

namespace v1 = point2act::v1;

grpc::Status ToGrpc(const absl::Status& status) {
  return {static_cast<grpc::StatusCode>(status.code()), std::string(status.message())};
}

v1::TaskEvent OutcomeEvent(const TaskReport& report) {
  v1::TaskEvent event;
  v1::TaskOutcome& outcome = *event.mutable_outcome();
  *outcome.mutable_result() = report.result;
  outcome.set_frames_sent(report.frames_sent);
  outcome.set_views_skipped(report.views_skipped);
  outcome.set_scan_s(report.scan_s);
  outcome.set_total_s(report.total_s);
  if (report.execution) {
    for (const ExecutionStep& s : report.execution->steps) {
      v1::ExecutedStep& step = *outcome.add_steps();
      step.set_name(s.name);
      step.set_duration_s(s.duration_s);
    }
    if (report.execution->holding) {
      outcome.set_holding(*report.execution->holding ? v1::TaskOutcome::HOLDING_YES
                                                     : v1::TaskOutcome::HOLDING_NO);
    }
  }
  return event;
}

class AgentService final : public v1::Agent::Service {
 public:
  AgentService(RobotAgent* agent, TaskSpec defaults, AgentServerOptions options)
      : agent_(agent), defaults_(std::move(defaults)), options_(std::move(options)) {}

  // Every running task notices it at its next step.
  void StopAll() { stopping_ = true; }

  grpc::Status RunTask(grpc::ServerContext* context, const v1::TaskRequest* request,
                       grpc::ServerWriter<v1::TaskEvent>* writer) override {
    absl::StatusOr<net::Caller> caller = Authenticate(*context);
    if (!caller.ok()) {
      spdlog::warn("RunTask from {} refused: {}", LogSafe(context->peer()),
                   std::string(caller.status().message()));
      return ToGrpc(caller.status());
    }
    const std::string who = caller->id.empty() ? "anonymous" : LogSafe(caller->id);
    absl::StatusOr<RequestedTask> requested =
        TaskFromRequest(*request, defaults_.config, defaults_.views);
    absl::Status allowed = requested.status();
    if (allowed.ok()) {
      allowed = CheckPriorityGrant(
          *request, caller->max_priority.value_or(options_.default_max_priority), caller->id);
    }
    if (!allowed.ok()) {
      spdlog::warn("RunTask from {} ({}) refused: {}", who, LogSafe(context->peer()),
                   std::string(allowed.message()));
      return ToGrpc(allowed);
    }
    std::unique_lock<std::mutex> busy(task_mutex_, std::try_to_lock);
    if (!busy.owns_lock()) {
      return {grpc::StatusCode::FAILED_PRECONDITION, "the robot is running another task"};
    }
    spdlog::info("RunTask from {} ({}): '{}', priority {}, {}", who, LogSafe(context->peer()),
                 LogSafe(requested->config.prompts(0)), requested->config.options().priority(),
                 requested->execute ? "execute" : "ground only");
    TaskSpec task = defaults_;
    task.config = std::move(requested->config);
    task.views = requested->views;
    task.execute = requested->execute;
    return Run(task, context, writer);
  }

 private:
  absl::StatusOr<net::Caller> Authenticate(const grpc::ServerContext& context) const {
    if (options_.tokens == nullptr) return net::Caller{};
    return options_.tokens->AuthenticateCaller(context.client_metadata());
  }

  bool Cancelled(grpc::ServerContext* context) const { return stopping_ || context->IsCancelled(); }

  grpc::Status Run(const TaskSpec& task, grpc::ServerContext* context,
                   grpc::ServerWriter<v1::TaskEvent>* writer) {
    const auto start = std::chrono::steady_clock::now();
    std::mutex write_mutex;  // progress and grounding events come from two threads
    auto send = [&](v1::TaskEvent event) {
      if (Cancelled(context)) return;  // nobody reads any more
      event.set_time_s(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      std::lock_guard<std::mutex> lock(write_mutex);
      writer->Write(event);
    };
    TaskCallbacks callbacks;
    callbacks.on_progress = [&](const std::string& line) {
      v1::TaskEvent event;
      event.set_progress(line);
      send(std::move(event));
    };
    callbacks.on_event = [&](const v1::GroundEvent& grounding) {
      v1::TaskEvent event;
      *event.mutable_grounding() = grounding;
      send(std::move(event));
    };
    callbacks.cancelled = [&] { return Cancelled(context); };
    absl::StatusOr<TaskReport> report = agent_->RunTask(task, callbacks);
    if (!report.ok()) {
      if (absl::IsCancelled(report.status())) {
        spdlog::warn("RunTask cancelled: {}", std::string(report.status().message()));
      }
      return ToGrpc(report.status());
    }
    send(OutcomeEvent(*report));
    return Cancelled(context) ? grpc::Status::CANCELLED : grpc::Status::OK;
  }

  RobotAgent* agent_;
  const TaskSpec defaults_;
  const AgentServerOptions options_;
  std::mutex task_mutex_;
  std::atomic<bool> stopping_{false};
};

}  // namespace

bool IsLoopbackAddress(const std::string& address) {
  if (absl::StartsWith(address, "unix:") || absl::StartsWith(address, "unix-abstract:")) {
    return true;
  }
  absl::StatusOr<HostPort> parsed = ParseHostPort("--serve", address);
  if (!parsed.ok()) return false;
  const std::string host = parsed->BareHost();
  if (host == "localhost") return true;
  in_addr v4;
  if (inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6;
  return inet_pton(AF_INET6, host.c_str(), &v6) == 1 && IN6_IS_ADDR_LOOPBACK(&v6);
}

struct AgentServer::Impl {
  std::unique_ptr<AgentService> service;
  std::unique_ptr<grpc::Server> server;
};

absl::StatusOr<std::unique_ptr<AgentServer>> AgentServer::Start(const std::string& address,
                                                                RobotAgent* agent,
                                                                const TaskSpec& defaults,
                                                                AgentServerOptions options) {
  if (options.tokens == nullptr && !options.allow_anonymous_remote && !IsLoopbackAddress(address)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "--serve: '%s' is not a loopback address, and without --tokens anyone who reaches it "
        "could move the arm; give --tokens FILE (or --allow-anonymous-remote to serve anyone)",
        address));
  }
  absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials =
      net::MakeServerCredentials(options.tls);
  if (!credentials.ok()) return credentials.status();
  auto impl = std::make_unique<Impl>();
  impl->service = std::make_unique<AgentService>(agent, defaults, std::move(options));
  int port = 0;
  // grpc.health.v1.Health (SERVING while the agent serves), for container health checks.
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  // One robot, one agent: a second one on the port must fail, not share the calls.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(address, *credentials, &port);
  builder.RegisterService(impl->service.get());
  impl->server = builder.BuildAndStart();
  if (!impl->server || port == 0) {
    return absl::UnavailableError(absl::StrFormat(
        "--serve: cannot listen on '%s' (in use, or not an address of this host)", address));
  }
  return std::unique_ptr<AgentServer>(new AgentServer(std::move(impl), port));
}

AgentServer::AgentServer(std::unique_ptr<Impl> impl, int port)
    : impl_(std::move(impl)), port_(port) {}

AgentServer::~AgentServer() { Shutdown(); }

void AgentServer::Wait() { impl_->server->Wait(); }

void AgentServer::Shutdown() {
  impl_->service->StopAll();
  impl_->server->Shutdown();
}

}  // namespace p2a::agent
