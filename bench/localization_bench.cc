// Localization benchmark (the paper's): for every scenario prompt, 10 scan views are fused into the
// RGB-D relevancy field (and, with --rgb, the RGB field trained on their colour) and 10 held-out
// views judge its most relevant point: projection accuracy (the point projects onto the target's
// occlusion-free mask) and distance error (to the target's surface). MLLM*, the single-view
// baseline, is scored the same way for each scan view in turn.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "bench/bench_util.h"
#include "bench/benchmarks.h"
#include "bench/chart.h"
#include "bench/seeds.h"
#include "bench/sim_scan.h"
#include "bench/world_options.h"
#include "common/pointing/relevancy_mask.h"
#include "server/field/nerf/rgb_field.h"
#include "server/field/single_view.h"
#include "server/field/tsdf/rgbd_field.h"
#include "server/pipeline/session_settings.h"
#include "server/session/offline_grounding.h"
#include "server/testing/loopback_stack.h"
#include "sim/ground_truth.h"
#include "sim/oracle.h"
#include "sim/scenario.h"

namespace p2a::bench {
namespace {

namespace v1 = point2act::v1;

// A scenario rendered once: scan frames with (noisy) depth, ground truth of scan and held-out
// views.
struct PreparedScenario {
  const sim::Scenario* scenario = nullptr;
  std::vector<PosedFrame> scan;        // poses as the robot reports them
  std::vector<CameraPose> true_poses;  // of the scan views
  std::vector<sim::ViewGroundTruth> scan_truth;
  std::vector<sim::ViewGroundTruth> eval_truth;
};

struct Config {
  bool verbose = false;
  sim::OracleOptions oracle;
  double sigma_at_640 = kReferenceMaskSigmaPx;
  AnswerOptions answer;
  int downsample = 1;
  RgbdFieldOptions field;
  std::string preset;
  // Point2Act RGB, once per entry of rgb_iterations (each trained from scratch on its schedule):
  // trained here on field.device, or written as packs to rgb_export_dir for p2a-nerf-bench, or
  // read back from its clouds in rgb_clouds_dir.
  std::vector<int> rgb_iterations;
  int rgb_rays = 4096;
  float rgb_sparse_fill = RgbField::kAnswerSparseFill;
  std::string rgb_export_dir, rgb_clouds_dir;
};

std::string RgbMethod(int iterations) { return absl::StrFormat("point2act_rgb_%d", iterations); }

// Per-prompt scores, collected per method and category.
struct Scores {
  std::vector<double> accuracy;  // one per trial: share of judging views hit
  std::vector<double> distance;  // one per trial that produced a point
  int trials_without_point = 0;
  // Trials under 50% accuracy by what most of their views' answers were (FailureKind).
  std::map<std::string, int> failures;

