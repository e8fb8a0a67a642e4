#include "sim/physics/lift_check.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <set>
#include <tuple>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/util/logging.h"
#include "sim/physics/mjcf_scene.h"

namespace p2a::sim {
namespace {

using Eigen::Vector3d;
using Clock = std::chrono::steady_clock;

// The phases' timing (simulated seconds) and speeds. The approach and lift speeds are a careful
// robot's; the settle lets objects placed by hand come to rest on the table before anything
// moves, so that their rise is measured from where they lie.
constexpr double kSettleS = 0.1;
constexpr double kApproachSpeed = 0.25;  // m/s
constexpr double kDwellS = 0.08;         // after the approach, for the hand to catch up
constexpr double kLiftSpeed = 0.25;      // m/s
constexpr double kSqueezeS = 0.06;       // after the fingers stop, for the grip to settle
// The fingers have stopped when both move slower than this for kStillSteps steps.
constexpr double kStillSpeed = 0.002;  // m/s
constexpr int kStillSteps = 10;
// A hand this far behind its commanded approach was blocked by something.
constexpr double kBlockedM = 0.005;
// At the pre-grasp, an overlap deeper than this is a collision (shallower is rounding).
constexpr double kStartOverlapM = 0.001;
// Objects that overlap deeper than this where the scene puts them are nested (not resting on
// each other, which rounding in scene files leaves at well under a millimetre).
constexpr double kNestedOverlapM = 0.002;
// During the lift, the fingers touching no object for this long means it fell out.
constexpr double kDroppedS = 0.05;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

absl::Status InvalidField(std::string_view field, const std::string& problem) {
  return absl::InvalidArgumentError(absl::StrFormat("%s %s", field, problem));
}

absl::Status ValidateGrasp(const GraspPose& grasp) {
  const Vector3d& t = grasp.X_WG.translation();
  if (!t.allFinite()) {
    return InvalidField("grasp.X_WG.translation",
                        absl::StrFormat("must be finite, got (%g, %g, %g)", t.x(), t.y(), t.z()));
  }
  const Eigen::Matrix3d& r = grasp.X_WG.rotation();
  const double orthogonality = (r.transpose() * r - Eigen::Matrix3d::Identity()).norm();
  if (!r.allFinite() || !(orthogonality < 1e-6) || !(r.determinant() > 0)) {
    return InvalidField("grasp.X_WG.rotation",
                        absl::StrFormat("must be a rotation, got |R^T R - I| = %g, det(R) = %g",
                                        orthogonality, r.determinant()));
  }
  if (!(grasp.width > 0 && grasp.width <= kFrankaMaxOpening)) {
    return InvalidField("grasp.width", absl::StrFormat("must lie in (0, %g] m, got %g",
                                                       kFrankaMaxOpening, grasp.width));
  }
  return absl::OkStatus();
}

absl::Status ValidateOptions(const LiftOptions& options) {
  for (auto [field, value, low, high] :
       {std::tuple{"options.pre_grasp_distance_m", options.pre_grasp_distance_m, 0.0, 1.0},
        std::tuple{"options.lift_height_m", options.lift_height_m, 0.0, 1.0},
        std::tuple{"options.success_rise_m", options.success_rise_m, 0.0, 1.0},
        std::tuple{"options.hold_s", options.hold_s, 0.0, 10.0},
        std::tuple{"options.grasp_force_n", options.grasp_force_n, 0.0, 1000.0},
        std::tuple{"options.timestep_s", options.timestep_s, 0.0, 0.01}}) {
    if (!(value > low && value <= high)) {
      return InvalidField(field, absl::StrFormat("must lie in (%g, %g], got %g", low, high, value));
    }
  }
  return absl::OkStatus();
}

// MuJoCo's default warning handler prints to stdout and appends to MUJOCO_LOG.TXT in the working
// directory; ours goes to the log. (Its error handler stays: MuJoCo's errors do not return.)
void RouteMujocoWarnings() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_warning = [](const char* message) { spdlog::warn("MuJoCo: {}", message); };
  });
}

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Compiles MJCF text through a virtual file: no file touches the disk.
absl::StatusOr<ModelPtr> LoadModel(const std::string& xml) {
  // The XML parser keeps global state ("the last XML model"): one load at a time.
  static std::mutex parser_mutex;
  constexpr char kFileName[] = "lift_check.xml";
  auto vfs = std::make_unique<mjVFS>();  // about 2 MB of file name slots: not for the stack
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), kFileName, static_cast<int>(xml.size())) != 0) {
    return absl::InternalError("cannot make MuJoCo's virtual model file");
  }
  const int index = mj_findFileVFS(vfs.get(), kFileName);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1000] = "";
  mjModel* model;
  {
    std::lock_guard<std::mutex> lock(parser_mutex);
    model = mj_loadXML(kFileName, vfs.get(), error, sizeof(error));
  }
  mj_deleteVFS(vfs.get());
  if (model == nullptr) {
    return absl::InternalError(absl::StrFormat("MuJoCo rejected the lift model: %s", error));
  }
  return ModelPtr(model);
}

