// Grasp generation and selection time on the demo scene: a 10-view noisy scan fused into the
// RGB-D field with the oracle's masks for one prompt, then candidate generation and relevancy
// selection on its cloud, repeated; the median and best of the whole call and of each stage.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/sim_scan.h"
#include "bench/world_options.h"
#include "server/field/relevancy_field.h"
#include "server/grasp/grasp_generator.h"
#include "server/pipeline/session_settings.h"
#include "server/session/offline_grounding.h"
#include "server/testing/loopback_stack.h"
#include "sim/ground_truth.h"
#ifdef P2A_WITH_PHYSICS
#include "bench/grasp_outcome.h"
#include "sim/physics/lift_check.h"
#endif
#include "sim/oracle.h"
#include "sim/scenario.h"

namespace p2a::bench {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The part whose surface is nearest to p_W, with the distance.
std::string NearestPart(const sim::SceneModel& scene, const Eigen::Vector3d& p_W) {
  int best = 0;
  double best_d = INFINITY;
  for (int label = 1; label < scene.num_labels(); ++label) {
    const double d = sim::DistanceToPart(scene, label, p_W);
    if (d < best_d) std::tie(best_d, best) = std::tuple(d, label);
  }
  return absl::StrFormat("%s (%.1f mm)", scene.LabelName(best), best_d * 1e3);
}

}  // namespace