  double MeanAccuracy() const {
    double sum = 0;
    for (double a : accuracy) sum += a;
    return accuracy.empty() ? 0 : sum / accuracy.size();
  }
  double MedianDistance() const {
    if (distance.empty()) return NAN;
    std::vector<double> d = distance;
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return d[d.size() / 2];
  }
  void Add(const Scores& o) {
    accuracy.insert(accuracy.end(), o.accuracy.begin(), o.accuracy.end());
    distance.insert(distance.end(), o.distance.begin(), o.distance.end());
    trials_without_point += o.trials_without_point;
    for (const auto& [kind, n] : o.failures) failures[kind] += n;
  }
};

using MethodScores = std::map<std::string, std::map<std::string, Scores>>;  // method, category

absl::StatusOr<PreparedScenario> Prepare(const sim::Scenario& scenario, int views,
                                         const sim::ScanNoiseOptions& noise, uint64_t seed) {
  PreparedScenario prepared;
  prepared.scenario = &scenario;
  absl::StatusOr<sim::SimulatedScan> scan = RenderScan(scenario, views, noise, seed);
  if (!scan.ok()) return scan.status();
  prepared.scan = std::move(scan->frames);
  prepared.true_poses = std::move(scan->true_poses);
  absl::StatusOr<std::vector<CameraPose>> eval =
      PlanEvaluationViews(ScanOptionsFor(scenario, views));
  if (!eval.ok()) return eval.status();
  const PinholeCamera& camera = prepared.scan.front().camera;
  // The scan views' truth at the poses the camera truly had; fusion uses the reported ones.
  std::vector<CameraPose> truth_poses = prepared.true_poses;
  truth_poses.insert(truth_poses.end(), eval->begin(), eval->end());
  for (size_t i = 0; i < truth_poses.size(); ++i) {
    absl::StatusOr<sim::ViewGroundTruth> truth =
        sim::ViewGroundTruth::Compute(scenario.scene, camera, truth_poses[i]);
    if (!truth.ok()) return truth.status();
    (i < prepared.scan.size() ? prepared.scan_truth : prepared.eval_truth)
        .push_back(std::move(*truth));
  }
  return prepared;
}

// Why a fused answer failed, from its views' answers: the answer kind most views gave when it was
// not "target" in at least half of them (the MLLM misled the field), else "fusion" (most views
// were right and the field still missed).
std::string FailureKind(const std::vector<sim::OracleAnswer>& answers) {
  std::map<sim::OracleAnswer::Kind, int> count;
  for (const sim::OracleAnswer& a : answers) ++count[a.kind];
  if (2 * count[sim::OracleAnswer::Kind::kTarget] >= static_cast<int>(answers.size())) {
    return "fusion";
  }
  count.erase(sim::OracleAnswer::Kind::kTarget);
  auto most = std::max_element(count.begin(), count.end(),
                               [](const auto& a, const auto& b) { return a.second < b.second; });
  return std::string(sim::AnswerKindName(most->first));
}

// Projection accuracy of p_W over the held-out views that could show a target, and its distance.
void Judge(const PreparedScenario& s, const sim::Prompt& prompt, const Eigen::Vector3d& p_W,
           Scores* scores) {
  const sim::SceneModel& scene = s.scenario->scene;
  int judging = 0, hits = 0;
  for (const sim::ViewGroundTruth& view : s.eval_truth) {
    bool could_show = false;
    for (int label : prompt.target_labels) could_show |= view.unoccluded_pixels(label) > 0;
    if (!could_show) continue;
    ++judging;
    const std::optional<Eigen::Vector2d> pixel =
        view.camera().Project(view.pose().WorldToCamera(p_W));
    if (!pixel) continue;
    for (int label : prompt.target_labels) {
      if (sim::PixelOnPart(scene, label, view.camera(), view.pose(), *pixel)) {
        ++hits;
        break;
      }
    }
  }
  scores->accuracy.push_back(judging > 0 ? static_cast<double>(hits) / judging : 0.0);
  double distance = INFINITY;
  for (int label : prompt.target_labels) {
    distance = std::min(distance, sim::DistanceToPart(scene, label, p_W));
  }
  scores->distance.push_back(distance);
}

// The part nearest to p_W, for diagnosis.
std::string NearestPart(const sim::SceneModel& scene, const Eigen::Vector3d& p_W) {
  int best = 0;
  double best_d = INFINITY;
  for (int label = 1; label < scene.num_labels(); ++label) {
    const double d = sim::DistanceToPart(scene, label, p_W);
    if (d < best_d) {
      best_d = d;
      best = label;
    }
  }
  return absl::StrFormat("%s (%.1f mm)", scene.LabelName(best), best_d * 1e3);
}

// Mean fused relevancy of the cloud points on each part (within 3 mm), the target's and the
// highest other one: tells a field that misplaced relevancy from an answer that misread it.
std::string PartRelevancy(const sim::SceneModel& scene, const sim::Prompt& prompt,
                          const PointCloud& cloud, const std::vector<float>& relevancy) {
  std::vector<double> sum(scene.num_labels(), 0);
  std::vector<int> count(scene.num_labels(), 0);
  for (size_t i = 0; i < cloud.size(); ++i) {
    for (int label = 1; label < scene.num_labels(); ++label) {
      if (sim::DistanceToPart(scene, label, cloud.points[i].cast<double>()) < 0.003) {
        sum[label] += relevancy[i];
        ++count[label];
        break;
      }
    }
  }
  double target = 0, other = 0;
  int other_label = 0;
  for (int label = 1; label < scene.num_labels(); ++label) {
    if (count[label] == 0) continue;
    const double mean = sum[label] / count[label];
    const bool is_target = std::find(prompt.target_labels.begin(), prompt.target_labels.end(),
                                     label) != prompt.target_labels.end();
    if (is_target) {
      target = std::max(target, mean);
    } else if (mean > other) {
      other = mean;
      other_label = label;
    }
  }
  return absl::StrFormat("target rel %.2f, other %.2f (%s)", target, other,
                         scene.LabelName(other_label));
}

// A field's answer to a prompt as the benchmark prints it.
struct AnswerSummary {
  Eigen::Vector3f best_W;
  float relevancy = 0;
  size_t modes = 0;
};

void PrintPromptDetail(const PreparedScenario& s, const sim::Prompt& prompt,
                       const std::vector<sim::OracleAnswer>& answers, const AnswerSummary& answer,
                       const PointCloud& cloud, const std::vector<float>& relevancy,
                       const Scores& scores) {
  std::string kinds;
  for (const sim::OracleAnswer& a : answers) kinds += sim::AnswerKindName(a.kind)[0];
  std::printf(
      "  %-12s %-45.45s acc %3.0f%%  views %s  best at (%.3f %.3f %.3f) on %s, rel %.2f, %zu "
      "modes; %s\n",
      s.scenario->name().c_str(), prompt.text.c_str(), 100 * scores.accuracy.back(), kinds.c_str(),
      answer.best_W.x(), answer.best_W.y(), answer.best_W.z(),
      NearestPart(s.scenario->scene, answer.best_W.cast<double>()).c_str(), answer.relevancy,
      answer.modes, PartRelevancy(s.scenario->scene, prompt, cloud, relevancy).c_str());
}

PosedFrame Downsampled(const PosedFrame& frame, int ratio) {
  if (ratio == 1) return frame;
  PosedFrame out = frame;
  const cv::Size size(frame.color.cols / ratio, frame.color.rows / ratio);
  cv::resize(frame.color, out.color, size, 0, 0, cv::INTER_AREA);
  cv::resize(frame.depth, out.depth, size, 0, 0, cv::INTER_NEAREST);
  out.camera = *frame.camera.Rescaled(size.width, size.height);
  return out;
}

// The RGB field's answer for each prompt, judged under `method`. The scan's depth stays unused:
// the views' occlusion test reads the depth of the field's own cloud, as an RGB session does.
void JudgeRgbField(const PreparedScenario& s, const Config& config, const PointCloud& cloud,
                   const std::vector<std::vector<sim::OracleAnswer>>& answers,
                   const std::string& method, MethodScores* scores) {
  const std::vector<sim::Prompt>& prompts = s.scenario->prompts;
  std::vector<cv::Mat> depth;
  for (size_t v = 0; v < s.scan.size(); ++v) {
    depth.push_back(RgbField::RenderedDepth(cloud, static_cast<int>(v), s.scan[v].camera,
                                            s.scan[v].pose, nerf::SurfaceOptions{}.stride));
  }
  for (size_t p = 0; p < prompts.size(); ++p) {
    std::vector<ViewAnswer> views;
    for (size_t v = 0; v < s.scan.size(); ++v) {
      views.push_back({s.scan[v].camera, s.scan[v].pose, depth[v], answers[p][v].points});
    }
    const std::string channel = RelevancyChannelName(static_cast<int>(p));
    AnswerOptions options = config.answer;
    options.sparse_fill = config.rgb_sparse_fill;
    absl::StatusOr<FieldAnswer> answer = FindAnswer(cloud, channel, options, views);
    Scores& fused = (*scores)[method][std::string(sim::CategoryName(prompts[p].category))];
    if (!answer.ok() || answer->best_relevancy <= 0) {
      fused.accuracy.push_back(0);
      ++fused.trials_without_point;
    } else {
      Judge(s, prompts[p], answer->best_W.cast<double>(), &fused);
    }
    if (fused.accuracy.back() < 0.5) ++fused.failures[FailureKind(answers[p])];
    if (config.verbose && answer.ok()) {
      std::printf("%s ", method.c_str());
      PrintPromptDetail(s, prompts[p], answers[p],
                        {answer->best_W, answer->best_relevancy, answer->modes.size()}, cloud,
                        cloud.channels.at(channel), fused);
    }
  }
}

// The scan's colour views and every prompt's masks, as p2a-nerf-bench trains them.
nerf::ViewPack RgbPack(const PreparedScenario& s, const std::vector<std::vector<float>>& masks) {
  const Eigen::AlignedBox3d ws = s.scenario->scene.workspace_W();
  nerf::ViewPack pack;
  pack.box = RgbField::FieldBox(ws, RgbFieldOptions{});
  pack.crop = RgbField::CloudCrop(ws);
  const size_t prompts = s.scenario->prompts.size();
  for (size_t v = 0; v < s.scan.size(); ++v) {
    nerf::PackedView view = PackColourView(s.scan[v].color, s.scan[v].camera, s.scan[v].pose);
    for (size_t p = 0; p < prompts; ++p) {
      const std::vector<uint8_t> q = QuantizeMask(masks[v * prompts + p]);
      view.masks.insert(view.masks.end(), q.begin(), q.end());
    }
    pack.train.push_back(std::move(view));
  }
  return pack;
}

// Point2Act RGB's cloud after `iterations`: trained here, or read from p2a-nerf-bench's output.
absl::StatusOr<PointCloud> RgbCloud(const PreparedScenario& s, const Config& config,
                                    const std::vector<std::vector<float>>& masks, int iterations) {
  const int prompts = static_cast<int>(s.scenario->prompts.size());
  if (!config.rgb_clouds_dir.empty()) {
    const std::string path = absl::StrFormat("%s/%s/%s_%d.cloud", config.rgb_clouds_dir,
                                             config.preset, s.scenario->name(), iterations);
    nerf::SurfaceCloud surface;
    if (std::string error = nerf::ReadSurfaceCloud(path, &surface); !error.empty()) {
      return absl::NotFoundError("--rgb-clouds: " + error);
    }
    return RgbField::ToPointCloud(surface, prompts, true);
  }
  RgbFieldOptions options;
  options.schedule = nerf::Schedule::OfTotal(iterations, config.rgb_rays);
  options.device = config.field.device;
  absl::StatusOr<std::unique_ptr<RgbField>> field =
      RgbField::Create(s.scenario->scene.workspace_W(), prompts, options);
  if (!field.ok()) return field.status();
  for (size_t v = 0; v < s.scan.size(); ++v) {
    absl::StatusOr<int> index = (*field)->AddFrame(s.scan[v]);
    if (!index.ok()) return index.status();
    for (int p = 0; p < prompts; ++p) {
      absl::Status st = (*field)->AddMask(*index, p, masks[v * prompts + p]);
      if (!st.ok()) return st;
    }
  }
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<PointCloud> cloud = (*field)->ExtractCloud();
  if (isatty(STDERR_FILENO)) {
    std::fprintf(stderr, "%s: RGB field, %d iterations in %.1f s\n", s.scenario->name().c_str(),
                 iterations,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return cloud;
}

// Point2Act RGB-D as a robot's session gets it: the scan's frames and the oracle's answers through
// the server's pipeline (GroundOffline), each prompt's answer judged.
absl::Status JudgeSession(const PreparedScenario& s, const Config& config,
                          const std::vector<std::vector<sim::OracleAnswer>>& answers,
                          MethodScores* scores) {
  const std::vector<sim::Prompt>& prompts = s.scenario->prompts;
  server::OfflineSession session;
  for (const PosedFrame& frame : s.scan) {
    session.frames.push_back(Downsampled(frame, config.downsample));
  }
  std::vector<std::string> texts;
  for (const sim::Prompt& prompt : prompts) texts.push_back(prompt.text);
  v1::SessionConfig session_config =
      server::testing::SimConfig(*s.scenario, texts, session.frames.front().camera);
  session_config.mutable_options()->set_mask_sigma_px(config.sigma_at_640);
  session_config.mutable_options()->set_voxel_size_m(config.field.voxel_size_m);
  session.limits.device = config.field.device;
  absl::StatusOr<server::SessionSettings> settings =
      server::SettingsFromConfig(session_config, session.limits);
  if (!settings.ok()) return settings.status();
  session.settings = *std::move(settings);
  server::RecordedAnswers recorded(prompts.size());
  for (size_t p = 0; p < prompts.size(); ++p) {
    for (const sim::OracleAnswer& answer : answers[p]) recorded[p].push_back(answer.points);
  }
  session.answers = &recorded;
  absl::StatusOr<server::OfflineGrounding> grounded = server::GroundOffline(session);
  if (!grounded.ok()) return grounded.status();
  for (size_t p = 0; p < prompts.size(); ++p) {
    const v1::PromptResult& result = grounded->result.prompts(static_cast<int>(p));
    Scores& fused =
        (*scores)["point2act_rgbd"][std::string(sim::CategoryName(prompts[p].category))];
    if (result.modes_size() == 0) {
      fused.accuracy.push_back(0);
      ++fused.trials_without_point;
    } else {
      const v1::Vec3& q = result.modes(0).p_w();
      Judge(s, prompts[p], Eigen::Vector3d(q.x(), q.y(), q.z()), &fused);
    }
    if (fused.accuracy.back() < 0.5) ++fused.failures[FailureKind(answers[p])];
    if (config.verbose && result.modes_size() > 0) {
      const v1::RelevantPoint& best = result.modes(0);
      const std::string channel = RelevancyChannelName(static_cast<int>(p));
      std::printf("point2act_rgbd ");
      PrintPromptDetail(
          s, prompts[p], answers[p],
          {Eigen::Vector3f(best.p_w().x(), best.p_w().y(), best.p_w().z()),
           static_cast<float>(best.relevancy()), static_cast<size_t>(result.modes_size())},
          *grounded->cloud, grounded->cloud->channels.at(channel), fused);
    }
  }
  return absl::OkStatus();
}

// Runs both methods on one scenario under one configuration.
absl::Status Evaluate(const PreparedScenario& s, const Config& config, MethodScores* scores) {
  const std::vector<sim::Prompt>& prompts = s.scenario->prompts;
  const sim::Oracle oracle(s.scenario->scene, config.oracle);
  std::vector<std::vector<sim::OracleAnswer>> answers(prompts.size());
  std::vector<std::vector<float>> full_masks;  // view-major: the RGB field's, at full resolution
  for (size_t v = 0; v < s.scan.size(); ++v) {
    const PinholeCamera& full = s.scan[v].camera;
    for (size_t p = 0; p < prompts.size(); ++p) {
      answers[p].push_back(oracle.Answer(prompts[p], s.scan_truth[v]));
      if (!config.rgb_iterations.empty()) {
        full_masks.push_back(RelevancyMask(answers[p].back().points, full.width(), full.height(),
                                           MaskSigmaPx(full.width(), config.sigma_at_640)));
      }
    }
  }
  if (absl::Status st = JudgeSession(s, config, answers, scores); !st.ok()) return st;
  for (size_t p = 0; p < prompts.size(); ++p) {
    Scores& single = (*scores)["mllm_star"][std::string(sim::CategoryName(prompts[p].category))];
    for (size_t v = 0; v < s.scan.size(); ++v) {
      const std::optional<Eigen::Vector3d> point = UnprojectSingleView(
          {s.scan[v].camera, s.scan[v].pose, s.scan[v].depth, answers[p][v].points});
      if (!point) {
        single.accuracy.push_back(0);
        ++single.trials_without_point;
      } else {
        Judge(s, prompts[p], *point, &single);
      }
    }
  }
  if (!config.rgb_export_dir.empty()) {
    const std::string dir = config.rgb_export_dir + "/" + config.preset;
    std::error_code error;
    std::filesystem::create_directories(dir, error);
    const std::string path = dir + "/" + s.scenario->name() + ".pack";
    if (std::string e = nerf::WriteViewPack(RgbPack(s, full_masks), path); !e.empty()) {
      return absl::InternalError("--rgb-export: " + e);
    }
    return absl::OkStatus();
  }
  for (const int iterations : config.rgb_iterations) {
    absl::StatusOr<PointCloud> rgb = RgbCloud(s, config, full_masks, iterations);
    if (!rgb.ok()) return rgb.status();
    JudgeRgbField(s, config, *rgb, answers, RgbMethod(iterations), scores);
  }
  return absl::OkStatus();
}

absl::StatusOr<MethodScores> EvaluateAll(const std::vector<PreparedScenario>& prepared,
                                         const Config& config) {
  MethodScores scores;
  for (const PreparedScenario& s : prepared) {
    if (absl::Status st = Evaluate(s, config, &scores); !st.ok()) return st;
  }
  for (auto& [method, categories] : scores) {
    Scores all;
    for (const auto& [category, c] : categories) all.Add(c);
    categories["overall"] = all;
  }
  return scores;
}

nlohmann::json ScoresJson(const Scores& s) {
  return {{"projection_accuracy", s.MeanAccuracy()},
          {"median_distance_error_m", s.MedianDistance()},
          {"trials", s.accuracy.size()},
          {"trials_without_point", s.trials_without_point},
          {"failures", s.failures}};
}

std::string FailureList(const Scores& s) {
  std::string out;
  for (const auto& [kind, n] : s.failures) out += absl::StrFormat(" %s %d", kind, n);
  return out.empty() ? "" : " failures:" + out;
}

void AddLocalizationOptions(ArgParser* parser) {
  parser->AddOption("preset", "oracle preset: easy, default, hard, or all", "all");
  parser->AddOption("scenario",
                    "only this scenario of the library, or a scenario JSON file (default: all)",
                    std::nullopt);
  parser->AddOption("views", "scan views per scenario", "10");
  parser->AddOption("voxel", "field voxel size in metres", "0.002");
  parser->AddOption(
      "seed", "seed of the world: oracle, depth and pose noise, table (the first of --seeds)", "0");
  AddSeedsOption(parser);
  AddWorldOptions(parser);
  parser->AddOption("sigma", "relevancy mask sigma in pixels at 640x360", "4");
  parser->AddOption("smoothing", "answer smoothing radius in metres", "0.02");
  parser->AddOption("device", "field backend (fusion and RGB training): cpu or cuda", "cpu");
  parser->AddFlag("rgb", "also score Point2Act RGB (minutes per scenario on a CPU)");
  parser->AddOption("rgb-iterations",
                    "RGB field: iterations (2/3 geometry, then joint), or a comma-separated list, "
                    "each trained from scratch",
                    "300");
  parser->AddOption("rgb-rays", "RGB field: rays per batch", "4096");
  parser->AddOption("rgb-sparse-fill",
                    "RGB answer: balls sparser than this share of the cloud's median are filled "
                    "with zero relevancy (0: the plain mean)",
                    absl::StrFormat("%g", RgbField::kAnswerSparseFill));
  parser->AddOption("rgb-export",
                    "write DIR/<preset>/<scenario>.pack (colour scan and masks) for p2a-nerf-bench "
                    "instead of training the RGB field",
                    std::nullopt);
  parser->AddOption("rgb-clouds",
                    "score the RGB field from DIR/<preset>/<scenario>_<iterations>.cloud "
                    "(p2a-nerf-bench --clouds) instead of training it",
                    std::nullopt);
  parser->AddOption("rgb-chart", "with --rgb: write accuracy over RGB iterations as a PNG",
                    std::nullopt);
  parser->AddFlag("sweep",
                  "also sweep the mask sigma and the image downsample ratio (default preset)");
  parser->AddFlag("verbose", "print each prompt's oracle answers and where its answer landed");
  parser->AddOption("json", "write the results to this JSON file", std::nullopt);
  parser->AddOption("chart", "write a bar chart PNG of projection accuracy", std::nullopt);
  parser->AddOption("sweep-chart", "with --sweep: write the sweep's PNG here",
                    "localization_sweep.png");
}

// The options read before any scenario is rendered.
struct BenchOptions {
  int views = 0;
  int seed = 0;
  double voxel = 0;
  ComputeDevice device = ComputeDevice::kCpu;
  int rgb_rays = 0;
  std::vector<int> rgb_iterations;  // empty: Point2Act RGB is neither scored nor exported
  std::optional<std::string> rgb_export, rgb_clouds;
  std::vector<std::string> presets;
};

absl::StatusOr<BenchOptions> ParseBenchOptions(const ArgParser& parser) {
  absl::StatusOr<int> views = parser.IntOption("views");
  absl::StatusOr<int> seed = parser.IntOption("seed");
  absl::StatusOr<double> voxel = parser.DoubleOption("voxel");
  absl::StatusOr<ComputeDevice> device = ParseComputeDevice(*parser.option("device"));
  absl::StatusOr<int> rgb_rays = parser.IntOption("rgb-rays");
  for (const absl::Status& st :
       {views.status(), seed.status(), voxel.status(), device.status(), rgb_rays.status()}) {
    if (!st.ok()) return st;
  }
  BenchOptions options;
  options.views = *views;
  options.seed = *seed;
  options.voxel = *voxel;
  options.device = *device;
  options.rgb_rays = *rgb_rays;
  options.rgb_export = parser.option("rgb-export");
  options.rgb_clouds = parser.option("rgb-clouds");
  if (parser.flag("rgb") || options.rgb_export || options.rgb_clouds) {
    for (absl::string_view item : absl::StrSplit(*parser.option("rgb-iterations"), ',')) {
      int n = 0;
      if (!absl::SimpleAtoi(item, &n) || n < 1 || n > 20000) {
        return absl::InvalidArgumentError(absl::StrFormat(
            "--rgb-iterations: '%s' is not a count in [1, 20000]", std::string(item)));
      }
      options.rgb_iterations.push_back(n);
    }
    if (*rgb_rays < 1) {
      return absl::InvalidArgumentError(
          absl::StrFormat("--rgb-rays must be >= 1, got %d", *rgb_rays));
    }
    if (options.rgb_export && options.rgb_clouds) {
      return absl::InvalidArgumentError(
          "--rgb-export and --rgb-clouds are the two ends of one run: give one of them");
    }
  }
  if (*views < 1) return absl::InvalidArgumentError("--views must be >= 1");
  options.presets = sim::OraclePresetNames();
  if (*parser.option("preset") != "all") options.presets = {*parser.option("preset")};
  return options;
}

// The built-in library's split, or the one scenario asked for, in `world`.
absl::StatusOr<std::vector<sim::Scenario>> LoadLibrary(const ArgParser& parser,
                                                       const BenchWorld& world) {
  return world.Scenes(Library::kGrounding, parser.option("scenario"));
}

// Each scenario rendered once for every preset; the count goes to a terminal only.
absl::StatusOr<std::vector<PreparedScenario>> PrepareAll(const std::vector<sim::Scenario>& library,
                                                         const BenchOptions& options,
                                                         const BenchWorld& world) {
  std::vector<PreparedScenario> prepared;
  for (const sim::Scenario& scenario : library) {
    absl::StatusOr<PreparedScenario> p =
        Prepare(scenario, options.views, world.noise, static_cast<uint64_t>(options.seed));
    if (!p.ok()) return p.status();
    prepared.push_back(std::move(*p));
    if (isatty(STDERR_FILENO)) {
      std::fprintf(stderr, "\rrendered %zu/%zu scenarios", prepared.size(), library.size());
    }
  }
  if (isatty(STDERR_FILENO)) std::fprintf(stderr, "\n");
  return prepared;
}

// The configuration every preset starts from.
absl::StatusOr<Config> BaseConfig(const ArgParser& parser, const BenchOptions& options) {
  Config base;
  base.field.voxel_size_m = options.voxel;
  base.field.device = options.device;
  base.rgb_iterations = options.rgb_iterations;
  base.rgb_rays = options.rgb_rays;
  base.rgb_export_dir = options.rgb_export.value_or("");
  base.rgb_clouds_dir = options.rgb_clouds.value_or("");
  base.verbose = parser.flag("verbose");
  absl::StatusOr<double> sigma = parser.DoubleOption("sigma");
  absl::StatusOr<double> smoothing = parser.DoubleOption("smoothing");
  if (!sigma.ok()) return sigma.status();
  if (!smoothing.ok()) return smoothing.status();
  absl::StatusOr<double> sparse_fill = parser.DoubleOption("rgb-sparse-fill");
  if (!sparse_fill.ok()) return sparse_fill.status();
  if (!(*sparse_fill >= 0 && *sparse_fill <= 10)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--rgb-sparse-fill must be in [0, 10], got %g", *sparse_fill));
  }
  base.rgb_sparse_fill = static_cast<float>(*sparse_fill);
  base.sigma_at_640 = *sigma;
  base.answer.smoothing_radius_m = static_cast<float>(*smoothing);
  return base;
}

// What the run writes at the end: the JSON document and the charts' series.
struct Results {
  nlohmann::json doc;
  std::vector<Series> bars;       // per method, one value per preset
  std::vector<Series> rgb_curve;  // per preset, one value per RGB iteration count
};

// One preset's table rows, and its scores in the JSON document.
void ReportScores(const std::string& preset, const MethodScores& scores, nlohmann::json* doc) {
  for (const auto& [method, categories] : scores) {
    for (const auto& [category, s] : categories) {
      (*doc)[method][preset][category == "overall" ? "overall" : category] = ScoresJson(s);
      std::printf("%-8s %-17s %-14s %9.1f%% %10.1f mm %8zu%s\n", preset.c_str(), method.c_str(),
                  category.c_str(), 100 * s.MeanAccuracy(), 1e3 * s.MedianDistance(),
                  s.accuracy.size(), FailureList(s).c_str());
    }
    // The headline numbers sit at the top of each method and preset.
    (*doc)[method][preset]["projection_accuracy"] = categories.at("overall").MeanAccuracy();
    (*doc)[method][preset]["median_distance_error_m"] = categories.at("overall").MedianDistance();
  }
}

// Every method on every scenario under one oracle preset.
absl::Status RunPreset(const std::string& preset, const BenchWorld& world,
                       const std::vector<PreparedScenario>& prepared, const Config& base,
                       bool score_rgb, Results* results) {
  absl::StatusOr<sim::OracleOptions> oracle = world.Oracle(preset);
  if (!oracle.ok()) return oracle.status();
  Config config = base;
  config.oracle = *oracle;
  config.preset = preset;
  std::printf("%s", world.Describe(preset).c_str());
  results->doc["world"][preset] = world.Json(preset);
  std::printf("%-8s %-17s %-14s %10s %12s %8s\n", "preset", "method", "category", "proj. acc.",
              "median dist", "trials");
  absl::StatusOr<MethodScores> scores = EvaluateAll(prepared, config);
  if (!scores.ok()) return scores.status();
  ReportScores(preset, *scores, &results->doc);
  results->bars[0].values.push_back(scores->at("point2act_rgbd").at("overall").MeanAccuracy());
  results->bars[1].values.push_back(scores->at("mllm_star").at("overall").MeanAccuracy());
  if (score_rgb) {
    Series curve{preset, {}};
    for (const int n : config.rgb_iterations) {
      const Scores& rgb = scores->at(RgbMethod(n)).at("overall");
      curve.values.push_back(rgb.MeanAccuracy());
      results->doc["rgb_curve"][preset].push_back(
          {{"iterations", n},
           {"projection_accuracy", rgb.MeanAccuracy()},
           {"median_distance_error_m", rgb.MedianDistance()}});
    }
    results->bars[2].values.push_back(curve.values.back());
    results->rgb_curve.push_back(std::move(curve));
  }
  return absl::OkStatus();
}

// --sweep: the RGB-D field's accuracy over the mask sigma and the image downsample ratio.
absl::Status RunSweep(const BenchWorld& world, const std::vector<PreparedScenario>& prepared,
                      const Config& base, const std::string& path, nlohmann::json* doc) {
  absl::StatusOr<sim::OracleOptions> oracle = world.Oracle("default");
  if (!oracle.ok()) return oracle.status();
  const std::vector<double> sigmas = {1, 2, 4, 8, 16}, ratios = {1, 2, 4, 8};
  Series by_sigma{"accuracy vs sigma (px at 640)", {}}, by_ratio{"accuracy vs downsample", {}};
  // The sweep is the RGB-D field's: the RGB field is neither trained nor exported again.
  Config sweep = base;
  sweep.preset = "default";
  sweep.rgb_iterations.clear();
  sweep.rgb_export_dir.clear();
  for (double sigma : sigmas) {
    Config config = sweep;
    config.oracle = *oracle;
    config.sigma_at_640 = sigma;
    absl::StatusOr<MethodScores> s = EvaluateAll(prepared, config);
    if (!s.ok()) return s.status();
    by_sigma.values.push_back(s->at("point2act_rgbd").at("overall").MeanAccuracy());
    (*doc)["sweep"]["sigma"].push_back(
        {{"sigma_px_at_640", sigma}, {"projection_accuracy", by_sigma.values.back()}});
    std::printf("sweep sigma %4.0f px: %.1f%%\n", sigma, 100 * by_sigma.values.back());
  }
  for (double ratio : ratios) {
    Config config = sweep;
    config.oracle = *oracle;
    config.downsample = static_cast<int>(ratio);
    absl::StatusOr<MethodScores> s = EvaluateAll(prepared, config);
    if (!s.ok()) return s.status();
    by_ratio.values.push_back(s->at("point2act_rgbd").at("overall").MeanAccuracy());
    (*doc)["sweep"]["downsample"].push_back(
        {{"ratio", ratio}, {"projection_accuracy", by_ratio.values.back()}});
    std::printf("sweep downsample 1/%.0f: %.1f%%\n", ratio, 100 * by_ratio.values.back());
  }
  absl::Status st = WriteLineChart(path, "Point2Act RGB-D projection accuracy: mask sigma", sigmas,
                                   "sigma (px at 640x360)", {by_sigma}, 1.0, "accuracy");
  if (st.ok()) {
    const std::string ratio_path = path.substr(0, path.rfind('.')) + "_downsample.png";
    st = WriteLineChart(ratio_path, "Point2Act RGB-D projection accuracy: image downsample", ratios,
                        "downsample ratio", {by_ratio}, 1.0, "accuracy");
  }
  return st;
}

// The end of a run: its time and memory, then the --chart and --json files.
absl::Status FinishRun(const ArgParser& parser, const std::vector<std::string>& presets,
                       std::chrono::steady_clock::time_point start, Results* results) {
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  results->doc["seconds"] = seconds;
  results->doc["peak_rss_mib"] = PeakRssMib();
  std::printf("%.1f s, peak memory %.0f MiB\n", seconds, PeakRssMib());
  if (std::optional<std::string> chart = parser.option("chart")) {
    absl::Status st = WriteBarChart(*chart, "Projection accuracy by oracle preset", presets,
                                    results->bars, 1.0, "projection accuracy");
    if (!st.ok()) return st;
  }
  if (std::optional<std::string> json = parser.option("json")) {
    return WriteText(*json, results->doc.dump(2) + "\n");
  }
  return absl::OkStatus();
}

int RunLocalizationOnce(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a-bench localization [options]",
      "Projection accuracy and distance error of the most relevant 3D point, for Point2Act\n"
      "RGB-D (10 views fused), Point2Act RGB (with --rgb: the RGB field trained on their\n"
      "colour) and the single-view baseline MLLM* (each scan view in turn), per prompt\n"
      "category, over the built-in scenario library, with the oracle MLLM. Where the GPU is on\n"
      "another machine, --rgb-export writes the RGB field's inputs for p2a-nerf-bench there and\n"
      "--rgb-clouds scores the clouds it wrote.");
  AddLocalizationOptions(&parser);
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  absl::StatusOr<BenchOptions> options = ParseBenchOptions(parser);
  if (!options.ok()) return FailWith(options.status());

  absl::StatusOr<BenchWorld> world = WorldFromArgs(parser, static_cast<uint64_t>(options->seed));
  if (!world.ok()) return FailWith(world.status());
  absl::StatusOr<std::vector<sim::Scenario>> library = LoadLibrary(parser, *world);
  if (!library.ok()) return FailWith(library.status());
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<std::vector<PreparedScenario>> prepared = PrepareAll(*library, *options, *world);
  if (!prepared.ok()) return FailWith(prepared.status());
  absl::StatusOr<Config> base = BaseConfig(parser, *options);
  if (!base.ok()) return FailWith(base.status());

  Results results;
  results.doc = {{"benchmark", "localization"},
                 {"views", options->views},
                 {"voxel_m", options->voxel},
                 {"scenarios", library->size()},
                 {"machine", MachineDescription()}};
  results.bars = {{"Point2Act RGB-D", {}}, {"MLLM*", {}}};
  const bool score_rgb = !options->rgb_iterations.empty() && !options->rgb_export;
  if (score_rgb) results.bars.push_back({"Point2Act RGB", {}});
  for (const std::string& preset : options->presets) {
    absl::Status st = RunPreset(preset, *world, *prepared, *base, score_rgb, &results);
    if (!st.ok()) return FailWith(st);
  }
  if (options->rgb_export) {
    std::printf("wrote the RGB field's packs under %s/<preset>/ for p2a-nerf-bench\n",
                options->rgb_export->c_str());
  }
  if (std::optional<std::string> path = parser.option("rgb-chart"); path && score_rgb) {
    const std::vector<double> xs(options->rgb_iterations.begin(), options->rgb_iterations.end());
    absl::Status st = WriteLineChart(*path, "Point2Act RGB projection accuracy: iterations", xs,
                                     "training iterations", results.rgb_curve, 1.0, "accuracy");
    if (!st.ok()) return FailWith(st);
  }
  if (parser.flag("sweep")) {
    absl::Status st =
        RunSweep(*world, *prepared, *base, *parser.option("sweep-chart"), &results.doc);
    if (!st.ok()) return FailWith(st);
  }
  if (absl::Status st = FinishRun(parser, options->presets, start, &results); !st.ok()) {
    return FailWith(st);
  }
  return 0;
}

}  // namespace

int RunLocalizationBench(const std::vector<std::string>& args) {
  return RunOverSeeds("localization", args,
                      {{"projection_accuracy"}, {"median_distance_error_m", false}},
                      RunLocalizationOnce);
}

}  // namespace p2a::bench