// Where the run finds things in the compiled model.
struct ModelIndex {
  std::vector<int> geom_label;   // part label of each geom; 0 for the gripper's
  std::vector<int> geom_finger;  // 0 left, 1 right finger, -1 neither
  std::vector<int> object_body;  // body id of each scene object; -1 for the table
  int finger_qpos[2] = {0, 0};
  int finger_dof[2] = {0, 0};
  int hand_qpos[3] = {0, 0, 0};
  int hand_dof_z = 0;
  int carriage_body = 0;  // the root of the gripper's bodies
  int hand_body = 0;
};

int Id(const mjModel* m, mjtObj type, std::string_view name) {
  return mj_name2id(m, type, std::string(name).c_str());
}

ModelIndex IndexModel(const SceneModel& scene, const mjModel* m) {
  ModelIndex ix;
  ix.geom_label.assign(m->ngeom, 0);
  ix.geom_finger.assign(m->ngeom, -1);
  for (int g = 0; g < m->ngeom; ++g) {
    const char* name = mj_id2name(m, mjOBJ_GEOM, g);
    const std::string_view n = name ? name : "";
    if (n == mjcf::kTableGeom) {
      ix.geom_label[g] = 1;
    } else if (n.starts_with("part_")) {
      const std::string_view label = n.substr(5, n.find('_', 5) - 5);
      absl::SimpleAtoi(absl::string_view(label.data(), label.size()), &ix.geom_label[g]);
    }
  }
  for (int side = 0; side < 2; ++side) {
    const int body = Id(m, mjOBJ_BODY, mjcf::kFingerBodies[side]);
    for (int g = 0; g < m->ngeom; ++g) {
      if (m->geom_bodyid[g] == body) ix.geom_finger[g] = side;
    }
    const int joint = Id(m, mjOBJ_JOINT, mjcf::kFingerJoints[side]);
    ix.finger_qpos[side] = m->jnt_qposadr[joint];
    ix.finger_dof[side] = m->jnt_dofadr[joint];
  }
  ix.carriage_body = Id(m, mjOBJ_BODY, mjcf::kCarriageBody);
  ix.hand_body = Id(m, mjOBJ_BODY, mjcf::kHandBody);
  for (int axis = 0; axis < 3; ++axis) {
    const int joint = Id(m, mjOBJ_JOINT, mjcf::kHandJoints[axis]);
    ix.hand_qpos[axis] = m->jnt_qposadr[joint];
    if (axis == 2) ix.hand_dof_z = m->jnt_dofadr[joint];
  }
  ix.object_body.assign(scene.objects().size(), -1);
  for (size_t oi = 1; oi < scene.objects().size(); ++oi) {
    ix.object_body[oi] = Id(m, mjOBJ_BODY, mjcf::ObjectBodyName(static_cast<int>(oi)));
  }
  return ix;
}

// Pairs of objects (indices, first < second) that overlap by more than kNestedOverlapM where the
// scene places them.
std::vector<std::pair<int, int>> OverlappingObjects(const mjModel* m, mjData* d,
                                                    const ModelIndex& ix) {
  mj_resetData(m, d);
  mj_forward(m, d);
  std::vector<int> object_of_body(m->nbody, -1);
  for (size_t oi = 1; oi < ix.object_body.size(); ++oi) {
    object_of_body[ix.object_body[oi]] = static_cast<int>(oi);
  }
  std::set<std::pair<int, int>> pairs;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    const int a = object_of_body[m->geom_bodyid[c.geom1]];
    const int b = object_of_body[m->geom_bodyid[c.geom2]];
    if (a > 0 && b > 0 && c.dist < -kNestedOverlapM) pairs.insert(std::minmax(a, b));
  }
  return {pairs.begin(), pairs.end()};
}

