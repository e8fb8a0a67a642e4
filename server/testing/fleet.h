// Many robots on one grounding server at once, for the load test and `p2a-bench load`: each
// robot has its own token and its own channel, and all start their sessions at the same moment.
#pragma once

#include <string>
#include <vector>

#include "server/testing/loopback_stack.h"

namespace p2a::server::testing {

std::string FleetRobot(int robot);  // "robot-<robot>"
std::string FleetToken(int robot);  // robot's token, distinct and long enough for a TokenTable
// The server's token table of robots 0 to n - 1.
std::shared_ptr<const net::TokenTable> FleetTokens(int robots);

struct FleetRun {
  GroundRun run;
  double latency_s = 0;  // from the config sent to the end of the call
};

// Robot i (0 <= i < robots) runs one session of `config` and `frames` against `target`, with
// its token where `tokens` is set; all start together. Robot i's run is at index i.
std::vector<FleetRun> RunFleet(const std::string& target, int robots, bool tokens,
                               const point2act::v1::SessionConfig& config,
                               const std::vector<point2act::v1::Frame>& frames,
                               const RunOptions& options = {});

}  // namespace p2a::server::testing
