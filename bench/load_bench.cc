// Load benchmark: N simulated robots stream a scan to one grounding server at the same moment (the
// proxy with the oracle MLLM and the server in-process on loopback, each robot with its own token
// and connection), against one robot alone. Every session's answer is checked against the
// scene's ground truth; the end-to-end latency (config sent to result received) is reported as
// p50 and p95, for one robot alone first, then for N at once.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/sim_scan.h"
#include "bench/world_options.h"
#include "common/net/access.h"
#include "server/testing/fleet.h"
#include "sim/ground_truth.h"

namespace p2a::bench {
namespace {

namespace v1 = point2act::v1;
using server::testing::FleetRun;

// Nearest-rank percentile, p in (0, 1].
double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t rank = static_cast<size_t>(std::ceil(p * v.size()));
  return v[std::clamp<size_t>(rank, 1, v.size()) - 1];
}

struct Round {
  std::vector<double> latencies_s;                      // of every session that ended OK
  std::map<std::string, std::vector<double>> stages_s;  // the server's, from the results
  int ok_sessions = 0;                                  // ended OK with the answer on a target part
  std::vector<std::string> failures;
};

// The answer lies within 1 cm of one of the prompt's target parts.
bool OnTarget(const sim::Scenario& scenario, const sim::Prompt& prompt,
              const v1::GroundingResult& result) {
  if (result.prompts_size() == 0 || result.prompts(0).modes_size() == 0) return false;
  const v1::Vec3& p = result.prompts(0).modes(0).p_w();
  for (int label : prompt.target_labels) {
    if (sim::DistanceToPart(scenario.scene, label, {p.x(), p.y(), p.z()}) < 0.01) return true;
  }
  return false;
}

void Judge(const std::vector<FleetRun>& runs, const sim::Scenario& scenario,
           const sim::Prompt& prompt, Round* round) {
  for (size_t i = 0; i < runs.size(); ++i) {
    const server::testing::GroundRun& run = runs[i].run;
    const std::optional<v1::GroundingResult> result = run.result();
    if (!run.status.ok() || !result) {
      round->failures.push_back(absl::StrFormat("robot %d: %s", i, run.status.error_message()));
      continue;
    }
    round->latencies_s.push_back(runs[i].latency_s);
    for (const v1::StageTiming& t : result->timings()) {
      round->stages_s[t.stage()].push_back(t.duration_s());
    }
    if (OnTarget(scenario, prompt, *result)) {
      ++round->ok_sessions;
    } else {
      round->failures.push_back(absl::StrFormat("robot %d: the answer is off the target", i));
    }
  }
}

nlohmann::json Summary(const Round& r) {
  nlohmann::json stages;
  for (const auto& [stage, times] : r.stages_s) stages[stage] = Percentile(times, 0.5);
  return {{"ok_sessions", r.ok_sessions},
          {"p50_s", Percentile(r.latencies_s, 0.5)},
          {"p95_s", Percentile(r.latencies_s, 0.95)},
          {"latencies_s", r.latencies_s},
          {"stages_p50_s", stages},
          {"failures", r.failures}};
}

double StageP50(const Round& r, const std::string& stage) {
  const auto it = r.stages_s.find(stage);
  return it == r.stages_s.end() ? NAN : Percentile(it->second, 0.5);
}

// What a hostile robot (a robot of the fleet with a valid token) does while the honest ones
// run: the largest session it may ask for (every prompt of the scene at once over max_frames
// frames), a flood of garbage frames, and streams that send a config and then nothing.
struct HostileReport {
  std::vector<std::string> outcomes;  // one line per call: what the server answered
};

class HostileRobot {
 public:
  HostileRobot(const std::string& target, const std::string& token, const v1::SessionConfig& config,
               const std::vector<std::string>& all_prompts, const std::vector<v1::Frame>& frames,
               int max_frames, double timeout_s) {
    net::ClientAccess access;
    access.token = token;
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(64 << 20);
    channel_ = net::MakeChannel(target, access, args).value();
    stub_ = v1::Grounding::NewStub(channel_);
    big_config_ = config;
    big_config_.clear_prompts();
    for (size_t i = 0; i < all_prompts.size() && i < 8; ++i)
      big_config_.add_prompts(all_prompts[i]);
    for (int i = 0; i < max_frames; ++i) {
      big_frames_.push_back(frames[i % frames.size()]);
      big_frames_.back().set_index(i);
    }
    garbage_config_ = config;
    for (int i = 0; i < 500; ++i) {
      v1::Frame& f = garbage_frames_.emplace_back(frames[0]);
      f.set_index(i);
      f.set_color(std::string(2000, static_cast<char>(i)));  // not an image
    }
    idle_config_ = config;
    timeout_s_ = timeout_s;
  }