// The grasp run on a compiled model: the robot agent's motion, step by step.
class LiftRun {
 public:
  LiftRun(const SceneModel& scene, const GraspPose& grasp, const LiftOptions& options,
          const ModelIndex& index, const mjModel* m, mjData* d)
      : scene_(scene), grasp_(grasp), options_(options), ix_(index), m_(m), d_(d) {}

  LiftOutcome Run() {
    const double opening = grasp_.width;
    for (int side = 0; side < 2; ++side) {
      d_->qpos[ix_.finger_qpos[side]] = 0.5 * opening;
      d_->ctrl[3 + side] = 0.5 * opening;
    }
    // The arm carries the gripper's weight: the hand's servos need not.
    d_->qfrc_applied[ix_.hand_dof_z] =
        m_->body_subtreemass[ix_.carriage_body] * -m_->opt.gravity[2];
    mj_forward(m_, d_);
    if (std::string what = StartOverlap(); !what.empty()) {
      return Finish(LiftFailure::kCollision, "at the pre-grasp the gripper overlaps " + what);
    }
    Hold(kSettleS);
    std::vector<double> start_z(ix_.object_body.size(), 0);
    for (size_t oi = 1; oi < ix_.object_body.size(); ++oi) {
      start_z[oi] = d_->xipos[3 * ix_.object_body[oi] + 2];
    }

    // Approach along G's x from the pre-grasp to the grasp.
    const Vector3d approach_W = grasp_.X_WG.rotation().col(0);
    const Vector3d grasp_offset = options_.pre_grasp_distance_m * approach_W;
    recording_ = &approach_touched_;
    MoveHand(Vector3d::Zero(), grasp_offset, kApproachSpeed);
    Hold(kDwellS);
    const double behind = (HandOffset() - grasp_offset).norm();
    if (behind > kBlockedM) {
      return Finish(LiftFailure::kCollision,
                    absl::StrFormat("the gripper was blocked %.1f mm short of the grasp by %s",
                                    1e3 * behind, LabelList(approach_touched_)));
    }

    // Close at full force (the servos' targets lie beyond closed, so they saturate) until both
    // fingers stop.
    recording_ = &touched_;
    for (int side = 0; side < 2; ++side) d_->ctrl[3 + side] = -mjcf::kFingerTravel;
    const int max_close_steps = StepsFor(opening / 2 / mjcf::kFingerCloseSpeed + 0.2);
    const int min_close_steps = 2 * kStillSteps;
    for (int step = 0, still = 0;
         step < max_close_steps && (step < min_close_steps || still < kStillSteps); ++step) {
      Step();
      const bool moving = std::abs(d_->qvel[ix_.finger_dof[0]]) > kStillSpeed ||
                          std::abs(d_->qvel[ix_.finger_dof[1]]) > kStillSpeed;
      still = moving ? 0 : still + 1;
    }
    // What each pad holds once the fingers have stopped: the union over the grip's settling, so
    // that a contact flickering on one step still counts.
    for (int i = StepsFor(kSqueezeS); i > 0; --i) {
      Step();
      const std::array<std::set<int>, 2> now = FingerLabels();
      for (int side = 0; side < 2; ++side) closed_[side].insert(now[side].begin(), now[side].end());
    }
    if (FingerObjects().empty()) {
      return Finish(LiftFailure::kNoContact,
                    touched_.empty()
                        ? "the fingers closed on nothing"
                        : "the fingers closed on " + LabelList(touched_) + " and no object");
    }

    // Lift straight up, then hold; stop early once nothing is between the fingers.
    const Vector3d lifted = grasp_offset + Vector3d(0, 0, options_.lift_height_m);
    const int lift_steps = StepsFor(options_.lift_height_m / kLiftSpeed);
    const int hold_steps = StepsFor(options_.hold_s);
    int empty_steps = 0;
    for (int step = 0; step < lift_steps + hold_steps; ++step) {
      const double s = std::min(1.0, static_cast<double>(step + 1) / lift_steps);
      SetHandTarget(grasp_offset + s * (lifted - grasp_offset));
      Step();
      empty_steps = FingerObjects().empty() ? empty_steps + 1 : 0;
      if (empty_steps * options_.timestep_s >= kDroppedS) break;
    }

    // The grasped object: the one the fingers touched that rose most.
    std::set<int> touched_objects;
    for (int label : touched_) {
      const int oi = scene_.PartOfLabel(label).object_index;
      if (oi > 0) touched_objects.insert(oi);
    }
    for (int oi : touched_objects) {
      const double rise = d_->xipos[3 * ix_.object_body[oi] + 2] - start_z[oi];
      if (outcome_.object_index < 0 || rise > outcome_.rise_m) {
        outcome_.object_index = oi;
        outcome_.rise_m = rise;
      }
    }
    if (outcome_.object_index < 0) {
      return Finish(LiftFailure::kNoContact, "the fingers touched no object");
    }
    outcome_.object_name = scene_.objects()[outcome_.object_index].name;
    const std::set<int> held = FingerObjects(/*both_fingers=*/true);
    const bool between = held.contains(outcome_.object_index);
    if (outcome_.rise_m > options_.success_rise_m && between) {
      outcome_.success = true;
      return Finish(
          LiftFailure::kNone,
          absl::StrFormat("lifted %s by %.1f cm", outcome_.object_name, 100 * outcome_.rise_m));
    }
    return Finish(
        LiftFailure::kSlipped,
        absl::StrFormat("%s rose %.1f cm (needs more than %.1f cm) and is %s the "
                        "fingers",
                        outcome_.object_name, 100 * outcome_.rise_m, 100 * options_.success_rise_m,
                        between ? "still between" : "no longer between"));
  }

