// The subcommands of p2a-bench. Each takes its arguments (after the subcommand name) and returns
// the process exit code.
#pragma once

#include <string>
#include <vector>

namespace p2a::bench {

int RunRenderBench(const std::vector<std::string>& args);
int RunOracleBench(const std::vector<std::string>& args);
int RunLocalizationBench(const std::vector<std::string>& args);
int RunFusionBench(const std::vector<std::string>& args);
int RunNerfBench(const std::vector<std::string>& args);
int RunGraspBench(const std::vector<std::string>& args);
int RunPipelineBench(const std::vector<std::string>& args);
int RunLoadBench(const std::vector<std::string>& args);
int RunTasksBench(const std::vector<std::string>& args);
// Only in builds with the MuJoCo lift check (P2A_WITH_PHYSICS).
int RunGraspSuccessBench(const std::vector<std::string>& args);

}  // namespace p2a::bench
