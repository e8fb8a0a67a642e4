// p2a-agent without the simulated robot (-DP2A_SIM_BACKENDS=OFF): no sim options, and asking for
// a sim backend is an error that says how to build one in.
#include "absl/strings/str_format.h"
#include "robot_agent/sim_backends.h"

namespace p2a::agent {

void AddSimOptions(ArgParser* parser) {}

absl::StatusOr<std::unique_ptr<SimBackends>> MakeSimBackends(const ArgParser& parser) {
  const char* asked = *parser.option("camera") == "sim" ? "camera" : "arm";
  return absl::UnimplementedError(absl::StrFormat(
      "--%s: 'sim' is not built into this p2a-agent (configure with -DP2A_SIM_BACKENDS=ON)",
      asked));
}

}  // namespace p2a::agent