 private:
  int StepsFor(double seconds) const {
    return std::max(1, static_cast<int>(std::ceil(seconds / options_.timestep_s)));
  }

  Vector3d HandOffset() const {
    return Vector3d(d_->qpos[ix_.hand_qpos[0]], d_->qpos[ix_.hand_qpos[1]],
                    d_->qpos[ix_.hand_qpos[2]]);
  }

  void SetHandTarget(const Vector3d& offset_W) {
    for (int axis = 0; axis < 3; ++axis) d_->ctrl[axis] = offset_W[axis];
  }

  void Step() {
    mj_step(m_, d_);
    simulated_steps_++;
    if (recording_ == nullptr) return;
    // On the approach anything of the gripper counts; after it, what the fingers touch.
    const bool fingers_only = recording_ == &touched_;
    for (int i = 0; i < d_->ncon; ++i) {
      const mjContact& c = d_->contact[i];
      for (auto [mine, other] : {std::pair{c.geom1, c.geom2}, std::pair{c.geom2, c.geom1}}) {
        const bool counts = fingers_only ? ix_.geom_finger[mine] >= 0 : IsGripper(mine);
        if (counts && ix_.geom_label[other] > 0) recording_->insert(ix_.geom_label[other]);
      }
    }
  }

  void Hold(double seconds) {
    for (int i = StepsFor(seconds); i > 0; --i) Step();
  }

  void MoveHand(const Vector3d& from, const Vector3d& to, double speed) {
    const int steps = StepsFor((to - from).norm() / speed);
    for (int step = 1; step <= steps; ++step) {
      SetHandTarget(from + (static_cast<double>(step) / steps) * (to - from));
      Step();
    }
  }

  bool IsGripper(int geom) const {
    return m_->body_rootid[m_->geom_bodyid[geom]] == ix_.carriage_body;
  }

  // Part labels (the table's and the background's left out) in contact with each finger now.
  std::array<std::set<int>, 2> FingerLabels() const {
    std::array<std::set<int>, 2> labels;
    for (int i = 0; i < d_->ncon; ++i) {
      const mjContact& c = d_->contact[i];
      for (auto [mine, other] : {std::pair{c.geom1, c.geom2}, std::pair{c.geom2, c.geom1}}) {
        if (ix_.geom_finger[mine] < 0 || ix_.geom_label[other] <= 1) continue;
        labels[ix_.geom_finger[mine]].insert(ix_.geom_label[other]);
      }
    }
    return labels;
  }

