// Grasp benchmark (the paper's real-robot table, in simulation): for every scenario prompt, a
// 10-view scan goes through the server's own session pipeline in-process (decode, fusion, the
// oracle MLLM's masks, surface, answer, the grasp stage), and its best grasp is executed by the
// MuJoCo lift check. MLLM* (the single-view baseline) takes each scan view's answer in turn,
// unprojects it with that view's depth and executes the grasp candidate nearest to the point.
// Each trial scores the paper's Object, Part and Lift success and, when it fails, why.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/chart.h"
#include "bench/grasp_outcome.h"
#include "bench/seeds.h"
#include "bench/sim_scan.h"
#include "bench/world_options.h"
#include "proto/api_convert.h"
#include "server/field/answer.h"
#include "server/field/nerf/field_training.h"
#include "server/field/nerf/rgb_field.h"
#include "server/field/single_view.h"
#include "server/field/tsdf/rgbd_field.h"
#include "server/grasp/grasp_generator.h"
#include "server/grasp/support_plane.h"
#include "server/pipeline/generator_grasp_planner.h"
#include "server/pipeline/session_settings.h"
#include "server/session/offline_grounding.h"
#include "server/testing/loopback_stack.h"
#include "sim/ground_truth.h"
#include "sim/oracle.h"
#include "sim/physics/lift_check.h"
#include "sim/scenario.h"

namespace p2a::bench {
namespace {

namespace v1 = point2act::v1;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// p2a-agent refuses a best grasp with less relevancy than this that does not hold the field's
// answer (GraspOnPrompt; it opens as PreGraspOpening says): the benchmark executes
// grasps as the agent does.
constexpr double kMinGraspRelevancy = 0.05;
// MLLM*'s seeds: the generator's relevant seeds go near the unprojected point (a Gaussian
// "relevancy" of this sigma around it), so that the baseline is never short of candidates there.
constexpr double kSingleViewSigmaM = 0.01;
constexpr char kSingleViewChannel[] = "single_view";

// A scenario rendered once: scan frames (noisy depth), their ground truth, the frames as a robot
// sends them, and the scene's geometry fused for MLLM*'s grasps.
struct PreparedScenario {
  const sim::Scenario* scenario = nullptr;
  std::vector<PosedFrame> scan;
  std::vector<sim::ViewGroundTruth> truth;
  std::vector<v1::Frame> frames;
  PointCloud geometry;
  double geometry_s = 0;  // fusing the scan and extracting its cloud
};

// One executed (or not) grasp and its judgement.
struct Trial {
  TrialScore score;
  bool liftable = true;
  bool graspable = true;  // the prompt has no sim::Prompt::not_graspable reason
  double runtime_s = 0;
  std::string detail;  // the lift check's words, or why there was no grasp
  std::vector<int> touched;
};

// Scores of one method over many trials; Lift is also kept over the liftable prompts only, and
// all three over the graspable prompts only.
struct Tally {
  int trials = 0, object = 0, part = 0, lift = 0;
  int liftable_trials = 0, liftable_lift = 0;
  int graspable_trials = 0, graspable_object = 0, graspable_part = 0, graspable_lift = 0;
  std::map<std::string, int> failures;
  std::vector<double> runtime_s;

