// p2a-health: asks a gRPC server for its grpc.health.v1 status, for container health checks
// (Docker's HEALTHCHECK) and scripts. Exit code 0 when SERVING, 1 otherwise (the status or the
// error on stderr), 2 for arguments that do not parse.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "common/util/arg_parser.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace p2a {
namespace {

using grpc::health::v1::Health;
using grpc::health::v1::HealthCheckRequest;
using grpc::health::v1::HealthCheckResponse;

int Run(const std::vector<std::string>& args) {
  ArgParser parser("p2a-health HOST:PORT [--service NAME] [--timeout S]",
                   "Asks the server at HOST:PORT (plaintext) for its grpc.health.v1 status and\n"
                   "prints it. Exit code 0 when SERVING, 1 when not (or unreachable).");
  parser.AddPositional("address", "the server, HOST:PORT");
  parser.AddOption("service",
                   "the service to ask about, e.g. point2act.v1.Grounding (empty: the server)", "");
  parser.AddOption("timeout", "seconds to wait for the answer", "3");
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<double> timeout = parser.DoubleOption("timeout");
  if (!timeout.ok()) return FailWith(timeout.status());
  if (!(*timeout > 0)) {
    return FailWith(absl::InvalidArgumentError(
        absl::StrFormat("--timeout: %g is not a positive number of seconds", *timeout)));
  }
  const std::string address = parser.positional("address");
  std::unique_ptr<Health::Stub> stub =
      Health::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::microseconds(static_cast<int64_t>(*timeout * 1e6)));
  context.set_wait_for_ready(true);  // wait for the connection within the deadline
  HealthCheckRequest request;
  request.set_service(*parser.option("service"));
  HealthCheckResponse response;
  const grpc::Status status = stub->Check(&context, request, &response);
  if (!status.ok()) {
    std::fprintf(stderr, "error: %s: health check failed: %s (gRPC code %d)\n", address.c_str(),
                 status.error_message().c_str(), static_cast<int>(status.error_code()));
    return 1;
  }
  const std::string name = HealthCheckResponse::ServingStatus_Name(response.status());
  std::printf("%s: %s\n", address.c_str(), name.c_str());
  return response.status() == HealthCheckResponse::SERVING ? 0 : 1;
}

}  // namespace
}  // namespace p2a

int main(int argc, char** argv) {
  return p2a::Run(std::vector<std::string>(argv + 1, argv + argc));
}