int RunGraspBench(const std::vector<std::string>& args) {
  ArgParser parser("p2a-bench grasp-gen [options]",
                   "Times grasp candidate generation and relevancy selection on the fused cloud\n"
                   "of a scenario's 10-view scan (the oracle's masks for one prompt).");
  parser.AddOption("scenario", "built-in scenario name or scenario JSON file", "office_supplies");
  parser.AddOption("prompt", "prompt id or text (default: the scenario's first)", std::nullopt);
  parser.AddOption("repeat", "timed runs", "7");
  parser.AddOption("threads", "threads, 0 for all cores", "0");
  parser.AddOption("seed", "grasp search seed", "0");
  parser.AddOption("json", "write the results to this JSON file", std::nullopt);
  parser.AddOption("list", "print the first N ranked grasps", "0");
  AddWorldOptions(&parser);
#ifdef P2A_WITH_PHYSICS
  parser.AddFlag("execute", "execute each listed grasp in the MuJoCo lift check");
#endif
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<int> repeat = parser.IntOption("repeat");
  absl::StatusOr<int> threads = parser.IntOption("threads");
  absl::StatusOr<int> seed = parser.IntOption("seed");
  absl::StatusOr<int> list = parser.IntOption("list");
  for (const absl::Status& st : {repeat.status(), threads.status(), seed.status(), list.status()}) {
    if (!st.ok()) return FailWith(st);
  }
  if (*repeat < 1) {
    return FailWith(
        absl::InvalidArgumentError(absl::StrFormat("--repeat must be >= 1, got %d", *repeat)));
  }
  absl::StatusOr<BenchWorld> world = WorldFromArgs(parser, 0);
  if (!world.ok()) return FailWith(world.status());
  absl::StatusOr<sim::Scenario> scenario = world->Scene(*parser.option("scenario"));
  if (!scenario.ok()) return FailWith(scenario.status());
  absl::StatusOr<sim::OracleOptions> oracle_options = world->Oracle("default");
  if (!oracle_options.ok()) return FailWith(oracle_options.status());
  std::printf("%s", world->Describe("default").c_str());
  const sim::Prompt* prompt = &scenario->prompts.front();
  if (std::optional<std::string> p = parser.option("prompt")) {
    prompt = scenario->FindPrompt(*p);
    if (!prompt) {
      return FailWith(absl::InvalidArgumentError(absl::StrFormat("--prompt: no prompt '%s'", *p)));
    }
  }

  absl::StatusOr<sim::SimulatedScan> scan = RenderScan(*scenario, 10, world->noise, 0);
  if (!scan.ok()) return FailWith(scan.status());
  const sim::Oracle oracle(scenario->scene, *oracle_options);
  grasp::GraspRequest request;
  request.relevancy_channel = RelevancyChannelName(0);
  request.workspace_W = scenario->scene.workspace_W();
  server::RecordedAnswers answers(1);
  for (size_t i = 0; i < scan->frames.size(); ++i) {
    const PosedFrame& frame = scan->frames[i];
    // The oracle sees the image, which was taken at the true pose.
    absl::StatusOr<sim::OracleAnswer> answer =
        oracle.Answer(*prompt, frame.camera, scan->true_poses[i]);
    if (!answer.ok()) return FailWith(answer.status());
    answers[0].push_back(answer->points);
    request.viewpoints_W.push_back(frame.pose.position_W());
  }
  // The fused cloud as a session builds it, without its grasp stage: that is what is timed here.
  server::OfflineSession session;
  session.frames = scan->frames;
  session.answers = &answers;
  absl::StatusOr<server::SessionSettings> settings = server::SettingsFromConfig(
      server::testing::SimConfig(*scenario, {prompt->text}, scan->frames.front().camera),
      session.limits);
  if (!settings.ok()) return FailWith(settings.status());
  session.settings = *std::move(settings);
  absl::StatusOr<server::OfflineGrounding> grounded = server::GroundOffline(session);
  if (!grounded.ok()) return FailWith(grounded.status());
  const std::optional<PointCloud>& cloud = grounded->cloud;

  grasp::GraspOptions options;
  options.threads = *threads;
  options.seed = static_cast<uint64_t>(*seed);
  std::vector<double> total, prepare, search, select;
  absl::StatusOr<grasp::GraspResult> result;
  for (int r = 0; r < *repeat; ++r) {
    const auto start = std::chrono::steady_clock::now();
    result = grasp::GenerateGrasps(*cloud, request, options);
    total.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
    if (!result.ok()) return FailWith(result.status());
    prepare.push_back(result->stats.prepare_ms);
    search.push_back(result->stats.search_ms);
    select.push_back(result->stats.select_ms);
  }
  const grasp::GraspStats& stats = result->stats;
  std::printf("%s, prompt \"%s\": %zu cloud points, %zu after crop and down-sampling\n",
              scenario->name().c_str(), prompt->text.c_str(), stats.input_points,
              stats.cloud_points);
  std::printf("%d seeds, %lld hands, %d candidates, %d after suppression, %zu returned\n",
              stats.seeds, static_cast<long long>(stats.hands), stats.candidates, stats.after_nms,
              result->grasps.size());
  auto print_rejects = [](const char* what, const grasp::RejectCounts& r) {
    std::printf(
        "%s: finger collision %lld, empty %lld, too wide or off-centre %lld, too narrow %lld, "
        "table %lld, palm/corridor %lld, friction cone %lld, twisting %lld, behind the pads %lld\n",
        what, static_cast<long long>(r.finger_collision), static_cast<long long>(r.empty),
        static_cast<long long>(r.too_wide), static_cast<long long>(r.too_narrow),
        static_cast<long long>(r.table), static_cast<long long>(r.palm_or_corridor),
        static_cast<long long>(r.not_antipodal), static_cast<long long>(r.unstable),
        static_cast<long long>(r.off_pads));
  };
  print_rejects("rejected", stats.rejects);
  std::printf("relevant region: %d seeds, %d candidates\n", stats.relevant_seeds,
              stats.relevant_candidates);
  print_rejects("  rejected there", stats.relevant_rejects);
  std::printf(
      "total %.1f ms median, %.1f ms best (prepare %.1f, search %.1f, select %.1f ms "
      "median) over %d runs\n",
      Median(total), *std::min_element(total.begin(), total.end()), Median(prepare), Median(search),
      Median(select), *repeat);
  nlohmann::json doc = {{"benchmark", "grasp-gen"},
                        {"scenario", scenario->name()},
                        {"prompt", prompt->text},
                        {"machine", MachineDescription()},
                        {"threads", *threads},
                        {"repeat", *repeat},
                        {"input_points", stats.input_points},
                        {"cloud_points", stats.cloud_points},
                        {"seeds", stats.seeds},
                        {"hands", stats.hands},
                        {"candidates", stats.candidates},
                        {"after_nms", stats.after_nms},
                        {"returned", result->grasps.size()},
                        {"total_ms", Median(total)},
                        {"best_total_ms", *std::min_element(total.begin(), total.end())},
                        {"prepare_ms", Median(prepare)},
                        {"search_ms", Median(search)},
                        {"select_ms", Median(select)},
                        {"peak_rss_mib", PeakRssMib()}};
  if (result->grasps.empty()) {
    std::printf("no grasp: %s\n", result->empty_reason.c_str());
    doc["empty_reason"] = result->empty_reason;
  } else {
    const grasp::Grasp& g = result->grasps.front();
    const std::string part = NearestPart(scenario->scene, g.X_WG.translation());
    std::printf(
        "chosen: relevancy %.2f (smoothed %.2f), quality %.2f, width %.1f mm, centre nearest %s\n",
        g.relevancy, g.smoothed_relevancy, g.quality, g.width_m * 1e3, part.c_str());
    doc["chosen"] = {{"relevancy", g.relevancy}, {"smoothed_relevancy", g.smoothed_relevancy},
                     {"quality", g.quality},     {"width_m", g.width_m},
                     {"nearest_part", part},     {"graspnet", grasp::ToGraspnetArray(g)}};
  }
#ifdef P2A_WITH_PHYSICS
  std::optional<sim::LiftChecker> checker;
  if (parser.flag("execute") && *list > 0) {
    absl::StatusOr<sim::LiftChecker> created = sim::LiftChecker::Create(scenario->scene);
    if (!created.ok()) return FailWith(created.status());
    checker = *std::move(created);
  }
#endif
  for (int i = 0; i < std::min<int>(*list, result->grasps.size()); ++i) {
    const grasp::Grasp& g = result->grasps[i];
    const Eigen::Vector3d a = g.X_WG.rotation().col(0);
    std::printf(
        "  #%d relevancy %.2f (smoothed %.2f, held %.2f) quality %.2f mu %.1f width %.1f opening "
        "%.0f depth %.1f mm approach %.2f %.2f %.2f, contacts on %s | %s\n",
        i, g.relevancy, g.smoothed_relevancy, g.closing_relevancy, g.quality, g.friction_mu,
        g.width_m * 1e3, g.opening_m * 1e3, g.depth_m * 1e3, a.x(), a.y(), a.z(),
        NearestPart(scenario->scene, g.contacts_W[0]).c_str(),
        NearestPart(scenario->scene, g.contacts_W[1]).c_str());
#ifdef P2A_WITH_PHYSICS
    if (checker) {
      absl::StatusOr<sim::LiftOutcome> outcome =
          checker->Check({sim::HandPoseForGrasp(g.X_WG, g.depth_m),
                          PreGraspOpening(g.width_m, g.opening_m, sim::kFrankaMaxOpening)});
      if (!outcome.ok()) return FailWith(outcome.status());
      std::printf("     lift check: %s\n", outcome->detail.c_str());
    }
#endif
  }
  std::printf("peak memory %.0f MiB\n", PeakRssMib());
  if (std::optional<std::string> json = parser.option("json")) {
    if (absl::Status st = WriteText(*json, doc.dump(2) + "\n"); !st.ok()) return FailWith(st);
  }
  return 0;
}

}  // namespace p2a::bench
