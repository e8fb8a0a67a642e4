#include "robot_agent/task_request.h"

#include <optional>
#include <string>

#include "absl/strings/str_format.h"
#include "common/util/utf8.h"

namespace p2a::agent {
namespace {

namespace v1 = point2act::v1;

absl::Status CheckPrompt(int index, const std::string& prompt, const TaskRequestLimits& limits) {
  if (prompt.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat("prompts[%d]: empty", index));
  }
  if (prompt.size() > limits.max_prompt_bytes) {
    return absl::InvalidArgumentError(absl::StrFormat("prompts[%d]: %d bytes, at most %d allowed",
                                                      index, prompt.size(),
                                                      limits.max_prompt_bytes));
  }
  if (const std::optional<size_t> bad = FirstInvalidUtf8(prompt)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("prompts[%d]: not UTF-8 at byte %d ('%s')", index, *bad, LogSafe(prompt)));
  }
  return absl::OkStatus();
}

absl::Status CheckRequest(const v1::TaskRequest& request, const TaskRequestLimits& limits) {
  if (request.prompts().empty() || request.prompts_size() > limits.max_prompts) {
    return absl::InvalidArgumentError(absl::StrFormat("prompts: %d given, 1 to %d needed",
                                                      request.prompts_size(), limits.max_prompts));
  }
  for (int i = 0; i < request.prompts_size(); ++i) {
    if (absl::Status st = CheckPrompt(i, request.prompts(i), limits); !st.ok()) return st;
  }
  // An open proto3 enum carries any number; the server would only refuse it after the scan.
  if (!v1::GroundingMode_IsValid(request.mode())) {
    return absl::InvalidArgumentError(
        absl::StrFormat("mode: %d is not a GroundingMode", request.mode()));
  }
  if (request.views() < 0 || request.views() > limits.max_views) {
    return absl::InvalidArgumentError(absl::StrFormat("views: %d is not in [0, %d] (0: default)",
                                                      request.views(), limits.max_views));
  }
  if (request.options().priority() < 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "options.priority: %d is negative (0 is the default)", request.options().priority()));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<RequestedTask> TaskFromRequest(const v1::TaskRequest& request,
                                              const v1::SessionConfig& defaults, int default_views,
                                              const TaskRequestLimits& limits) {
  if (absl::Status st = CheckRequest(request, limits); !st.ok()) return st;
  RequestedTask task;
  task.config = defaults;
  task.config.clear_prompts();
  for (const std::string& p : request.prompts()) task.config.add_prompts(p);
  if (request.mode() != v1::GROUNDING_MODE_UNSPECIFIED) task.config.set_mode(request.mode());
  if (request.has_options()) *task.config.mutable_options() = request.options();
  if (request.has_task()) {
    *task.config.mutable_task() = request.task();
  } else {
    task.config.clear_task();
  }
  task.views = request.views() > 0 ? request.views() : default_views;
  task.execute = !request.ground_only();
  return task;
}

absl::Status CheckPriorityGrant(const v1::TaskRequest& request, int max_priority,
                                const std::string& caller) {
  const int asked = request.options().priority();
  if (asked <= max_priority) return absl::OkStatus();
  const std::string who =
      caller.empty() ? "an anonymous caller" : absl::StrFormat("caller '%s'", LogSafe(caller));
  return absl::PermissionDeniedError(absl::StrFormat(
      "options.priority: %d is above the %d that %s is granted", asked, max_priority, who));
}

}  // namespace p2a::agent
