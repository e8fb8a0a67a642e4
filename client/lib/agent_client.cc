#include "client/lib/agent_client.h"

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <optional>

#include "absl/strings/str_format.h"
#include "point2act/v1/agent.grpc.pb.h"

namespace p2a::client {

namespace v1 = point2act::v1;

absl::StatusOr<v1::TaskOutcome> RunAgentTask(std::shared_ptr<grpc::Channel> channel,
                                             const v1::TaskRequest& request,
                                             const TaskEventCallback& on_event,
                                             double connect_timeout_s) {
  const auto deadline = std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(connect_timeout_s * 1e3));
  if (!channel->WaitForConnected(deadline)) {
    return absl::UnavailableError(
        absl::StrFormat("agent not reachable within %.1f s", connect_timeout_s));
  }
  std::unique_ptr<v1::Agent::Stub> stub = v1::Agent::NewStub(channel);
  grpc::ClientContext context;
  // A task is a scan and a grasp: minutes at most; past that something is stuck.
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::minutes(15));
  std::unique_ptr<grpc::ClientReader<v1::TaskEvent>> reader = stub->RunTask(&context, request);
  v1::TaskEvent event;
  std::optional<v1::TaskOutcome> outcome;
  while (reader->Read(&event)) {
    if (event.has_outcome()) outcome = event.outcome();
    if (on_event) on_event(event);
  }
  const grpc::Status status = reader->Finish();
  if (!status.ok()) {
    return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
  }
  if (!outcome) return absl::InternalError("the agent ended the task without an outcome");
  return *std::move(outcome);
}

}  // namespace p2a::client