  // The largest session first, then the flood, then the idle streams (which the per-robot cap
  // should refuse once the other two run), a moment apart so that the order holds.
  void Start() {
    threads_.emplace_back([this] { Record("huge prompt set", Run(big_config_, big_frames_)); });
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    threads_.emplace_back(
        [this] { Record("garbage frames", Run(garbage_config_, garbage_frames_)); });
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    for (int i = 0; i < 4; ++i) {
      threads_.emplace_back([this] {
        server::testing::RunOptions idle{.send_end = false, .deadline_s = timeout_s_};
        Record("idle stream", server::testing::RunGround(*stub_, idle_config_, {}, idle).status);
      });
    }
  }
  HostileReport Join() {
    for (std::thread& t : threads_) t.join();
    absl::MutexLock lock(&mu_);
    return report_;
  }

 private:
  grpc::Status Run(const v1::SessionConfig& config, const std::vector<v1::Frame>& frames) {
    return server::testing::RunGround(*stub_, config, frames, {.deadline_s = timeout_s_}).status;
  }
  void Record(const std::string& what, const grpc::Status& status) {
    absl::MutexLock lock(&mu_);
    report_.outcomes.push_back(absl::StrFormat(
        "%s: %s %s", what,
        absl::StatusCodeToString(static_cast<absl::StatusCode>(status.error_code())),
        status.error_message().substr(0, 120)));
  }

  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Grounding::Stub> stub_;
  v1::SessionConfig big_config_, garbage_config_, idle_config_;
  std::vector<v1::Frame> big_frames_, garbage_frames_;
  double timeout_s_ = 180;
  std::vector<std::thread> threads_;
  absl::Mutex mu_;
  HostileReport report_ ABSL_GUARDED_BY(mu_);
};

}  // namespace