  // Objects (indices) in contact with a finger now, or with both fingers.
  std::set<int> FingerObjects(bool both_fingers = false) const {
    const std::array<std::set<int>, 2> labels = FingerLabels();
    std::set<int> touching[2];
    for (int side = 0; side < 2; ++side) {
      for (int label : labels[side]) touching[side].insert(scene_.PartOfLabel(label).object_index);
    }
    if (!both_fingers) {
      touching[0].insert(touching[1].begin(), touching[1].end());
      return touching[0];
    }
    std::set<int> both;
    for (int oi : touching[0]) {
      if (touching[1].contains(oi)) both.insert(oi);
    }
    return both;
  }

  // What the gripper overlaps deeper than kStartOverlapM, as part names; "" when nothing.
  std::string StartOverlap() const {
    std::set<int> labels;
    for (int i = 0; i < d_->ncon; ++i) {
      const mjContact& c = d_->contact[i];
      if (c.dist > -kStartOverlapM) continue;
      if (IsGripper(c.geom1)) labels.insert(ix_.geom_label[c.geom2]);
      if (IsGripper(c.geom2)) labels.insert(ix_.geom_label[c.geom1]);
    }
    return labels.empty() ? "" : LabelList(labels);
  }

  std::string LabelList(const std::set<int>& labels) const {
    if (labels.empty()) return "nothing";
    std::vector<std::string> names;
    for (int label : labels) names.push_back(scene_.LabelName(label));
    return absl::StrJoin(names, ", ");
  }

  LiftOutcome Finish(LiftFailure failure, std::string detail) {
    outcome_.approach_touched_labels.assign(approach_touched_.begin(), approach_touched_.end());
    outcome_.touched_labels.assign(touched_.begin(), touched_.end());
    for (int side = 0; side < 2; ++side) {
      outcome_.closed_finger_labels[side].assign(closed_[side].begin(), closed_[side].end());
    }
    outcome_.failure = failure;
    outcome_.detail = std::move(detail);
    outcome_.simulated_s = simulated_steps_ * options_.timestep_s;
    return outcome_;
  }

  const SceneModel& scene_;
  const GraspPose& grasp_;
  const LiftOptions& options_;
  const ModelIndex& ix_;
  const mjModel* m_;
  mjData* d_;
  // Part labels the gripper touched on the approach, and the fingers after it; recording_
  // points at the set of the phase under way (none while settling).
  std::set<int> approach_touched_;
  std::set<int> touched_;
  std::array<std::set<int>, 2> closed_;  // per finger, once closed
  std::set<int>* recording_ = nullptr;
  int simulated_steps_ = 0;
  LiftOutcome outcome_;
};

}  // namespace

double FingertipsBeyondTcp() {
  return mjcf::kFlangeToFingerBase + mjcf::kFingerLength - mjcf::kFlangeToTcp;
}

RigidTransform HandPoseForGrasp(const RigidTransform& X_WG, double depth_m) {
  return RigidTransform(X_WG.rotation(), X_WG.translation() + (depth_m - FingertipsBeyondTcp()) *
                                                                  X_WG.rotation().col(0));
}

std::string_view LiftFailureName(LiftFailure failure) {
  switch (failure) {
    case LiftFailure::kNone:
      return "none";
    case LiftFailure::kCollision:
      return "collision";
    case LiftFailure::kNoContact:
      return "no_contact";
    case LiftFailure::kSlipped:
      return "slipped";
  }
  return "unknown";
}

struct LiftChecker::Mujoco {
  ModelPtr model;
  DataPtr data;
  ModelIndex index;
};

LiftChecker::LiftChecker(SceneModel scene, LiftOptions options, std::unique_ptr<Mujoco> mujoco,
                         double compile_s)
    : scene_(std::move(scene)),
      options_(options),
      mujoco_(std::move(mujoco)),
      compile_s_(compile_s) {}
LiftChecker::LiftChecker(LiftChecker&&) noexcept = default;
LiftChecker& LiftChecker::operator=(LiftChecker&&) noexcept = default;
LiftChecker::~LiftChecker() = default;

