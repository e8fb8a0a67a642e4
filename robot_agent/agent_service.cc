#include "robot_agent/agent_service.h"

#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include <chrono>
#include <mutex>

#include "absl/strings/str_format.h"
#include "point2act/v1/agent.grpc.pb.h"

namespace p2a::agent {
namespace {

namespace v1 = point2act::v1;

class AgentService final : public v1::Agent::Service {
 public:
  AgentService(RobotAgent* agent, TaskSpec defaults)
      : agent_(agent), defaults_(std::move(defaults)) {}

  grpc::Status RunTask(grpc::ServerContext* context, const v1::TaskRequest* request,
                       grpc::ServerWriter<v1::TaskEvent>* writer) override {
    if (request->prompts().empty() || request->prompts_size() > 8) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              absl::StrFormat("prompts: %d given, 1 to 8 needed", request->prompts_size())};
    }
    if (request->views() < 0 || request->views() > 64) {
      return {grpc::StatusCode::INVALID_ARGUMENT,
              absl::StrFormat("views: %d is not in [0, 64] (0: default)", request->views())};
    }
    std::unique_lock<std::mutex> busy(task_mutex_, std::try_to_lock);
    if (!busy.owns_lock()) {
      return {grpc::StatusCode::FAILED_PRECONDITION, "the robot is running another task"};
    }
    TaskSpec task = defaults_;
    task.config.clear_prompts();
    for (const std::string& p : request->prompts()) task.config.add_prompts(p);
    if (request->mode() != v1::GROUNDING_MODE_UNSPECIFIED) task.config.set_mode(request->mode());
    if (request->views() > 0) task.views = request->views();
    if (request->has_options()) *task.config.mutable_options() = request->options();
    task.execute = !request->ground_only();
    if (request->has_task()) {
      *task.config.mutable_task() = request->task();
    } else {
      task.config.clear_task();
    }

    const auto start = std::chrono::steady_clock::now();
    std::mutex write_mutex;  // progress and grounding events come from two threads
    auto send = [&](v1::TaskEvent event) {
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
    absl::StatusOr<TaskReport> report = agent_->RunTask(task, callbacks);
    if (!report.ok()) {
      return {static_cast<grpc::StatusCode>(report.status().code()),
              std::string(report.status().message())};
    }
    v1::TaskEvent event;
    v1::TaskOutcome& outcome = *event.mutable_outcome();
    *outcome.mutable_result() = report->result;
    outcome.set_frames_sent(report->frames_sent);
    outcome.set_views_skipped(report->views_skipped);
    outcome.set_scan_s(report->scan_s);
    outcome.set_total_s(report->total_s);
    if (report->execution) {
      for (const ExecutionStep& s : report->execution->steps) {
        v1::ExecutedStep& step = *outcome.add_steps();
        step.set_name(s.name);
        step.set_duration_s(s.duration_s);
      }
      if (report->execution->holding) {
        outcome.set_holding(*report->execution->holding ? v1::TaskOutcome::HOLDING_YES
                                                        : v1::TaskOutcome::HOLDING_NO);
      }
    }
    send(std::move(event));
    return context->IsCancelled() ? grpc::Status::CANCELLED : grpc::Status::OK;
  }

 private:
  RobotAgent* agent_;
  const TaskSpec defaults_;
  std::mutex task_mutex_;
};

}  // namespace

struct AgentServer::Impl {
  std::unique_ptr<AgentService> service;
  std::unique_ptr<grpc::Server> server;
};

absl::StatusOr<std::unique_ptr<AgentServer>> AgentServer::Start(const std::string& address,
                                                                RobotAgent* agent,
                                                                const TaskSpec& defaults) {
  auto impl = std::make_unique<Impl>();
  impl->service = std::make_unique<AgentService>(agent, defaults);
  int port = 0;
  // grpc.health.v1.Health (SERVING while the agent serves), for container health checks.
  grpc::EnableDefaultHealthCheckService(true);
  grpc::ServerBuilder builder;
  builder.AddListeningPort(address, grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(impl->service.get());
  impl->server = builder.BuildAndStart();
  if (!impl->server || port == 0) {
    return absl::UnavailableError(absl::StrFormat("--serve: cannot listen on '%s'", address));
  }
  return std::unique_ptr<AgentServer>(new AgentServer(std::move(impl), port));
}

AgentServer::AgentServer(std::unique_ptr<Impl> impl, int port)
    : impl_(std::move(impl)), port_(port) {}

AgentServer::~AgentServer() { Shutdown(); }

void AgentServer::Wait() { impl_->server->Wait(); }

void AgentServer::Shutdown() { impl_->server->Shutdown(); }

}  // namespace p2a::agent
