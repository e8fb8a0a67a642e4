// The simulated robot of p2a-agent, compiled in only with -DP2A_SIM_BACKENDS=ON.
#include "robot_agent/sim_backends.h"

#include <algorithm>
#include <cstdio>

#include "absl/strings/str_format.h"
#include "common/geometry/scan_planner.h"
#include "proto/api_convert.h"
#include "robot_agent/arm/sim_arm.h"
#include "robot_agent/camera/sim_camera.h"
#include "sim/pose_noise.h"
#include "sim/random.h"
#include "sim/scenario.h"
#include "sim/world.h"
#if defined(P2A_WITH_PHYSICS)
#include "sim/physics/lift_check.h"
#endif

namespace p2a::agent {
namespace {

struct SimOptions {
  sim::Scenario scenario;
  sim::PoseNoiseOptions pose_noise;
  double time_scale = 1;
  sim::DepthNoiseOptions depth_noise;
};

class SimRobot final : public SimBackends {
 public:
  explicit SimRobot(SimOptions options) : options_(std::move(options)) {}

  std::string scene_name() const override { return options_.scenario.name(); }

  point2act::v1::Workspace workspace() const override {
    const Eigen::AlignedBox3d& ws = options_.scenario.scene.workspace_W();
    point2act::v1::Workspace workspace;
    workspace.mutable_min()->set_x(ws.min().x());
    workspace.mutable_min()->set_y(ws.min().y());
    workspace.mutable_min()->set_z(ws.min().z());
    workspace.mutable_max()->set_x(ws.max().x());
    workspace.mutable_max()->set_y(ws.max().y());
    workspace.mutable_max()->set_z(ws.max().z());
    return workspace;
  }

  absl::StatusOr<std::unique_ptr<Arm>> MakeArm() override {
    SimArmOptions options;
    options.time_scale = options_.time_scale;
    options.pose_noise = options_.pose_noise;
    auto arm = std::make_unique<SimArm>(options);
    arm_ = arm.get();
    return arm;
  }

  absl::StatusOr<std::unique_ptr<Camera>> MakeCamera(Arm* arm, const RigidTransform& X_FC,
                                                     int width) override {
    absl::StatusOr<PinholeCamera> intrinsics = D435iColorCamera(width, width * 9 / 16);
    if (!intrinsics.ok()) return intrinsics.status();
    const sim::SceneModel* scene = &options_.scenario.scene;
    camera_made_ = true;
    if (arm == arm_) {
      return std::make_unique<SimCamera>(
          scene, *intrinsics, TrueCameraPose(arm_, X_FC * sim::HandEyeError(options_.pose_noise)),
          options_.depth_noise);
    }
    return std::make_unique<SimCamera>(
        scene, *intrinsics,
        [arm, X_FC]() -> absl::StatusOr<CameraPose> {
          absl::StatusOr<RigidTransform> X_WF = arm->FlangePose();
          if (!X_WF.ok()) return X_WF.status();
          return CameraPose::FromWorldFromCamera(*X_WF * X_FC);
        },
        options_.depth_noise);
  }

  void CheckGraspsByPhysics(RobotAgent* agent) override {
#if defined(P2A_WITH_PHYSICS)
    if (arm_ == nullptr || !camera_made_) return;
    // The lift check poses the hand from where the arm actually closed: X_WF * X_FG, X_FG the
    // checked hand's pose in the flange frame from the grasp itself.
    arm_->SetGraspObserver([this](const RigidTransform& X_WF,
                                  double width) -> absl::StatusOr<bool> {
      absl::StatusOr<sim::LiftOutcome> outcome =
          sim::CheckLift(options_.scenario.scene, {X_WF * X_FG_, std::min(width + 0.01, 0.08)});
      if (!outcome.ok()) return outcome.status();
      std::printf("physics lift check: %s (%s), rise %.3f m\n",
                  outcome->success ? "lifted" : "failed", outcome->detail.c_str(), outcome->rise_m);
      return outcome->success;
    });
    agent->SetExecuteObserver([this](const point2act::v1::Grasp& grasp) {
      absl::StatusOr<RigidTransform> X_WF = RigidTransformFromProto(grasp.x_wf(), "grasp.X_WF");
      absl::StatusOr<RigidTransform> X_WG = RigidTransformFromProto(grasp.x_wg(), "grasp.X_WG");
      // The checked hand's TCP where the grasp puts it, the fingertips grasp.depth_m beyond
      // X_WG's origin.
      if (X_WF.ok() && X_WG.ok()) {
        X_FG_ = X_WF->inverse() * sim::HandPoseForGrasp(*X_WG, grasp.depth_m());
      }
    });
#endif
  }