  void Add(const Trial& t) {
    ++trials;
    object += t.score.object;
    part += t.score.part;
    lift += t.score.lift;
    if (t.liftable) {
      ++liftable_trials;
      liftable_lift += t.score.lift;
    }
    if (t.graspable) {
      ++graspable_trials;
      graspable_object += t.score.object;
      graspable_part += t.score.part;
      graspable_lift += t.score.lift;
    }
    if (t.score.failure != GraspFailure::kNone)
      ++failures[std::string(GraspFailureName(t.score.failure))];
    runtime_s.push_back(t.runtime_s);
  }
  static double Share(int n, int of) { return of > 0 ? static_cast<double>(n) / of : 0.0; }
  double MedianRuntime() const {
    if (runtime_s.empty()) return NAN;
    std::vector<double> r = runtime_s;
    std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
    return r[r.size() / 2];
  }
  nlohmann::json Json() const {
    nlohmann::json f = nlohmann::json::object();
    for (const auto& [name, n] : failures) f[name] = n;
    return {{"object", Share(object, trials)},
            {"part", Share(part, trials)},
            {"lift", Share(lift, trials)},
            {"lift_liftable", Share(liftable_lift, liftable_trials)},
            {"trials", trials},
            {"liftable_trials", liftable_trials},
            {"graspable",
             {{"object", Share(graspable_object, graspable_trials)},
              {"part", Share(graspable_part, graspable_trials)},
              {"lift", Share(graspable_lift, graspable_trials)},
              {"trials", graspable_trials}}},
            {"failures", f},
            {"median_runtime_s", MedianRuntime()}};
  }
};

// How MLLM* chooses its grasp among the candidates on its view's point.
enum class SingleViewRule {
  kRanked,   // Point2Act's own grasp ranking, the unprojected point as the field's answer
  kNearest,  // the candidate whose contact centre is nearest to the point
};

struct Config {
  std::string preset;
  // Point2Act's answer and ranking (--method), and the agent's refusal of a best grasp below this
  // relevancy that does not hold the answer (0: none, the paper's robot executes its best grasp).
  server::GroundingMethod method;
  double min_grasp_relevancy = kMinGraspRelevancy;
  SingleViewRule single_view_rule = SingleViewRule::kRanked;
  sim::OracleOptions oracle;
  grasp::GraspOptions grasp;
  bool verbose = false;
  bool mllm_star = true;  // false: Point2Act only (faster, for iterating on a subset)
  // Point2Act RGB: the RGB field's clouds that p2a-nerf-bench (or p2a-bench localization
  // --rgb-export on a GPU machine) wrote, <dir>/<preset>/<scenario>_<iterations>.cloud; empty:
  // no RGB row.
  std::string rgb_clouds_dir;
  int rgb_iterations = 300;
};

absl::StatusOr<PreparedScenario> Prepare(const sim::Scenario& scenario, int views,
                                         const sim::ScanNoiseOptions& noise, uint64_t seed) {
  PreparedScenario p;
  p.scenario = &scenario;
  absl::StatusOr<sim::SimulatedScan> scan = RenderScan(scenario, views, noise, seed);
  if (!scan.ok()) return scan.status();
  p.scan = std::move(scan->frames);
  for (size_t i = 0; i < p.scan.size(); ++i) {
    const PosedFrame& f = p.scan[i];
    // Ground truth of what the camera saw, at its true pose; the frames carry the reported one.
    absl::StatusOr<sim::ViewGroundTruth> truth =
        sim::ViewGroundTruth::Compute(scenario.scene, f.camera, scan->true_poses[i]);
    if (!truth.ok()) return truth.status();
    p.truth.push_back(*std::move(truth));
    p.frames.push_back(server::testing::FrameToProto(f, static_cast<int>(i)));
  }
  // MLLM*'s geometry: the same field library on the same frames, without relevancy.
  const Clock::time_point start = Clock::now();
  absl::StatusOr<std::unique_ptr<RgbdField>> field =
      RgbdField::Create(scenario.scene.workspace_W(), 1);
  if (!field.ok()) return field.status();
  for (const PosedFrame& f : p.scan) {
    if (absl::StatusOr<int> index = (*field)->AddFrame(f); !index.ok()) return index.status();
  }
  absl::StatusOr<PointCloud> cloud = (*field)->ExtractCloud();
  if (!cloud.ok()) return cloud.status();
  p.geometry = *std::move(cloud);
  p.geometry_s = SecondsSince(start);
  return p;
}

// Executes a grasp in the lift check and scores it.
// The hand goes where the robot's TCP would (sim::HandPoseForGrasp): its fingertips reach the
// grasp's depth_m beyond X_WG's origin.
absl::Status Execute(sim::LiftChecker& checker, const sim::SceneModel& scene,
                     const sim::Prompt& prompt, const RigidTransform& X_WG, double width_m,
                     double opening_m, double depth_m, bool answer_on_target, Trial* trial) {
  absl::StatusOr<sim::LiftOutcome> outcome =
      checker.Check({sim::HandPoseForGrasp(X_WG, depth_m),
                     PreGraspOpening(width_m, opening_m, sim::kFrankaMaxOpening)});
  if (!outcome.ok()) return outcome.status();
  TrialFacts facts;
  facts.grasp_found = true;
  facts.answer_on_target = answer_on_target;
  facts.pad_labels = outcome->closed_finger_labels;
  facts.lifted_object = outcome->object_index;
  facts.lift_success = outcome->success;
  trial->score = ScoreTrial(scene, prompt.target_labels, facts);
  trial->detail = outcome->detail;
  trial->touched = outcome->touched_labels;
  return absl::OkStatus();
}

// The executed grasp in a few words: relevancy (and whether it holds the answer), approach
// direction, opening and depth.
std::string GraspSummary(const RigidTransform& X_WG, const v1::Grasp& g) {
  const Eigen::Vector3d a = X_WG.rotation().col(0);
  return absl::StrFormat(
      " (relevancy %.2f%s; approach %.2f %.2f %.2f, width %.1f mm, depth %.1f mm)", g.relevancy(),
      g.holds_answer() ? ", holds the answer" : "", a.x(), a.y(), a.z(), 1000 * g.width_m(),
      1000 * g.depth_m());
}

// A method's best grasp (nullptr: none, for `empty_reason`), executed as p2a-agent would:
// refused by the agent's rule (GraspOnPrompt with min_relevancy; 0 refuses none), else executed
// and described.
absl::Status ExecuteBest(sim::LiftChecker& checker, const sim::SceneModel& scene,
                         const sim::Prompt& prompt, const v1::Grasp* best,
                         const std::string& empty_reason, bool answer_on_target,
                         double min_relevancy, Trial* trial) {
  if (best == nullptr || !GraspOnPrompt(*best, min_relevancy)) {
    trial->score = ScoreTrial(scene, prompt.target_labels, {});
    trial->detail =
        best == nullptr
            ? "the grasp stage found no grasp" + (empty_reason.empty() ? "" : ": " + empty_reason)
            : absl::StrFormat(
                  "the best grasp's relevancy %.2f is below the agent's %.2f and it "
                  "does not hold the answer",
                  best->relevancy(), min_relevancy);
    return absl::OkStatus();
  }
  absl::StatusOr<RigidTransform> X_WG = RigidTransformFromProto(best->x_wg(), "grasp.X_WG");
  if (!X_WG.ok()) return X_WG.status();
  if (absl::Status st = Execute(checker, scene, prompt, *X_WG, best->width_m(), best->opening_m(),
                                best->depth_m(), answer_on_target, trial);
      !st.ok()) {
    return st;
  }
  trial->detail += GraspSummary(*X_WG, *best);
  return absl::OkStatus();
}

// Point2Act RGB-D: one server session for the prompt, its best grasp executed.
absl::StatusOr<Trial> RunPoint2Act(const PreparedScenario& s, const sim::Prompt& prompt,
                                   const sim::Oracle& oracle, const Config& config,
                                   server::GraspPlanner* planner, sim::LiftChecker& checker) {
  const server::ServerLimits limits;
  absl::StatusOr<server::SessionSettings> settings = server::SettingsFromConfig(
      server::testing::SimConfig(*s.scenario, {prompt.text}, s.scan.front().camera), limits);
  if (!settings.ok()) return settings.status();
  // The oracle's answers for the scan views, from the ground truth at their true poses.
  server::RecordedAnswers answers(1);
  for (const sim::ViewGroundTruth& truth : s.truth) {
    answers[0].push_back(oracle.Answer(prompt, truth).points);
  }
  server::OfflineSession session;
  session.settings = *std::move(settings);
  session.settings.method = config.method;
  session.limits = limits;
  session.wire_frames = s.frames;
  session.answers = &answers;
  session.grasps = planner;
  session.keep_cloud = false;  // only the result is judged
  absl::StatusOr<server::OfflineGrounding> grounded = server::GroundOffline(session);
  if (!grounded.ok()) return grounded.status();
  const v1::GroundingResult* result = &grounded->result;

  Trial trial;
  trial.runtime_s = result->total_s();
  const v1::PromptResult& answer = result->prompts(0);
  bool answer_on_target = false;
  if (answer.modes_size() > 0) {
    const v1::Vec3& p = answer.modes(0).p_w();
    answer_on_target = PointOnTarget(s.scenario->scene, prompt.target_labels,
                                     Eigen::Vector3d(p.x(), p.y(), p.z()));
  }
  const v1::Grasp* best =
      answer.grasp_indices_size() > 0 ? &result->grasps(answer.grasp_indices(0)) : nullptr;
  if (absl::Status st =
          ExecuteBest(checker, s.scenario->scene, prompt, best, answer.no_grasp_reason(),
                      answer_on_target, config.min_grasp_relevancy, &trial);
      !st.ok()) {
    return st;
  }
  return trial;
}

// Point2Act RGB: the RGB field's cloud of the scene (every prompt's channel, trained elsewhere
// on the same scan and oracle masks), the answer and the grasp stage as an RGB session runs
// them (the sparse fill; the views' vote left out: it judges only whether the answer is on the
// target), its best grasp executed.
absl::StatusOr<Trial> RunPoint2ActRgb(const PreparedScenario& s, const PointCloud& cloud,
                                      int prompt_index, const Config& config,
                                      server::GraspPlanner* planner, sim::LiftChecker& checker) {
  const sim::Prompt& prompt = s.scenario->prompts[prompt_index];
  const std::string channel = RelevancyChannelName(prompt_index);
  Trial trial;
  const Clock::time_point start = Clock::now();
  absl::StatusOr<FieldAnswer> answer = server::FindMethodAnswer(
      cloud, channel, config.method, v1::GROUNDING_MODE_RGB, AnswerOptions().max_modes, {});
  if (!answer.ok()) return answer.status();
  const bool answer_on_target =
      PointOnTarget(s.scenario->scene, prompt.target_labels, answer->best_W.cast<double>());
  server::GraspQuery query;
  query.cloud_W = &cloud;
  query.relevancy_channel = channel;
  query.workspace_W = s.scenario->scene.workspace_W();
  for (const PosedFrame& f : s.scan) query.viewpoints_W.push_back(f.pose.position_W());
  // As SessionPipeline::PlanGrasps passes it.
  server::SetGraspSelection(config.method, answer->surface_W.cast<double>(), &query);
  absl::StatusOr<server::GraspPlan> plan = planner->Plan(query);
  if (!plan.ok()) return plan.status();
  trial.runtime_s = SecondsSince(start);
  if (absl::Status st =
          ExecuteBest(checker, s.scenario->scene, prompt,
                      plan->grasps.empty() ? nullptr : &plan->grasps.front(), plan->empty_reason,
                      answer_on_target, config.min_grasp_relevancy, &trial);
      !st.ok()) {
    return st;
  }
  return trial;
}

// MLLM*'s grasp for one view's point p_W, with a "relevancy" of kSingleViewSigmaM around it in
// cloud's kSingleViewChannel: ranked as Point2Act ranks its grasps (the point as the answer),
// and refused as p2a-agent refuses them, or (kNearest) the candidate nearest to the point.
absl::Status ExecuteSingleView(const PreparedScenario& s, const sim::Prompt& prompt,
                               const PointCloud& cloud, const Plane& support,
                               const Eigen::Vector3d& p_W, const Config& config,
                               server::GraspPlanner* planner, sim::LiftChecker& checker,
                               Trial* trial) {
  const sim::SceneModel& scene = s.scenario->scene;
  const bool on_target = PointOnTarget(scene, prompt.target_labels, p_W);
  std::vector<Eigen::Vector3d> viewpoints_W;
  for (const PosedFrame& f : s.scan) viewpoints_W.push_back(f.pose.position_W());
  if (config.single_view_rule == SingleViewRule::kRanked) {
    server::GraspQuery query;
    query.cloud_W = &cloud;
    query.relevancy_channel = kSingleViewChannel;
    query.workspace_W = scene.workspace_W();
    query.viewpoints_W = viewpoints_W;
    query.support = support;
    server::SetGraspSelection(server::GroundingMethod::Point2Act(), p_W, &query);
    absl::StatusOr<server::GraspPlan> plan = planner->Plan(query);
    if (!plan.ok()) return plan.status();
    return ExecuteBest(checker, scene, prompt,
                       plan->grasps.empty() ? nullptr : &plan->grasps.front(), plan->empty_reason,
                       on_target, kMinGraspRelevancy, trial);
  }
  grasp::GraspRequest request;
  request.relevancy_channel = kSingleViewChannel;
  request.workspace_W = scene.workspace_W();
  request.viewpoints_W = viewpoints_W;
  request.support = support;
  grasp::GraspOptions options = config.grasp;
  options.max_grasps = 0;  // every candidate: the nearest one is chosen below
  absl::StatusOr<grasp::GraspResult> result = grasp::GenerateGrasps(cloud, request, options);
  if (!result.ok()) return result.status();
  std::vector<Eigen::Vector3d> centres;
  for (const grasp::Grasp& g : result->grasps) centres.push_back(g.X_WG.translation());
  const std::optional<size_t> nearest = NearestIndex(centres, p_W);
  if (!nearest) {
    trial->score = ScoreTrial(scene, prompt.target_labels, {});
    trial->detail = "no grasp: " + result->empty_reason;
    return absl::OkStatus();
  }
  const grasp::Grasp& g = result->grasps[*nearest];
  return Execute(checker, scene, prompt, g.X_WG, g.width_m, g.opening_m, g.depth_m, on_target,
                 trial);
}

// MLLM*: one trial per scan view, its answer unprojected and a grasp on it executed.
absl::StatusOr<std::vector<Trial>> RunSingleView(const PreparedScenario& s,
                                                 const sim::Prompt& prompt,
                                                 const sim::Oracle& oracle, const Config& config,
                                                 server::GraspPlanner* planner,
                                                 sim::LiftChecker& checker) {
  std::vector<Trial> trials;
  PointCloud cloud = s.geometry;
  // The table as the server finds it (SessionPipeline), on the same cloud.
  grasp::SupportPlaneRequest support;
  support.workspace_W = s.scenario->scene.workspace_W();
  for (const PosedFrame& f : s.scan) support.viewpoints_W.push_back(f.pose.position_W());
  const Plane table = grasp::EstimateSupportPlane(cloud, support).plane;
  for (size_t v = 0; v < s.scan.size(); ++v) {
    Trial trial;
    const Clock::time_point start = Clock::now();
    const sim::OracleAnswer answer = oracle.Answer(prompt, s.truth[v]);
    const std::optional<Eigen::Vector3d> p_W =
        UnprojectSingleView({s.scan[v].camera, s.scan[v].pose, s.scan[v].depth, answer.points});
    if (!p_W) {
      // "Not in image", or no depth under the point: the answer gave the baseline nothing to
      // grasp, a localization failure.
      trial.score.failure = GraspFailure::kLocalization;
      trial.detail = answer.points.empty() ? "the view's answer: not in image"
                                           : "no depth under the view's answer";
      trial.runtime_s = s.geometry_s + SecondsSince(start);
      trials.push_back(trial);
      continue;
    }
    std::vector<float>& rel = cloud.channels[kSingleViewChannel];
    rel.resize(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
      const double d2 = (cloud.points[i].cast<double>() - *p_W).squaredNorm();
      rel[i] = static_cast<float>(std::exp(-d2 / (2 * kSingleViewSigmaM * kSingleViewSigmaM)));
    }
    if (absl::Status st =
            ExecuteSingleView(s, prompt, cloud, table, *p_W, config, planner, checker, &trial);
        !st.ok()) {
      return st;
    }
    trial.runtime_s = s.geometry_s + SecondsSince(start);
    trials.push_back(trial);
  }
  return trials;
}

std::string Labels(const sim::SceneModel& scene, const std::vector<int>& labels) {
  std::vector<std::string> names;
  for (int label : labels) names.push_back(scene.LabelName(label));
  return names.empty() ? "-" : absl::StrJoin(names, ",");
}

std::string Flags(const TrialScore& s) {
  return absl::StrFormat("%c%c%c", s.object ? 'O' : '-', s.part ? 'P' : '-', s.lift ? 'L' : '-');
}

// Whether a prompt's targets can be lifted by a parallel gripper at all, by construction: see
// LiftableByConstruction.
bool PromptLiftable(const sim::SceneModel& scene, const sim::Prompt& prompt) {
  for (int label : prompt.target_labels) {
    if (LiftableByConstruction(scene, scene.PartOfLabel(label).object_index)) return true;
  }
  return false;
}

struct PresetResult {
  Tally point2act, point2act_rgb, single_view;
  nlohmann::json prompts = nlohmann::json::array();
};

absl::StatusOr<PresetResult> RunPreset(const std::vector<PreparedScenario>& prepared,
                                       const Config& config) {
  PresetResult out;
  std::unique_ptr<server::GraspPlanner> planner = server::MakeGeneratorGraspPlanner(config.grasp);
  for (const PreparedScenario& s : prepared) {
    const sim::SceneModel& scene = s.scenario->scene;
    const sim::Oracle oracle(scene, config.oracle);
    absl::StatusOr<sim::LiftChecker> checker = sim::LiftChecker::Create(scene);
    if (!checker.ok()) return checker.status();
    std::optional<PointCloud> rgb_cloud;
    if (!config.rgb_clouds_dir.empty()) {
      const std::string path =
          absl::StrFormat("%s/%s/%s_%d.cloud", config.rgb_clouds_dir, config.preset,
                          s.scenario->name(), config.rgb_iterations);
      nerf::SurfaceCloud surface;
      if (std::string error = nerf::ReadSurfaceCloud(path, &surface); !error.empty()) {
        return absl::NotFoundError("--rgb-clouds: " + error);
      }
      rgb_cloud =
          RgbField::ToPointCloud(surface, static_cast<int>(s.scenario->prompts.size()), true);
    }
    for (size_t p = 0; p < s.scenario->prompts.size(); ++p) {
      const sim::Prompt& prompt = s.scenario->prompts[p];
      const bool liftable = PromptLiftable(scene, prompt);
      const bool graspable = prompt.not_graspable.empty();
      absl::StatusOr<Trial> fused =
          RunPoint2Act(s, prompt, oracle, config, planner.get(), *checker);
      if (!fused.ok()) return fused.status();
      fused->liftable = liftable;
      fused->graspable = graspable;
      out.point2act.Add(*fused);
      std::optional<Trial> rgb;
      if (rgb_cloud) {
        absl::StatusOr<Trial> trial =
            RunPoint2ActRgb(s, *rgb_cloud, static_cast<int>(p), config, planner.get(), *checker);
        if (!trial.ok()) return trial.status();
        rgb = *trial;
        rgb->liftable = liftable;
        rgb->graspable = graspable;
        out.point2act_rgb.Add(*rgb);
      }
      absl::StatusOr<std::vector<Trial>> single =
          config.mllm_star ? RunSingleView(s, prompt, oracle, config, planner.get(), *checker)
                           : std::vector<Trial>{};
      if (!single.ok()) return single.status();
      Tally prompt_single;
      for (Trial& t : *single) {
        t.liftable = liftable;
        t.graspable = graspable;
        out.single_view.Add(t);
        prompt_single.Add(t);
      }
      nlohmann::json row = {{"scenario", s.scenario->name()},
                            {"prompt", prompt.text},
                            {"liftable", liftable},
                            {"not_graspable", prompt.not_graspable},
                            {"point2act_rgbd",
                             {{"object", fused->score.object},
                              {"part", fused->score.part},
                              {"lift", fused->score.lift},
                              {"failure", GraspFailureName(fused->score.failure)},
                              {"touched", Labels(scene, fused->touched)},
                              {"detail", fused->detail},
                              {"runtime_s", fused->runtime_s}}},
                            {"mllm_star", prompt_single.Json()}};
      if (rgb) {
        row["point2act_rgb"] = {{"object", rgb->score.object},
                                {"part", rgb->score.part},
                                {"lift", rgb->score.lift},
                                {"failure", GraspFailureName(rgb->score.failure)},
                                {"touched", Labels(scene, rgb->touched)},
                                {"detail", rgb->detail}};
      }
      out.prompts.push_back(row);
      if (config.verbose) {
        std::string single_failures;
        for (const auto& [name, n] : prompt_single.failures) {
          single_failures += absl::StrFormat(" %s %d", name, n);
        }
        std::printf("  %-15s %-44.44s %s%s %-12s touched %-28.28s %s | MLLM* O%2d P%2d L%2d/%d%s\n",
                    s.scenario->name().c_str(), prompt.text.c_str(), Flags(fused->score).c_str(),
                    !graspable ? "#"
                    : liftable ? " "
                               : "*",
                    std::string(GraspFailureName(fused->score.failure)).c_str(),
                    Labels(scene, fused->touched).c_str(), fused->detail.c_str(),
                    prompt_single.object, prompt_single.part, prompt_single.lift,
                    prompt_single.trials, single_failures.c_str());
        if (rgb) {
          std::printf("  %-15s %-44s %s  %-12s touched %-28.28s %s (RGB)\n", "", "",
                      Flags(rgb->score).c_str(),
                      std::string(GraspFailureName(rgb->score.failure)).c_str(),
                      Labels(scene, rgb->touched).c_str(), rgb->detail.c_str());
        }
      }
    }
  }
  return out;
}

// --method: a GroundingMethod name (GroundingMethod::FromName) with one more switch, the agent's
// refusal, on by default with point2act and off with paper. Sets both in `config` and returns the
// method's label.
absl::StatusOr<std::string> ParseMethod(const std::string& text, Config* config) {
  std::string rest = text;
  std::optional<bool> refusal;
  for (const char sign : {'+', '-'}) {
    const std::string token = std::string(1, sign) + "refusal";
    for (size_t at = rest.find(token); at != std::string::npos; at = rest.find(token)) {
      const size_t end = at + token.size();
      if (end < rest.size() && rest[end] != '+' && rest[end] != '-') break;
      refusal = sign == '+';
      rest.erase(at, token.size());
    }
  }
  absl::StatusOr<server::GroundingMethod> method =
      server::GroundingMethod::FromName(rest, "--method");
  if (!method.ok()) return method.status();
  const bool paper_base = rest.rfind("paper", 0) == 0;
  const bool refuse = refusal.value_or(!paper_base);
  config->method = *method;
  config->min_grasp_relevancy = refuse ? kMinGraspRelevancy : 0;
  std::string label = method->Describe();
  if (refuse == paper_base) label += paper_base ? "+refusal" : "-refusal";
  return label;
}

std::string FailureList(const Tally& t) {
  std::vector<std::string> parts;
  for (const auto& [name, n] : t.failures) parts.push_back(absl::StrFormat("%s %d", name, n));
  return parts.empty() ? "-" : absl::StrJoin(parts, ", ");
}

int RunGraspSuccessOnce(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a-bench grasp [options]",
      "Object, Part and Lift success of the chosen grasp for every scenario prompt (10 views,\n"
      "oracle MLLM), executed by the MuJoCo lift check, for Point2Act RGB-D (the server's\n"
      "session pipeline in-process) and MLLM* (each view's answer unprojected, the nearest\n"
      "grasp candidate). Point2Act RGB (with --rgb-clouds): the RGB field's clouds trained on a\n"
      "GPU machine from the same scans (p2a-bench localization --rgb-export, p2a-nerf-bench),\n"
      "the answer and the grasp stage as an RGB session runs them. Each method also over the\n"
      "graspable prompts: those whose scene file gives no reason why a parallel gripper cannot\n"
      "hold the target (not_graspable: a sheet flat on the table, a floor inside walls).");
  parser.AddOption("preset", "oracle preset: easy, default, hard, or all", "default");
  parser.AddOption("scenario",
                   "only this scenario of the library, or a scenario JSON file (default: all)",
                   std::nullopt);
  parser.AddOption("views", "scan views per scenario", "10");
  parser.AddOption("seed",
                   "seed of the world (oracle, depth and pose noise, table) and grasp search (the "
                   "first of --seeds)",
                   "0");
  AddSeedsOption(&parser);
  AddWorldOptions(&parser);
  parser.AddFlag("verbose", "one line per prompt: its outcome, what the fingers touched, why");
  parser.AddFlag("no-mllm-star", "skip MLLM* (Point2Act RGB-D only: faster, for iterating)");
  parser.AddOption(
      "method",
      "Point2Act RGB-D's answer and grasp ranking: point2act (this server's), paper "
      "(the field's raw argmax; grasps by the raw relevancy of their 30 nearest "
      "points; the best grasp executed, never refused), or either with +switch or "
      "-switch per departure: answer_smoothing, answer_centroid, view_vote, "
      "sparse_fill, smoothed_ranking, closing_region, relevancy_tiers, answer_first, and refusal "
      "(the agent's refusal of a best grasp under 0.05 relevancy that does not hold "
      "the answer)",
      "point2act", "NAME");
  parser.AddOption("mllm-star",
                   "how MLLM* picks its grasp on its view's point: ranked (Point2Act's ranking "
                   "with the point as the answer, refused as the agent refuses) or nearest (the "
                   "candidate nearest to the point)",
                   "ranked", "ranked|nearest");
  parser.AddOption("rgb-clouds",
                   "Point2Act RGB: the folder of RGB field clouds, DIR/PRESET/SCENARIO_N.cloud "
                   "(default: no RGB row)",
                   std::nullopt);
  parser.AddOption("rgb-iterations", "Point2Act RGB: the clouds' training iterations N", "300");
  parser.AddOption("json", "write the results to this JSON file", std::nullopt);
  parser.AddOption("chart", "write a bar chart PNG of Object / Part / Lift", std::nullopt);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<int> views = parser.IntOption("views");
  absl::StatusOr<int> seed = parser.IntOption("seed");
  absl::StatusOr<int> rgb_iterations = parser.IntOption("rgb-iterations");
  for (const absl::Status& st : {views.status(), seed.status(), rgb_iterations.status()}) {
    if (!st.ok()) return FailWith(st);
  }
  if (*views < 1) return FailWith(absl::InvalidArgumentError("--views must be >= 1"));
  std::vector<std::string> presets = sim::OraclePresetNames();
  if (*parser.option("preset") != "all") presets = {*parser.option("preset")};