absl::StatusOr<LiftChecker> LiftChecker::Create(const SceneModel& scene,
                                                const LiftOptions& options) {
  if (absl::Status s = ValidateOptions(options); !s.ok()) return s;
  RouteMujocoWarnings();
  const Clock::time_point start = Clock::now();
  absl::StatusOr<ModelPtr> model = LoadModel(mjcf::BuildLiftMjcf(scene, options));
  if (!model.ok()) return model.status();
  auto mujoco = std::make_unique<Mujoco>();
  mujoco->model = *std::move(model);
  mujoco->data = DataPtr(mj_makeData(mujoco->model.get()));
  mujoco->index = IndexModel(scene, mujoco->model.get());
  // Scene files may nest objects that are solid here (a marker standing in a mug, which is a
  // solid cylinder): MuJoCo would shoot them apart. Objects that overlap where they lie do not
  // collide with each other, at the cost of a second compilation.
  const std::vector<std::pair<int, int>> overlapping =
      OverlappingObjects(mujoco->model.get(), mujoco->data.get(), mujoco->index);
  if (!overlapping.empty()) {
    model = LoadModel(mjcf::BuildLiftMjcf(scene, options, overlapping));
    if (!model.ok()) return model.status();
    mujoco->data = DataPtr(mj_makeData(model->get()));
    mujoco->index = IndexModel(scene, model->get());
    mujoco->model = *std::move(model);
  }
  return LiftChecker(scene, options, std::move(mujoco), Seconds(start));
}

absl::StatusOr<LiftOutcome> LiftChecker::Check(const GraspPose& grasp) {
  if (absl::Status s = ValidateGrasp(grasp); !s.ok()) return s;
  mjModel* m = mujoco_->model.get();
  mjData* d = mujoco_->data.get();
  const Clock::time_point setup_start = Clock::now();
  // The hand at the pre-grasp on the carriage; the constants that depend on the model's pose
  // (inverse inertias at qpos0, which scale the constraints) recomputed as a compilation would.
  const RigidTransform X_WG_pregrasp =
      RigidTransform::FromTranslation(-options_.pre_grasp_distance_m *
                                      grasp.X_WG.rotation().col(0)) *
      grasp.X_WG;
  const int hand = mujoco_->index.hand_body;
  const Eigen::Quaterniond q = X_WG_pregrasp.quaternion();
  for (int i = 0; i < 3; ++i) m->body_pos[3 * hand + i] = X_WG_pregrasp.translation()[i];
  const double quat[4] = {q.w(), q.x(), q.y(), q.z()};
  std::copy(quat, quat + 4, m->body_quat + 4 * hand);
  mj_setConst(m, d);
  mj_resetData(m, d);
  const double setup_s = Seconds(setup_start);

  const Clock::time_point simulate_start = Clock::now();
  LiftOutcome outcome = LiftRun(scene_, grasp, options_, mujoco_->index, m, d).Run();
  outcome.setup_s = setup_s;
  outcome.simulate_s = Seconds(simulate_start);
  for (int w :
       {mjWARN_BADQACC, mjWARN_BADQVEL, mjWARN_BADQPOS, mjWARN_CONTACTFULL, mjWARN_CNSTRFULL}) {
    if (d->warning[w].number > 0) {
      if (options_.timestep_s / 2 >= kMinTimestepS) {
        if (!finer_) {
          LiftOptions finer = options_;
          finer.timestep_s /= 2;
          absl::StatusOr<LiftChecker> checker = Create(scene_, finer);
          if (!checker.ok()) return checker.status();
          finer_ = std::make_unique<LiftChecker>(*std::move(checker));
        }
        absl::StatusOr<LiftOutcome> again = finer_->Check(grasp);
        if (again.ok()) {
          again->detail +=
              absl::StrFormat(" (simulated at a %g ms step: unstable at %g ms)",
                              1e3 * options_.timestep_s / 2, 1e3 * options_.timestep_s);
        }
        return again;
      }
      return absl::InternalError(
          absl::StrFormat("MuJoCo warned (warning %d, %d times) while lifting in scene \"%s\": "
                          "the outcome is not trustworthy",
                          w, d->warning[w].number, scene_.name()));
    }
  }
  return outcome;
}

absl::StatusOr<LiftOutcome> CheckLift(const SceneModel& scene, const GraspPose& grasp,
                                      const LiftOptions& options) {
  if (absl::Status s = ValidateGrasp(grasp); !s.ok()) return s;
  absl::StatusOr<LiftChecker> checker = LiftChecker::Create(scene, options);
  if (!checker.ok()) return checker.status();
  return checker->Check(grasp);
}

}  // namespace p2a::sim