 private:
  const SimOptions options_;
  SimArm* arm_ = nullptr;  // the arm MakeArm made, where it was called
  bool camera_made_ = false;
  RigidTransform X_FG_;  // the last executed grasp's hand in the flange frame
};

absl::StatusOr<SimOptions> ParseSimOptions(const ArgParser& parser) {
  SimOptions options;
  absl::StatusOr<sim::Scenario> scenario = sim::LoadBuiltinScenario(*parser.option("scenario"));
  if (!scenario.ok()) return scenario.status();
  if (parser.option("sim-table-seed")) {
    absl::StatusOr<int> table_seed = parser.IntOption("sim-table-seed");
    if (!table_seed.ok()) return table_seed.status();
    sim::SupportRandomization support;
    support.enabled = true;
    support.seed = static_cast<uint64_t>(*table_seed);
    scenario = sim::RandomizeSupport(*scenario, support);
    if (!scenario.ok()) return scenario.status();
  }
  options.scenario = *std::move(scenario);

  absl::StatusOr<int> seed = parser.IntOption("sim-seed");
  if (!seed.ok()) return seed.status();
  options.pose_noise.enabled = !parser.flag("no-sim-pose-noise");
  options.pose_noise.seed = static_cast<uint64_t>(*seed);

  absl::StatusOr<double> time_scale = parser.DoubleOption("time-scale");
  if (!time_scale.ok()) return time_scale.status();
  options.time_scale = *time_scale;

  const std::string model = *parser.option("sim-depth-model");
  if (model != "d435" && model != "basic") {
    return absl::InvalidArgumentError(
        absl::StrFormat("--sim-depth-model: '%s' is not one of d435, basic", model));
  }
  options.depth_noise = model == "d435" ? sim::DepthNoiseOptions::D435() : sim::DepthNoiseOptions();
  options.depth_noise.enabled = !parser.flag("clean-depth");
  // A draw apart from the poses'.
  options.depth_noise.seed = sim::HashCombine(options.pose_noise.seed, 0x5e4500ULL);
  return options;
}

}  // namespace

void AddSimOptions(ArgParser* parser) {
  parser->AddOption("scenario", "simulated scene (p2a-sim list shows them)", "office_supplies");
  parser->AddOption("time-scale", "sim arm: real seconds per simulated second", "1");
  parser->AddFlag("clean-depth", "simulated camera without RealSense-like depth noise");
  parser->AddOption("sim-depth-model",
                    "sim camera: depth error model, d435 (z^2 stereo error, a correlated error, "
                    "flying pixels at edges, holes on dark and shiny parts) or basic (z^2 stereo "
                    "error and dropout only)",
                    "d435", "MODEL");
  parser->AddFlag("no-sim-pose-noise",
                  "sim arm: report exact poses; without it the simulated robot has a lab's "
                  "errors, a hand-eye calibration 2 mm / 0.3 deg off and joint-reading jitter of "
                  "0.5 mm / 0.1 deg per reading");
  parser->AddOption("sim-seed", "sim: seed of the simulated hand-eye error, jitter and depth noise",
                    "0", "N");
  parser->AddOption("sim-table-seed",
                    "sim: the scene's table (with everything on it) at a random height (+-5 cm) "
                    "and tilt (up to 2 deg), seeded N; give p2a-proxy the same "
                    "--oracle-table-seed (default: the table as in the scene file)",
                    std::nullopt, "N");
}

absl::StatusOr<std::unique_ptr<SimBackends>> MakeSimBackends(const ArgParser& parser) {
  absl::StatusOr<SimOptions> options = ParseSimOptions(parser);
  if (!options.ok()) return options.status();
  return std::make_unique<SimRobot>(*std::move(options));
}

}  // namespace p2a::agent
