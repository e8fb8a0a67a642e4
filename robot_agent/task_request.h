// The checks of an Agent.RunTask request (proto/point2act/v1/agent.proto), apart from the agent so
// that the fuzz build compiles them with the messages and p2a_common only.
#pragma once

#include <cstddef>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "point2act/v1/agent.pb.h"
#include "point2act/v1/grounding.pb.h"

namespace p2a::agent {

struct TaskRequestLimits {
  int max_prompts = 8;
  int max_views = 64;
  size_t max_prompt_bytes = 1000;  // the grounding server's default max_prompt_chars
};

// What a checked request asks of the robot.
struct RequestedTask {
  // The defaults' config (workspace, scene) with the request's prompts, mode, options and task.
  point2act::v1::SessionConfig config;
  int views = 0;
  bool execute = true;
};

// INVALID_ARGUMENT naming the field and its value for a request the robot must not run: 1 to
// max_prompts prompts, each non-empty valid UTF-8 of at most max_prompt_bytes; a known mode;
// views in [0, max_views] (0: default_views); options.priority not negative. The priority's upper
// bound is the caller's grant: CheckPriorityGrant.
absl::StatusOr<RequestedTask> TaskFromRequest(const point2act::v1::TaskRequest& request,
                                              const point2act::v1::SessionConfig& defaults,
                                              int default_views,
                                              const TaskRequestLimits& limits = {});

// PERMISSION_DENIED naming the priority asked for and the grant where it is above max_priority.
absl::Status CheckPriorityGrant(const point2act::v1::TaskRequest& request, int max_priority,
                                const std::string& caller);

}  // namespace p2a::agent