int RunLoadBench(const std::vector<std::string>& args) {
  ArgParser parser("p2a-bench load [options]",
                   "N simulated robots stream a rendered scan at once to one grounding server on "
                   "loopback (oracle MLLM behind the pointing proxy; each robot with its own "
                   "token and connection), after one robot alone: p50 and p95 end-to-end latency "
                   "(config sent to result received) of each, every answer checked against the "
                   "scene's ground truth (within 1 cm of a target part).");
  parser.AddOption("robots", "robots streaming at once", "8");
  parser.AddOption("scenario", "a scenario of the library by name, or a scenario JSON file",
                   "office_supplies");
  parser.AddOption("prompt", "index of the scenario's prompt every robot grounds", "0");
  parser.AddOption("views", "frames per scan", "10");
  parser.AddOption("interval", "seconds between a robot's frames", "0.5");
  parser.AddOption("latency", "seconds each MLLM answer takes", "1.5");
  parser.AddOption("mllm-concurrency", "MLLM calls the simulated host answers at once", "16");
  parser.AddOption("voxel", "field voxel size in metres", "0.002");
  parser.AddOption("single-runs", "sessions of one robot alone, one after another", "3");
  parser.AddOption("cpu-workers", "the server's CPU workers (0: the machine's cores)", "0");
  parser.AddOption("timeout", "seconds each session may take (the Ground call's deadline)", "180");
  parser.AddOption("json", "write the results to this JSON file", std::nullopt);
  AddWorldOptions(&parser);
  parser.AddFlag("hostile",
                 "then run the fleet again beside one more robot, a hostile one with a valid "
                 "token: every prompt of the scene at once over max_frames frames, 500 garbage "
                 "frames, 4 streams that send a config and nothing; the honest robots' p95 is "
                 "compared with the run without it");
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<int> robots = parser.IntOption("robots");
  absl::StatusOr<int> prompt_index = parser.IntOption("prompt");
  absl::StatusOr<int> views = parser.IntOption("views");
  absl::StatusOr<int> concurrency = parser.IntOption("mllm-concurrency");
  absl::StatusOr<int> single_runs = parser.IntOption("single-runs");
  absl::StatusOr<int> cpu_workers = parser.IntOption("cpu-workers");
  absl::StatusOr<double> interval = parser.DoubleOption("interval");
  absl::StatusOr<double> latency = parser.DoubleOption("latency");
  absl::StatusOr<double> voxel = parser.DoubleOption("voxel");
  absl::StatusOr<double> timeout = parser.DoubleOption("timeout");
  for (const absl::Status& st :
       {robots.status(), prompt_index.status(), views.status(), concurrency.status(),
        single_runs.status(), cpu_workers.status(), interval.status(), latency.status(),
        voxel.status(), timeout.status()}) {
    if (!st.ok()) return FailWith(st);
  }
  if (*robots < 1 || *robots > 256) {
    return FailWith(
        absl::InvalidArgumentError(absl::StrFormat("--robots: %d is outside [1, 256]", *robots)));
  }
  if (*views < 1 || *single_runs < 1) {
    return FailWith(absl::InvalidArgumentError(
        absl::StrFormat("--views %d and --single-runs %d must be positive", *views, *single_runs)));
  }
  absl::StatusOr<BenchWorld> world = WorldFromArgs(parser, 0);
  if (!world.ok()) return FailWith(world.status());
  absl::StatusOr<sim::Scenario> scenario = world->Scene(*parser.option("scenario"));
  if (!scenario.ok()) return FailWith(scenario.status());
  absl::StatusOr<sim::OracleOptions> oracle = world->Oracle("default");
  if (!oracle.ok()) return FailWith(oracle.status());
  std::printf("%s", world->Describe("default").c_str());
  if (*prompt_index < 0 || *prompt_index >= static_cast<int>(scenario->prompts.size())) {
    return FailWith(absl::InvalidArgumentError(absl::StrFormat(
        "--prompt: %d is outside [0, %d)", *prompt_index, scenario->prompts.size())));
  }
  const sim::Prompt& prompt = scenario->prompts[*prompt_index];
  absl::StatusOr<sim::SimulatedScan> scan = RenderScan(*scenario, *views, world->noise, 0);
  if (!scan.ok()) return FailWith(scan.status());
  std::vector<v1::Frame> frames;
  for (const PosedFrame& f : scan->frames) {
    frames.push_back(server::testing::FrameToProto(f, static_cast<int>(frames.size())));
  }

  server::testing::LoopbackOptions options;
  options.oracle = *oracle;
  options.oracle.latency_s = *latency;
  options.oracle_scenes = {*scenario};
  options.proxy_cache = false;  // every robot's question reaches the MLLM
  options.proxy_concurrency = *concurrency;
  const bool hostile = parser.flag("hostile");
  // The hostile robot is robot `robots`; its share of running places is the per-robot cap.
  options.server.tokens = server::testing::FleetTokens(*robots + (hostile ? 1 : 0));
  options.server.scheduling.cpu_workers = *cpu_workers;
  options.server.scheduling.max_running_sessions =
      std::max(8, *robots) +
      (hostile ? options.server.scheduling.max_running_sessions_per_robot : 0);
  options.server.store.max_sessions = 2 * *robots + *single_runs + (hostile ? 8 : 0);
  options.max_pointing_in_flight = std::max(16, *concurrency);
  options.client_access.token = server::testing::FleetToken(0);
  const int max_frames = options.server.limits.max_frames;
  absl::StatusOr<std::unique_ptr<server::testing::LoopbackStack>> stack =
      server::testing::LoopbackStack::Start(std::move(options));
  if (!stack.ok()) return FailWith(stack.status());
  const std::string target = absl::StrFormat("127.0.0.1:%d", (*stack)->server().port());
  v1::SessionConfig config =
      server::testing::SimConfig(*scenario, {prompt.text}, scan->frames.front().camera);
  config.mutable_options()->set_voxel_size_m(*voxel);
  const server::testing::RunOptions run_options{.frame_interval_s = *interval,
                                                .deadline_s = *timeout};

  // The server's stages, medians over the sessions: the wait for the last MLLM answer after the
  // capture, then the work after it.
  const char* const stages[] = {"pointing_wait", "fusion", "extraction", "grasp", "after_capture"};
  std::printf("%-10s %9s %4s %8s %8s", "run", "sessions", "ok", "p50_s", "p95_s");
  for (const char* stage : stages) std::printf(" %14s", stage);
  std::printf("\n");
  auto print = [&](const std::string& name, int sessions, const Round& r) {
    std::printf("%-10s %9d %4d %8.3f %8.3f", name.c_str(), sessions, r.ok_sessions,
                Percentile(r.latencies_s, 0.5), Percentile(r.latencies_s, 0.95));
    for (const char* stage : stages) std::printf(" %14.3f", StageP50(r, stage));
    std::printf("\n");
    for (const std::string& f : r.failures) std::printf("  %s\n", f.c_str());
  };
  Round single;
  for (int r = 0; r < *single_runs; ++r) {
    Judge(server::testing::RunFleet(target, 1, true, config, frames, run_options), *scenario,
          prompt, &single);
  }
  print("single", *single_runs, single);
  Round fleet;
  Judge(server::testing::RunFleet(target, *robots, true, config, frames, run_options), *scenario,
        prompt, &fleet);
  print(absl::StrFormat("%d robots", *robots), *robots, fleet);
  Round attacked;
  HostileReport hostile_report;
  if (hostile) {
    std::vector<std::string> prompts;
    for (const sim::Prompt& p : scenario->prompts) prompts.push_back(p.text);
    HostileRobot attacker(target, server::testing::FleetToken(*robots), config, prompts, frames,
                          max_frames, *timeout);
    attacker.Start();
    Judge(server::testing::RunFleet(target, *robots, true, config, frames, run_options), *scenario,
          prompt, &attacked);
    hostile_report = attacker.Join();
    print(absl::StrFormat("%d+hostile", *robots), *robots, attacked);
    for (const std::string& line : hostile_report.outcomes)
      std::printf("  hostile %s\n", line.c_str());
    std::printf("honest p95 beside the hostile robot / without it: %.2f\n",
                Percentile(attacked.latencies_s, 0.95) / Percentile(fleet.latencies_s, 0.95));
  }
  std::printf("peak memory %.0f MiB\n", PeakRssMib());

  nlohmann::json doc = {{"benchmark", "load"},
                        {"machine", MachineDescription()},
                        {"scenario", scenario->name()},
                        {"prompt", prompt.text},
                        {"views", *views},
                        {"width", scan->frames.front().camera.width()},
                        {"interval_s", *interval},
                        {"mllm_latency_s", *latency},
                        {"mllm_concurrency", *concurrency},
                        {"voxel_m", *voxel},
                        {"robots", *robots},
                        {"ok_sessions", fleet.ok_sessions},
                        {"p50_s", Percentile(fleet.latencies_s, 0.5)},
                        {"p95_s", Percentile(fleet.latencies_s, 0.95)},
                        {"single_ok_sessions", single.ok_sessions},
                        {"single_p50_s", Percentile(single.latencies_s, 0.5)},
                        {"single_p95_s", Percentile(single.latencies_s, 0.95)},
                        {"fleet", Summary(fleet)},
                        {"single", Summary(single)},
                        {"peak_rss_mib", PeakRssMib()}};
  if (hostile) {
    doc["hostile"] = Summary(attacked);
    doc["hostile"]["attacks"] = hostile_report.outcomes;
    doc["hostile_p95_ratio"] =
        Percentile(attacked.latencies_s, 0.95) / Percentile(fleet.latencies_s, 0.95);
  }
  if (std::optional<std::string> json = parser.option("json")) {
    if (absl::Status st = WriteText(*json, doc.dump(2) + "\n"); !st.ok()) return FailWith(st);
  }
  const bool attacked_ok = !hostile || attacked.ok_sessions == *robots;
  return fleet.ok_sessions == *robots && single.ok_sessions == *single_runs && attacked_ok ? 0 : 1;
}

}  // namespace p2a::bench
