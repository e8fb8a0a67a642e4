// What the command lines of `p2a` and `p2a-agent` share: the options with which a client reaches
// a server that asks for a token and TLS, the parsing of --mode and --workspace, and the task
// options (--handover-human, --pick-place) with the task's printout.
#pragma once

#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "common/net/access_options.h"
#include "common/util/arg_parser.h"
#include "point2act/v1/grounding.pb.h"

namespace p2a::client {

// --token-file, --tls-root-cert and --tls-server-name.
void AddAccessOptions(ArgParser* parser);
// The options as access settings. The token comes from --token-file, else from the P2A_TOKEN
// environment variable (for containers), else none. NOT_FOUND naming the option for an unreadable
// file, INVALID_ARGUMENT for an empty token file.
absl::StatusOr<net::ClientAccess> AccessFromOptions(const ArgParser& parser);

// --mode: rgbd, rgb or single-view; INVALID_ARGUMENT naming the option otherwise.
absl::StatusOr<point2act::v1::GroundingMode> ParseMode(const std::string& mode);
// --workspace: "xmin,ymin,zmin,xmax,ymax,zmax", six finite numbers in metres in the robot base
// frame, each max above its min; INVALID_ARGUMENT naming the option otherwise.
absl::StatusOr<point2act::v1::Workspace> ParseWorkspace(const std::string& text);

// --handover-human X,Y,Z (the human's hand in W, metres: a safe handover) and --pick-place.
void AddTaskOptions(ArgParser* parser);
// The task the options ask for; none without either. INVALID_ARGUMENT naming the option for a
// position that is not three finite numbers, or for both at once. The server checks the rest
// (two prompts, the position's range).
absl::StatusOr<std::optional<point2act::v1::TaskSpec>> TaskFromOptions(const ArgParser& parser);

// The planned task in a few lines: the handover's grasp, pose and angle, or the place poses.
std::string DescribeTask(const point2act::v1::GroundingResult& result);

}  // namespace p2a::client