  absl::StatusOr<BenchWorld> world = WorldFromArgs(parser, static_cast<uint64_t>(*seed));
  if (!world.ok()) return FailWith(world.status());
  absl::StatusOr<std::vector<sim::Scenario>> library =
      world->Scenes(Library::kGrounding, parser.option("scenario"));
  if (!library.ok()) return FailWith(library.status());
  const Clock::time_point start = Clock::now();
  std::vector<PreparedScenario> prepared;
  for (const sim::Scenario& scenario : *library) {
    absl::StatusOr<PreparedScenario> p =
        Prepare(scenario, *views, world->noise, static_cast<uint64_t>(*seed));
    if (!p.ok()) return FailWith(p.status());
    prepared.push_back(*std::move(p));
  }

  Config base;
  base.verbose = parser.flag("verbose");
  base.mllm_star = !parser.flag("no-mllm-star");
  const std::string rule = *parser.option("mllm-star");
  if (rule != "ranked" && rule != "nearest") {
    return FailWith(absl::InvalidArgumentError(
        absl::StrFormat("--mllm-star must be ranked or nearest, got \"%s\"", rule)));
  }
  base.single_view_rule = rule == "nearest" ? SingleViewRule::kNearest : SingleViewRule::kRanked;
  absl::StatusOr<std::string> method = ParseMethod(*parser.option("method"), &base);
  if (!method.ok()) return FailWith(method.status());
  std::printf("method: %s\n", method->c_str());
  base.grasp.seed = static_cast<uint64_t>(*seed);
  base.rgb_clouds_dir = parser.option("rgb-clouds").value_or("");
  base.rgb_iterations = *rgb_iterations;
  const bool rgb = !base.rgb_clouds_dir.empty();
  nlohmann::json doc = {
      {"benchmark", "grasp"},
      {"views", *views},
      {"seed", *seed},
      {"split", SplitOf(*library)},
      {"mllm_star_rule", rule},
      {"method", *method},
      {"machine", MachineDescription()},
      {"point2act_rgb", nullptr},
      {"note",
       "Runtime is the in-process run from the first frame to the grasp with the oracle "
       "answering at once (no MLLM latency); MLLM*'s includes fusing the scan's geometry; "
       "Point2Act RGB's is the answer and the grasp stage on its trained cloud only."}};
  if (rgb) {
    doc["rgb_clouds"] = base.rgb_clouds_dir;
    doc["rgb_iterations"] = base.rgb_iterations;
  }
  std::vector<Series> bars = {{"Point2Act RGB-D (sim)", {}}, {"MLLM* (sim)", {}}};
  if (rgb) bars.insert(bars.begin() + 1, {"Point2Act RGB (sim)", {}});
  for (const std::string& preset : presets) {
    absl::StatusOr<sim::OracleOptions> oracle = world->Oracle(preset);
    if (!oracle.ok()) return FailWith(oracle.status());
    Config config = base;
    config.preset = preset;
    config.oracle = *oracle;
    std::printf("%s", world->Describe(preset).c_str());
    doc["world"][preset] = world->Json(preset);
    std::printf("%-8s %-16s %7s %7s %7s %13s %8s %10s  failures\n", "preset", "method", "object",
                "part", "lift", "lift liftable", "trials", "runtime");
    if (config.verbose)
      std::printf(
          "preset %s (after the flags, #: not graspable by a parallel gripper, the scene file's "
          "reason; *: not liftable by construction)\n",
          preset.c_str());
    absl::StatusOr<PresetResult> result = RunPreset(prepared, config);
    if (!result.ok()) return FailWith(result.status());
    for (auto [key, name, tally] :
         {std::tuple{"point2act_rgbd", "Point2Act RGB-D", &result->point2act},
          std::tuple{"point2act_rgb", "Point2Act RGB", &result->point2act_rgb},
          std::tuple{"mllm_star", "MLLM*", &result->single_view}}) {
      if (tally->trials == 0) continue;
      doc[key][preset] = tally->Json();
      std::printf("%-8s %-16s %6.1f%% %6.1f%% %6.1f%% %12.1f%% %8d %8.3f s  %s\n", preset.c_str(),
                  name, 100 * Tally::Share(tally->object, tally->trials),
                  100 * Tally::Share(tally->part, tally->trials),
                  100 * Tally::Share(tally->lift, tally->trials),
                  100 * Tally::Share(tally->liftable_lift, tally->liftable_trials), tally->trials,
                  tally->MedianRuntime(), FailureList(*tally).c_str());
    }
    if (!rgb) {
      std::printf("%-8s %-16s %s\n", preset.c_str(), "Point2Act RGB",
                  "not measured: give --rgb-clouds");
    }
    // The same over the prompts a parallel gripper can serve (no not_graspable reason).
    for (auto [name, tally] : {std::pair{"RGB-D graspable", &result->point2act},
                               std::pair{"RGB graspable", &result->point2act_rgb},
                               std::pair{"MLLM* graspable", &result->single_view}}) {
      if (tally->trials == 0) continue;
      std::printf("%-8s %-16s %6.1f%% %6.1f%% %6.1f%% %13s %8d\n", preset.c_str(), name,
                  100 * Tally::Share(tally->graspable_object, tally->graspable_trials),
                  100 * Tally::Share(tally->graspable_part, tally->graspable_trials),
                  100 * Tally::Share(tally->graspable_lift, tally->graspable_trials), "",
                  tally->graspable_trials);
    }
    doc["prompts"][preset] = result->prompts;
    if (preset == presets.front()) {
      std::vector<const Tally*> tallies = {&result->point2act, &result->single_view};
      if (rgb) tallies.insert(tallies.begin() + 1, &result->point2act_rgb);
      for (size_t i = 0; i < tallies.size(); ++i) {
        const Tally* t = tallies[i];
        bars[i].values = {Tally::Share(t->object, t->trials), Tally::Share(t->part, t->trials),
                          Tally::Share(t->lift, t->trials)};
      }
    }
  }
  const double seconds = SecondsSince(start);
  doc["seconds"] = seconds;
  doc["peak_rss_mib"] = PeakRssMib();
  std::printf("%.1f s, peak memory %.0f MiB\n", seconds, PeakRssMib());
  if (std::optional<std::string> chart = parser.option("chart")) {
    // The paper's real-robot numbers beside ours, as its figure shows them.
    bars.push_back({"Point2Act RGB-D (paper)", {0.96, 0.92, 0.69}});
    if (rgb) bars.push_back({"Point2Act RGB (paper)", {0.98, 0.93, 0.73}});
    bars.push_back({"MLLM* (paper)", {0.89, 0.68, 0.41}});
    absl::Status st = WriteBarChart(
        *chart,
        absl::StrFormat("Grasp success, %s preset (sim) vs the paper's robot", presets.front()),
        {"Object", "Part", "Lift"}, bars, 1.0, "success rate");
    if (!st.ok()) return FailWith(st);
  }
  if (std::optional<std::string> json = parser.option("json")) {
    if (absl::Status st = WriteText(*json, doc.dump(2) + "\n"); !st.ok()) return FailWith(st);
  }
  return 0;
}

}  // namespace

int RunGraspSuccessBench(const std::vector<std::string>& args) {
  return RunOverSeeds("grasp", args, {{"object"}, {"part"}, {"lift"}, {"lift_liftable"}},
                      RunGraspSuccessOnce);
}

}  // namespace p2a::bench
