// The Agent gRPC service: runs one task at a time on this robot and streams its progress.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "robot_agent/agent.h"

namespace p2a::agent {

// Serves point2act.v1.Agent until destroyed. `defaults` supplies what a request does not
// (workspace, simulated scene); `agent` must outlive the server.
class AgentServer {
 public:
  // address: "host:port" (port 0 picks one); fails naming the address when it cannot listen.
  static absl::StatusOr<std::unique_ptr<AgentServer>> Start(const std::string& address,
                                                            RobotAgent* agent,
                                                            const TaskSpec& defaults);
  ~AgentServer();
  int port() const { return port_; }
  void Wait();  // until Shutdown from another thread
  void Shutdown();

 private:
  struct Impl;
  explicit AgentServer(std::unique_ptr<Impl> impl, int port);
  std::unique_ptr<Impl> impl_;
  int port_;
};

}  // namespace p2a::agent
