#include "server/session/grounding_core.h"

#include <utility>

#include "absl/strings/ascii.h"
#include "absl/strings/strip.h"
#include "common/kernels/depth_unprojection.h"
#include "common/util/logging.h"
#include "common/util/utf8.h"
#include "server/pipeline/session_memory.h"

namespace p2a::server {

namespace v1 = point2act::v1;

absl::StatusOr<std::unique_ptr<GroundingCore>> GroundingCore::Create(
    GroundingCoreOptions options, std::unique_ptr<PointingClient> pointing,
    std::unique_ptr<GraspPlanner> grasps) {
  absl::StatusOr<std::vector<DeviceSpec>> devices =
      MakeDeviceSpecs(options.scheduling, options.limits.device);
  if (!devices.ok()) return devices.status();
  absl::StatusOr<std::unique_ptr<Scheduler>> scheduler =
      Scheduler::Create(*std::move(devices), MaxSessionTasks(options.limits));
  if (!scheduler.ok()) return scheduler.status();
  std::unique_ptr<GroundingCore> core(new GroundingCore(std::move(options), std::move(pointing),
                                                        std::move(grasps), *std::move(scheduler)));
  const std::string& dir = core->options_.session_dir;
  if (!dir.empty()) {
    absl::StatusOr<int> restored = RestoreSessions(
        dir, core->options_.limits, core->pointing_.get(), core->grasps_.get(), &core->store_);
    if (!restored.ok()) return restored.status();
    spdlog::info("{} sessions read back from {}", *restored, dir);
  }
  return core;
}

GroundingCore::GroundingCore(GroundingCoreOptions options, std::unique_ptr<PointingClient> pointing,
                             std::unique_ptr<GraspPlanner> grasps,
                             std::unique_ptr<Scheduler> scheduler)
    : options_(std::move(options)),
      pointing_(std::move(pointing)),
      grasps_(std::move(grasps)),
      scheduler_(std::move(scheduler)),
      store_(options_.store) {}

GroundingCore::~GroundingCore() = default;

absl::StatusOr<std::shared_ptr<SessionPipeline>> GroundingCore::StartSession(
    const std::string& robot, const v1::SessionConfig& config) {
  if (draining_) {
    return absl::UnavailableError(
        "the server is shutting down; open the session on another server");
  }
  const ServerLimits& limits = options_.limits;
  absl::StatusOr<SessionSettings> settings = SettingsFromConfig(config, limits);
  if (!settings.ok()) return settings.status();
  const SessionMemory memory = EstimateSessionMemory(*settings, limits);
  const SessionDemand demand{.robot = robot,
                             .priority = settings->options.priority(),
                             .cuda = limits.device == ComputeDevice::kCuda,
                             .device_bytes = memory.field_bytes,
                             .host_bytes = memory.host_bytes};
  absl::StatusOr<std::unique_ptr<SessionSlot>> slot = scheduler_->Admit(demand);
  while (!slot.ok() && MemoryShort(slot.status()) && store_.ReleaseOldestKeptField()) {
    slot = scheduler_->Admit(demand);
  }
  if (!slot.ok()) return slot.status();
  const std::string device = (*slot)->device();
  const std::string requested = settings->requested_id;
  absl::StatusOr<std::shared_ptr<SessionPipeline>> session = store_.Create(
      requested,
      [&](const std::string& id) {
        return SessionPipeline::Create(id, *std::move(settings), limits, pointing_.get(),
                                       grasps_.get(), *std::move(slot));
      },
      robot);
  if (!session.ok()) return session.status();
  if (!options_.session_dir.empty()) {
    if (absl::Status kept = (*session)->RecordTo(options_.session_dir, config, robot); !kept.ok()) {
      store_.Remove((*session)->id());
      return kept;
    }
  }
  metrics_.SessionStarted();
  if (robot.empty()) {
    spdlog::info("session {} started on {}", LogSafe((*session)->id()), device);
  } else {
    spdlog::info("session {} started by robot {} on {}", LogSafe((*session)->id()), LogSafe(robot),
                 device);
  }
  return session;
}

absl::StatusOr<std::shared_ptr<SessionPipeline>> GroundingCore::Get(const std::string& robot,
                                                                    const std::string& id) {
  if (absl::Status st = CheckSessionId(id, "session_id"); !st.ok()) return st;
  return store_.Get(id, robot);
}

std::vector<std::shared_ptr<SessionPipeline>> GroundingCore::List(const std::string& robot) {
  return store_.List(robot);
}

absl::StatusOr<v1::GroundingResult> GroundingCore::Result(const std::string& robot,
                                                          const std::string& id) {
  absl::StatusOr<std::shared_ptr<SessionPipeline>> session = Get(robot, id);
  if (!session.ok()) return session.status();
  return (*session)->Result();
}

absl::StatusOr<v1::SessionState> GroundingCore::Cancel(const std::string& robot,
                                                       const std::string& id) {
  absl::StatusOr<std::shared_ptr<SessionPipeline>> session = Get(robot, id);
  if (!session.ok()) return session.status();
  const v1::SessionState state = (*session)->state();
  (*session)->Stop(absl::CancelledError("cancelled by CancelSession"));
  store_.Remove(id);
  return state;
}

void GroundingCore::AddPrompt(const std::string& robot, const v1::AddPromptRequest& request,
                              absl::Time deadline, SessionPipeline::AddPromptDone done) {
  absl::StatusOr<std::shared_ptr<SessionPipeline>> session = Get(robot, request.session_id());
  if (!session.ok()) return done(session.status());
  absl::StatusOr<std::string> prompt = CheckPrompt(request.prompt(), "prompt", options_.limits);
  if (!prompt.ok()) return done(prompt.status());
  (*session)->AddPrompt(*std::move(prompt), deadline, std::move(done));
}

void GroundingCore::Export(const std::string& robot, const v1::ExportSessionRequest& request,
                           SessionPipeline::ExportDone done) {
  absl::StatusOr<std::shared_ptr<SessionPipeline>> session = Get(robot, request.session_id());
  if (!session.ok()) return done(session.status());
  (*session)->Export(request, std::move(done));
}

void GroundingCore::Abandon(const std::shared_ptr<SessionPipeline>& session,
                            const absl::Status& why) {
  if (session == nullptr || session->finished()) return;
  session->Stop(why);
  store_.Remove(session->id());
  spdlog::info("session {}: {}; freed", LogSafe(session->id()), LogSafe(why.message()));
}

void GroundingCore::Drain(absl::Duration timeout) {
  draining_ = true;
  auto running = [this] {
    std::vector<std::shared_ptr<SessionPipeline>> out;
    for (std::shared_ptr<SessionPipeline>& s : store_.List()) {
      if (!s->finished()) out.push_back(std::move(s));
    }
    return out;
  };
  const absl::Time until = absl::Now() + timeout;
  while (!running().empty() && absl::Now() < until) absl::SleepFor(absl::Milliseconds(20));
  for (const std::shared_ptr<SessionPipeline>& s : running()) {
    spdlog::warn("session {}: still running at the end of the drain; ended", LogSafe(s->id()));
    s->Stop(absl::UnavailableError(
        "the server is shutting down and the session did not finish within its drain "
        "timeout; ground it again on another server"));
  }
}

std::string GroundingCore::RenderMetrics() {
  ServerMetrics::Gauges gauges;
  for (const std::shared_ptr<SessionPipeline>& s : store_.List()) {
    std::string state = v1::SessionState_Name(s->state());
    state = absl::AsciiStrToLower(absl::StripPrefix(state, "SESSION_STATE_"));
    ++gauges.sessions_by_state[state];
  }
  const PointingLoad load = pointing_->load();
  gauges.pointing_in_flight = load.in_flight;
  gauges.pointing_waiting = load.waiting;
  gauges.devices = scheduler_->Load();
  for (int d = 0; d < kernels::CudaDeviceCount(); ++d) {
    size_t free = 0, total = 0;
    if (kernels::CudaMemoryInfo(d, &free, &total))
      gauges.gpu_memory.push_back({total - free, total});
  }
  return metrics_.Render(gauges);
}

}  // namespace p2a::server
