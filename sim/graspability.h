// Whether a part can be held by a parallel-jaw gripper, judged from the scene's true geometry:
// the part's sections between two fingers over sampled approach and closing directions, and the
// hand's volumes (fingers, closing sweep, palm, the approach from the pre-grasp) against every
// other primitive and the table. What the library's not_graspable reasons are checked against.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "common/geometry/grasp_execution.h"
#include "common/geometry/rigid_transform.h"
#include "sim/primitives.h"
#include "sim/scene_model.h"

namespace p2a::sim {

// A Franka-like hand, the lift check's (sim/physics/mjcf_scene.h); metres.
struct GripperGeometry {
  double max_opening = 0.08;
  double finger_length = 0.054;     // along the approach, fingertip to finger base
  double finger_width = 0.02;       // across both the approach and the closing direction
  double finger_thickness = 0.014;  // along the closing direction, pad and link
  double palm_length = 0.0584;      // along the approach, finger base to flange
  double palm_span = 0.204;         // along the closing direction
  double palm_depth = 0.063;        // across both
  double approach_distance =
      kPreGraspDistanceM;  // the pre-grasp lies this far back along the approach
  // The hand opens this much wider than the section on each side (at most max_opening), as a
  // grasp's width_m sets it, so that fingers need not clear 8 cm around a thin part.
  double pre_open_margin = 0.01;
  double width_clearance = 0.001;    // least gap each side between the section and open fingers
  double collision_margin = 0.0005;  // the hand and another solid nearer than this touch
  double table_clearance = 0.001;    // the hand stays this far above the table
  double flat_height = 0.005;        // a part whose top is no higher above the table lies flat
  // A pad meets the part squarely: the surface normal at each outermost contact lies within this
  // angle of the closing direction and within the friction cone. A pad tilted further meets an
  // edge (a rim, the side of a disc off its centre), which a squeeze pushes out of the grasp.
  double max_contact_angle_deg = 10;
  double default_friction = 0.6;  // for the friction cone of a part whose friction is 0
  // The pads overlap the part by at least this much along the approach: a 2 mm band of a part
  // between other solids is no hold.
  double min_contact_depth = 0.003;
};

enum class GraspVerdict {
  kGraspable,
  kFlat,     // its top at most flat_height above the table: nothing to pinch
  kTooWide,  // no section within the fingers' reach is narrower than the opening with opposed
             // contacts (a mug body 8 cm across, a plate, a floor)
  kBlocked,  // such sections exist, but at each of them the hand meets another solid or the
             // table (a floor inside walls, a thin plate on the table, a core inside its roll)
};

// "graspable", "flat", "too wide", "blocked".
std::string_view VerdictName(GraspVerdict verdict);

struct Graspability {
  GraspVerdict verdict = GraspVerdict::kTooWide;
  std::string why;  // what decided it, in words (for a graspable part, the grasp found)
  // The first grasp found, for a graspable part: the fingertips' centre, the approach and
  // closing directions (unit, W) and the width of the section between the pads.
  Eigen::Vector3d tip_center_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d approach_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d closing_W = Eigen::Vector3d::Zero();
  double width = 0;

  bool graspable() const { return verdict == GraspVerdict::kGraspable; }
};

// label: the part's label (SceneModel::LabelOf). A grasp needs a section of the part between
// the two finger slabs (the finger's length by its width) no wider than the opening less the
// clearance, whose outermost points on both sides face the pads (max_contact_angle_deg) and
// which the pads overlap by min_contact_depth, with the open fingers, the closing sweep, the palm
// and the approach from the pre-grasp clear of every other solid and above the table.
// Deterministic.
// INVALID_ARGUMENT for a label that names no part.
absl::StatusOr<Graspability> JudgeGraspability(const SceneModel& scene, int label,
                                               const GripperGeometry& gripper = {});

// Whether two convex solids (primitives in their placement) intersect once one of them is grown
// by margin: GJK on their support functions, exact up to rounding.
bool PrimitivesIntersect(const Shape& a, const RigidTransform& X_WA, const Shape& b,
                         const RigidTransform& X_WB, double margin = 0);

}  // namespace p2a::sim
