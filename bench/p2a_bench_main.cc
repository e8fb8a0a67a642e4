// p2a-bench: runs one of the project's benchmarks. Results and the commands that produced them
// are recorded in bench/RESULTS.md.
#include <cstdio>
#include <string>
#include <vector>

#include "bench/benchmarks.h"

namespace {

constexpr char kUsage[] =
    "usage: p2a-bench BENCHMARK [options]\n\n"
    "benchmarks:\n"
    "  render   time the simulator's renderer (p2a-bench render --help)\n"
    "  oracle   single-view accuracy of the oracle MLLM over the scenario library\n"
    "  localization  projection accuracy and distance error: Point2Act RGB-D vs MLLM*\n"
    "  fusion   TSDF + relevancy fusion speed: CPU vs Open3D (and CUDA via p2a-fusion-bench)\n"
    "  nerf     RGB field training time and held-out quality (CUDA via p2a-nerf-bench)\n"
    "  grasp-gen  grasp generation and selection time on the demo scene's fused cloud\n"
    "  pipeline  grounding server on loopback: time from end of capture to result vs sequential\n"
    "  load     N robots at once on one server (--robots N): p50/p95 latency vs one robot alone\n"
    "  grasp    Object / Part / Lift success of the chosen grasp in the physics lift check:\n"
    "           Point2Act RGB-D vs MLLM* (needs MuJoCo)\n"
    "  tasks    safe handover and pick and place on the task library, judged by true geometry\n";

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    std::printf("%s", kUsage);
    return args.empty() ? 2 : 0;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "render") return p2a::bench::RunRenderBench(rest);
  if (args[0] == "oracle") return p2a::bench::RunOracleBench(rest);
  if (args[0] == "localization") return p2a::bench::RunLocalizationBench(rest);
  if (args[0] == "fusion") return p2a::bench::RunFusionBench(rest);
  if (args[0] == "nerf") return p2a::bench::RunNerfBench(rest);
  if (args[0] == "grasp-gen") return p2a::bench::RunGraspBench(rest);
  if (args[0] == "pipeline") return p2a::bench::RunPipelineBench(rest);
  if (args[0] == "load") return p2a::bench::RunLoadBench(rest);
  if (args[0] == "tasks") return p2a::bench::RunTasksBench(rest);
  if (args[0] == "grasp") {
#if defined(P2A_WITH_PHYSICS)
    return p2a::bench::RunGraspSuccessBench(rest);
#else
    std::fprintf(stderr,
                 "error: this build has no MuJoCo lift check (apt-get install "
                 "libmujoco-dev and reconfigure)\n");
    return 2;
#endif
  }
  std::fprintf(stderr, "error: unknown benchmark '%s'\n\n%s", args[0].c_str(), kUsage);
  return 2;
}
