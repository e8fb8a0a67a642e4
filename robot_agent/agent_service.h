// The Agent gRPC service: runs one task at a time on this robot and streams its progress.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/net/access_options.h"
#include "robot_agent/agent.h"

namespace p2a::agent {

struct AgentServerOptions {
  // Callers and their tokens (common/net/access.h); every call must carry one (UNAUTHENTICATED
  // otherwise). Null: anyone may run tasks, so only a loopback address is served unless
  // allow_anonymous_remote.
  std::shared_ptr<const net::TokenTable> tokens;
  net::ServerTls tls;
  bool allow_anonymous_remote = false;
  // The highest options.priority of a caller whose token line has no max_priority=N, and of
  // every caller when there are no tokens.
  int default_max_priority = 0;
};

// Serves point2act.v1.Agent until destroyed. `defaults` supplies what a request does not
// (workspace, simulated scene); `agent` must outlive the server. A call cancelled by its client
// (or a Shutdown) stops the arm safely between steps and ends CANCELLED.
class AgentServer {
 public:
  // address: "host:port" (port 0 picks one); fails naming the address when it cannot listen
  // (also when another process listens there), and with INVALID_ARGUMENT for an anonymous
  // service on an address that is not loopback.
  static absl::StatusOr<std::unique_ptr<AgentServer>> Start(const std::string& address,
                                                            RobotAgent* agent,
                                                            const TaskSpec& defaults,
                                                            AgentServerOptions options = {});
  ~AgentServer();
  int port() const { return port_; }
  void Wait();  // until Shutdown from another thread
  // Cancels the running task (the arm stops safely) and waits for it to end.
  void Shutdown();

 private:
  struct Impl;
  explicit AgentServer(std::unique_ptr<Impl> impl, int port);
  std::unique_ptr<Impl> impl_;
  int port_;
};

// Whether `address` ("host:port") listens on loopback only: 127.0.0.0/8, ::1, localhost or a
// unix: socket.
bool IsLoopbackAddress(const std::string& address);

}  // namespace p2a::agent
