// The C++ client of a robot agent's service (p2a-agent --serve): run one task and follow it,
// every TaskEvent handed to a callback as it arrives. gRPC stays out of this header.
#pragma once

#include <functional>
#include <memory>

#include "absl/status/statusor.h"
#include "point2act/v1/agent.pb.h"

namespace grpc {
class Channel;
}

namespace p2a::client {

// Called on the caller's thread, one event at a time, in order.
using TaskEventCallback = std::function<void(const point2act::v1::TaskEvent&)>;

// Runs the task and returns its outcome. Fails when the agent is unreachable within
// connect_timeout_s, or with the agent's status when the task fails (FAILED_PRECONDITION while
// another task runs, INVALID_ARGUMENT naming the request's field).
absl::StatusOr<point2act::v1::TaskOutcome> RunAgentTask(std::shared_ptr<grpc::Channel> channel,
                                                        const point2act::v1::TaskRequest& request,
                                                        const TaskEventCallback& on_event,
                                                        double connect_timeout_s = 10);

}  // namespace p2a::client
