// libFuzzer target: an Agent.RunTask request as the robot agent's service receives it
// (robot_agent/task_request.h). Every input that parses as a TaskRequest is checked and turned
// into a task; a refusal must be INVALID_ARGUMENT with one printable line, and an accepted task
// must hold every limit the checks document. The priority grant must refuse exactly what is above
// it, with PERMISSION_DENIED.
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/util/utf8.h"
#include "fuzz/fuzz_check.h"
#include "robot_agent/task_request.h"

namespace {

namespace v1 = point2act::v1;

constexpr int kDefaultViews = 10;

const v1::SessionConfig& Defaults() {
  static const v1::SessionConfig* defaults = [] {
    auto* config = new v1::SessionConfig;
    config->add_prompts("the default prompt");
    config->set_simulated_scene("breakfast_table");
    config->mutable_workspace()->mutable_max()->set_x(1);
    return config;
  }();
  return *defaults;
}

// A message a client sees and a log line may hold: valid UTF-8 on one line.
void CheckMessage(const absl::Status& status) {
  const std::string message(status.message());
  P2A_FUZZ_CHECK(!message.empty(), status.ToString());
  P2A_FUZZ_CHECK(!p2a::FirstInvalidUtf8(message).has_value(), p2a::LogSafe(message));
  P2A_FUZZ_CHECK(message.find('\n') == std::string::npos, p2a::LogSafe(message));
}

void CheckTask(const v1::TaskRequest& request, const p2a::agent::RequestedTask& task) {
  const p2a::agent::TaskRequestLimits limits;
  const v1::SessionConfig& config = task.config;
  P2A_FUZZ_CHECK(config.prompts_size() >= 1 && config.prompts_size() <= limits.max_prompts,
                 "prompts");
  for (const std::string& prompt : config.prompts()) {
    P2A_FUZZ_CHECK(!prompt.empty() && prompt.size() <= limits.max_prompt_bytes, "prompt size");
    P2A_FUZZ_CHECK(!p2a::FirstInvalidUtf8(prompt).has_value(), p2a::LogSafe(prompt));
  }
  P2A_FUZZ_CHECK(v1::GroundingMode_IsValid(config.mode()), "mode");
  P2A_FUZZ_CHECK(task.views >= 1 && task.views <= limits.max_views, std::to_string(task.views));
  P2A_FUZZ_CHECK(task.views == (request.views() > 0 ? request.views() : kDefaultViews), "views");
  P2A_FUZZ_CHECK(config.options().priority() >= 0, "priority");
  P2A_FUZZ_CHECK(task.execute == !request.ground_only(), "execute");
  // What the request cannot choose stays the robot's.
  P2A_FUZZ_CHECK(config.simulated_scene() == Defaults().simulated_scene(), "simulated_scene");
  P2A_FUZZ_CHECK(
      config.workspace().SerializeAsString() == Defaults().workspace().SerializeAsString(),
      "workspace");
  std::string bytes;
  P2A_FUZZ_CHECK(config.SerializeToString(&bytes), "the config does not serialize");
}

void CheckGrants(const v1::TaskRequest& request) {
  for (const int grant : {0, 9, 100}) {
    const absl::Status status = p2a::agent::CheckPriorityGrant(request, grant, "fuzz");
    if (request.options().priority() <= grant) {
      P2A_FUZZ_CHECK(status.ok(), status.ToString());
    } else {
      P2A_FUZZ_CHECK(status.code() == absl::StatusCode::kPermissionDenied, status.ToString());
      CheckMessage(status);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  v1::TaskRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return 0;
  const absl::StatusOr<p2a::agent::RequestedTask> task =
      p2a::agent::TaskFromRequest(request, Defaults(), kDefaultViews);
  if (task.ok()) {
    CheckTask(request, *task);
  } else {
    P2A_FUZZ_CHECK(task.status().code() == absl::StatusCode::kInvalidArgument,
                   task.status().ToString());
    CheckMessage(task.status());
  }
  CheckGrants(request);
  return 0;
}
