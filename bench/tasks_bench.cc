// Task benchmark: for every task of the task library (sim/scenarios with tasks), a
// rendered scan goes through the grounding server on loopback (the oracle MLLM behind the
// pointing proxy) with the task's two prompts, and the planned handover or placements are
// judged against the simulator's true geometry (sim/task_judge.h): a handover succeeds when
// its grasp is on the safe part and the dangerous part points more than 90 degrees away from the
// human; a place pose when it lies in the target region and the moved object overlaps nothing.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/seeds.h"
#include "bench/sim_scan.h"
#include "bench/world_options.h"
#include "server/testing/loopback_stack.h"
#include "sim/oracle.h"
#include "sim/scenario.h"
#include "sim/task_judge.h"

namespace p2a::bench {
namespace {

namespace v1 = point2act::v1;

double Share(int n, int of) { return of > 0 ? static_cast<double>(n) / of : 0.0; }

int RunTasksOnce(const std::vector<std::string>& args) {
  ArgParser parser("p2a-bench tasks [options]",
                   "Safe handover and context-aware pick and place on the task library: the "
                   "share of handovers whose grasp is on the safe part and whose dangerous part "
                   "points more than 90 degrees away from the human, and the share of place "
                   "poses inside the target region and free of collisions (the simulator's true "
                   "geometry).");
  parser.AddOption("views", "scan views", "10");
  parser.AddOption("preset", "oracle MLLM error preset", "default");
  parser.AddOption(
      "seed", "seed of the world: oracle, depth and pose noise, table (the first of --seeds)", "0");
  AddSeedsOption(&parser);
  parser.AddOption("scenario", "only this scenario of the task library, or a scenario JSON file",
                   std::nullopt);
  AddWorldOptions(&parser);
  parser.AddOption("json", "write the results to this JSON file", std::nullopt);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<int> views = parser.IntOption("views");
  absl::StatusOr<int> seed = parser.IntOption("seed");
  if (!views.ok()) return FailWith(views.status());
  if (!seed.ok()) return FailWith(seed.status());
  absl::StatusOr<BenchWorld> world = WorldFromArgs(parser, static_cast<uint64_t>(*seed));
  if (!world.ok()) return FailWith(world.status());
  const std::string preset = *parser.option("preset");
  absl::StatusOr<sim::OracleOptions> oracle = world->Oracle(preset);
  if (!oracle.ok()) return FailWith(oracle.status());
  absl::StatusOr<std::vector<sim::Scenario>> library =
      world->Scenes(Library::kTasks, parser.option("scenario"));
  if (!library.ok()) return FailWith(library.status());
  std::printf("%s", world->Describe(preset).c_str());

  server::testing::LoopbackOptions options;
  options.oracle = *oracle;
  options.oracle.latency_s = 0;
  // The proxy's oracle answers for the scenes as this world rendered them.
  options.oracle_scenes = *library;
  absl::StatusOr<std::unique_ptr<server::testing::LoopbackStack>> stack =
      server::testing::LoopbackStack::Start(std::move(options));
  if (!stack.ok()) return FailWith(stack.status());

  int handovers = 0, handover_ok = 0, places = 0, place_ok = 0, place_tasks = 0;
  double worst_plane_angle_deg = 0, worst_plane_height_m = 0;
  nlohmann::json rows = nlohmann::json::array();
  std::printf("%-26s %-16s %s\n", "scenario", "task", "outcome");
  for (const sim::Scenario& scenario : *library) {
    absl::StatusOr<sim::SimulatedScan> scan =
        RenderScan(scenario, *views, world->noise, static_cast<uint64_t>(*seed));
    if (!scan.ok()) return FailWith(scan.status());
    std::vector<v1::Frame> frames;
    for (const PosedFrame& f : scan->frames) {
      frames.push_back(server::testing::FrameToProto(f, static_cast<int>(frames.size())));
    }
    for (const sim::Task& task : scenario.tasks) {
      v1::SessionConfig config =
          server::testing::SimConfig(scenario, {}, scan->frames.front().camera);
      sim::SetTask(scenario, task, &config);
      const server::testing::GroundRun run =
          server::testing::RunGround((*stack)->stub(), config, frames);
      nlohmann::json row = {{"scenario", scenario.name()}, {"task", task.id}};
      std::string line;
      const std::optional<v1::GroundingResult> result = run.result();
      if (task.kind == sim::Task::Kind::kHandover) {
        ++handovers;
        absl::StatusOr<sim::HandoverJudgement> j =
            result ? sim::JudgeHandover(scenario, task, *result)
                   : absl::StatusOr<sim::HandoverJudgement>(
                         absl::InternalError(run.status.error_message()));
        if (j.ok()) {
          handover_ok += j->success;
          const v1::Grasp& g = result->grasps(result->task().handover().grasp_index());
          line = absl::StrFormat("%s %s, grasp relevancy %.2f", j->success ? "ok  " : "FAIL",
                                 j->detail, g.relevancy());
          row.update({{"success", j->success},
                      {"grasp_on_safe_part", j->grasp_on_safe_part},
                      {"true_angle_deg", j->angle_rad * 180 / M_PI},
                      {"planned_angle_deg", result->task().handover().angle_rad() * 180 / M_PI}});
        } else {
          line = "FAIL " + std::string(j.status().message());
          row.update({{"success", false}, {"error", std::string(j.status().message())}});
        }
      } else {
        ++place_tasks;
        absl::StatusOr<sim::PickPlaceJudgement> j =
            result ? sim::JudgePickPlace(scenario, task, *result)
                   : absl::StatusOr<sim::PickPlaceJudgement>(
                         absl::InternalError(run.status.error_message()));
        if (!j.ok() || j->places.empty()) {
          ++places;  // no place pose counts as one failed placement
          const std::string why =
              !j.ok() ? std::string(j.status().message())
                      : absl::StrFormat("no place pose for a footprint of radius %.3f m: %s",
                                        result->task().pick_place().footprint_radius_m(),
                                        result->task().pick_place().empty_reason());
          line = "FAIL " + why;
          row.update({{"places", 0}, {"error", why}});
        } else {
          int ok = 0;
          nlohmann::json judged = nlohmann::json::array();
          for (const sim::PlaceJudgement& p : j->places) {
            ok += p.success;
            judged.push_back(
                {{"inside", p.inside}, {"collision_free", p.collision_free}, {"detail", p.detail}});
          }
          places += static_cast<int>(j->places.size());
          place_ok += ok;
          line = absl::StrFormat("%d/%d place poses ok, grasp on %s", ok, j->places.size(),
                                 scenario.scene.LabelName(j->grasp_label));
          for (const sim::PlaceJudgement& p : j->places) {
            if (!p.success) line += "; " + p.detail;
          }
          row.update({{"places", j->places.size()},
                      {"places_ok", ok},
                      {"grasp_on_target", j->grasp_on_target},
                      {"judged", judged}});
        }
      }
      if (result) {
        row["total_s"] = result->total_s();
        const sim::SupportPlaneError e =
            sim::JudgeSupportPlane(scenario.scene, result->support_plane());
        row["support_plane"] = {{"angle_error_deg", e.angle_deg}, {"height_error_m", e.height_m}};
        worst_plane_angle_deg = std::max(worst_plane_angle_deg, e.angle_deg);
        worst_plane_height_m = std::max(worst_plane_height_m, std::abs(e.height_m));
      }
      rows.push_back(row);
      std::printf("%-26s %-16s %s\n", scenario.name().c_str(), task.id.c_str(), line.c_str());
      std::fflush(stdout);
    }
  }
  std::printf("\nhandovers: %d/%d (%.1f%%)   place poses: %d/%d (%.1f%%) over %d tasks\n",
              handover_ok, handovers, 100 * Share(handover_ok, handovers), place_ok, places,
              100 * Share(place_ok, places), place_tasks);
  std::printf("support plane against the true table: worst normal %.2f deg, worst height %.1f mm\n",
              worst_plane_angle_deg, 1e3 * worst_plane_height_m);
  if (std::optional<std::string> path = parser.option("json")) {
    const nlohmann::json out = {{"benchmark", "tasks"},
                                {"machine", MachineDescription()},
                                {"views", *views},
                                {"preset", preset},
                                {"seed", *seed},
                                {"world", world->Json(preset)},
                                {"support_plane_worst_angle_deg", worst_plane_angle_deg},
                                {"support_plane_worst_height_m", worst_plane_height_m},
                                {"handover_success", Share(handover_ok, handovers)},
                                {"handovers", handovers},
                                {"place_success", Share(place_ok, places)},
                                {"place_poses", places},
                                {"place_tasks", place_tasks},
                                {"peak_rss_mib", PeakRssMib()},
                                {"tasks", rows}};
    if (absl::Status st = WriteText(*path, out.dump(1) + "\n"); !st.ok()) return FailWith(st);
  }
  return 0;
}

}  // namespace

int RunTasksBench(const std::vector<std::string>& args) {
  return RunOverSeeds("tasks", args, {{"handover_success"}, {"place_success"}}, RunTasksOnce);
}

}  // namespace p2a::bench
