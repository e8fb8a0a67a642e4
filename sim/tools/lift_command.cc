#include "sim/tools/lift_command.h"

#include <google/protobuf/util/json_util.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/util/arg_parser.h"
#include "point2act/v1/types.pb.h"
#include "proto/api_convert.h"
#include "sim/physics/lift_check.h"
#include "sim/scenario.h"

namespace p2a::sim {
namespace {

// "x y z qw qx qy qz width": X_WG's translation and quaternion, and the opening.
absl::StatusOr<GraspPose> GraspFromText(const std::string& text) {
  std::vector<double> values;
  for (absl::string_view word : absl::StrSplit(text, ' ', absl::SkipWhitespace())) {
    double v;
    if (!absl::SimpleAtod(word, &v)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("--grasp: \"%s\" is not a number (in \"%s\")", std::string(word), text));
    }
    values.push_back(v);
  }
  if (values.size() != 8) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--grasp must hold 8 numbers \"x y z qw qx qy qz width\", got %d in \"%s\"",
                        static_cast<int>(values.size()), text));
  }
  point2act::v1::RigidTransform pose;
  pose.mutable_translation()->set_x(values[0]);
  pose.mutable_translation()->set_y(values[1]);
  pose.mutable_translation()->set_z(values[2]);
  pose.mutable_rotation()->set_w(values[3]);
  pose.mutable_rotation()->set_x(values[4]);
  pose.mutable_rotation()->set_y(values[5]);
  pose.mutable_rotation()->set_z(values[6]);
  absl::StatusOr<RigidTransform> X_WG = RigidTransformFromProto(pose, "--grasp X_WG");
  if (!X_WG.ok()) return X_WG.status();
  return GraspPose{*X_WG, values[7]};
}

// A point2act.v1.Grasp in JSON (its X_WG, depth_m and width_m), given inline or as a file name.
absl::StatusOr<GraspPose> GraspFromJson(const std::string& text_or_path) {
  std::string json = text_or_path;
  if (json.find('{') == std::string::npos) {
    std::ifstream in(text_or_path);
    if (!in) {
      return absl::NotFoundError(
          absl::StrFormat("--grasp-json: cannot read file \"%s\"", text_or_path));
    }
    std::stringstream buffer;
    buffer << in.rdbuf();
    json = buffer.str();
  }
  point2act::v1::Grasp grasp;
  if (const auto s = google::protobuf::util::JsonStringToMessage(json, &grasp); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("--grasp-json is not a point2act.v1.Grasp: %s", s.ToString()));
  }
  absl::StatusOr<RigidTransform> X_WG = RigidTransformFromProto(grasp.x_wg(), "--grasp-json X_WG");
  if (!X_WG.ok()) return X_WG.status();
  // A server's grasp says how far its fingertips reach (depth_m): the hand goes where the robot
  // puts it. Without depth_m, X_WG is the hand's TCP itself, as with --grasp.
  if (grasp.depth_m() > 0)
    return GraspPose{HandPoseForGrasp(*X_WG, grasp.depth_m()), grasp.width_m()};
  return GraspPose{*X_WG, grasp.width_m()};
}

std::string Labels(const SceneModel& scene, const std::vector<int>& labels) {
  if (labels.empty()) return "-";
  std::vector<std::string> names;
  for (int label : labels) names.push_back(scene.LabelName(label));
  return absl::StrJoin(names, ", ");
}

}  // namespace

int Lift(const std::vector<std::string>& args) {
  ArgParser parser(
      "p2a-sim lift --scenario NAME (--grasp \"x y z qw qx qy qz width\" | --grasp-json G)",
      "Executes one grasp in MuJoCo as the robot agent would: a Franka-like hand 10 cm back\n"
      "along the approach, approach, close with force, lift. Prints whether the object rose more\n"
      "than 10 cm between the fingers, which parts the fingers touched, and the failure kind.\n"
      "The grasp is X_WG in the graspnet convention (x approach, y closing, z finger height,\n"
      "origin at the pads' centre = the Franka TCP) and the opening before closing.");
  parser.AddOption("scenario", "built-in scenario name (see p2a-sim list) or scenario JSON file",
                   std::nullopt);
  parser.AddOption("grasp", "\"x y z qw qx qy qz width\": X_WG and the opening in metres",
                   std::nullopt);
  parser.AddOption("grasp-json",
                   "a point2act.v1.Grasp as JSON text or a JSON file (X_WG, width_m; depth_m "
                   "places the fingertips)",
                   std::nullopt);
  parser.AddOption("force", "grasp force per finger, newtons", "70");
  parser.AddOption("lift", "how far the hand lifts, metres", "0.12");
  int code;
  if (!parser.ParseOrExit(args, &code)) return code;
  const std::optional<std::string> name = parser.option("scenario");
  if (!name) return FailWith(absl::InvalidArgumentError("--scenario is required"));
  const std::optional<std::string> text = parser.option("grasp");
  const std::optional<std::string> json = parser.option("grasp-json");
  if (text.has_value() == json.has_value()) {
    return FailWith(absl::InvalidArgumentError("give exactly one of --grasp and --grasp-json"));
  }
  absl::StatusOr<GraspPose> grasp = text ? GraspFromText(*text) : GraspFromJson(*json);
  if (!grasp.ok()) return FailWith(grasp.status());
  LiftOptions options;
  absl::StatusOr<double> force = parser.DoubleOption("force");
  if (!force.ok()) return FailWith(force.status());
  options.grasp_force_n = *force;
  absl::StatusOr<double> lift = parser.DoubleOption("lift");
  if (!lift.ok()) return FailWith(lift.status());
  options.lift_height_m = *lift;
  absl::StatusOr<Scenario> scenario = LoadScenario(*name);
  if (!scenario.ok()) return FailWith(scenario.status());

  absl::StatusOr<LiftChecker> checker = LiftChecker::Create(scenario->scene, options);
  if (!checker.ok()) return FailWith(checker.status());
  absl::StatusOr<LiftOutcome> outcome = checker->Check(*grasp);
  if (!outcome.ok()) return FailWith(outcome.status());
  const SceneModel& scene = scenario->scene;
  std::printf("%s: %s\n", outcome->success ? "success" : "failure", outcome->detail.c_str());
  std::printf("failure kind:     %s\n", std::string(LiftFailureName(outcome->failure)).c_str());
  std::printf("object:           %s (rose %.1f cm)\n",
              outcome->object_index < 0 ? "-" : outcome->object_name.c_str(),
              100 * outcome->rise_m);
  std::printf("fingers touched:  %s\n", Labels(scene, outcome->touched_labels).c_str());
  for (int side = 0; side < 2; ++side) {
    std::printf("pad %d held:       %s\n", side,
                Labels(scene, outcome->closed_finger_labels[side]).c_str());
  }
  std::printf("approach touched: %s\n", Labels(scene, outcome->approach_touched_labels).c_str());
  std::printf(
      "time:             compile %.0f ms, set up %.1f ms, simulate %.0f ms (%.2f s "
      "simulated)\n",
      1e3 * checker->compile_s(), 1e3 * outcome->setup_s, 1e3 * outcome->simulate_s,
      outcome->simulated_s);
  return 0;
}

}  // namespace p2a::sim
