// Open 6-DoF grasp generation on a reconstructed scene cloud (in the spirit of GPD), and the
// paper's relevancy-guided selection: candidates are searched geometrically around seed points
// (extra seeds in the relevant region), filtered for collisions with the cloud, the table and the
// approach corridor, scored by an antipodal friction-cone test and clearance, thinned by
// non-maximum suppression and ranked by the relevancy near their contact centre.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/grasp_execution.h"
#include "common/geometry/plane.h"
#include "common/geometry/point_cloud.h"
#include "server/grasp/grasp.h"
#include "server/grasp/gripper.h"

namespace p2a::grasp {

struct GraspRequest {
  // The cloud's relevancy channel that selects the grasp ("relevancy_0"); empty: rank by quality.
  std::string relevancy_channel;
  // Normals are oriented toward the cameras that saw each point: the cloud's own normals say from
  // which side it was seen (a TSDF's gradient points at its cameras); a cloud without normals
  // (unprojected views) names each point's camera in its kViewChannel, an index into these.
  std::vector<Eigen::Vector3d> viewpoints_W;
  Eigen::AlignedBox3d workspace_W;  // only points inside are used
  // The table (EstimateSupportPlane's): heights are measured from it along its normal, and no
  // hand reaches below it; "from above" is along its normal.
  Plane support;
  // The point the views agree the prompt names (the field's answer, PromptResult.modes[0]'s
  // surface point): grasps that hold it between the fingers rank first (Grasp::holds_answer).
  std::optional<Eigen::Vector3d> answer_W;
};

// The channel of a cloud without normals that holds each point's camera (index into
// GraspRequest::viewpoints_W).
inline constexpr char kViewChannel[] = "view";

struct GraspOptions {
  GripperModel gripper = FrankaHand();
  double voxel_size_m = 0.004;     // down-sampling
  double normal_radius_m = 0.008;  // PCL normal estimation
  double frame_radius_m = 0.012;   // local frame from the normals and curvature around a seed
  // Points up to this far above the table plane count as table: the hand keeps above them.
  double table_band_m = 0.004;
  double table_clearance_m = 0.005;  // the palm's and the corridor's lowest point above the table
  // The fingers' lowest point above the table plane: they may reach below the table band, to
  // pinch a part that lies flat (scissors 4-7.5 mm tall, a spoon) from above or from the side.
  double fingertip_clearance_m = 0.0015;
  double collision_margin_m = 0.0015;  // finger and palm boxes grow by this (down-sampling error)
  int num_seeds = 300;                 // uniform over the cloud above the table
  // Extra seeds among the points whose relevancy, averaged over relevancy_smoothing_m, is at
  // least relevant_fraction of the highest such average.
  int num_relevant_seeds = 200;
  double relevant_fraction = 0.5;
  double relevancy_smoothing_m = 0.01;
  int num_rotations = 7;  // approaches about the local axis, over [-90, 90] degrees
  int hand_axes = 2;      // 1: the curvature axis (GPD), 2: also that axis turned 90 degrees
  // Also hands from straight above, closing horizontally along each hand axis's direction.
  bool top_down_grasps = true;
  double depth_step_m = 0.005;           // fingertip depths tried from the deepest up
  double min_fingertip_depth_m = 0.005;  // fingertips at least this far past the seed
  // The approach corridor's length and the pre-grasp's offset: where the agent and the lift
  // check start, so that the path they take is the path checked.
  double pregrasp_distance_m = kPreGraspDistanceM;
  std::vector<double> friction_coefficients = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};
  // The friction-cone test judges contacts by the cloud's estimated normals (PCL's plane fits
  // over normal_radius_m on a noisy, down-sampled surface), which are off the true surface
  // normals by a few degrees, most near edges and on thin parts. A contact passes a coefficient
  // only if it lies this much inside that coefficient's cone: the half-angle atan(mu) is reduced
  // by this, so that a grasp the generator accepts still holds, at the coefficient it records in
  // friction_mu, by true normals up to this far from the estimates (without it, a grasp that its
  // estimates put inside the 45-degree cone was 45.3 degrees off a true normal). 0 trusts the
  // estimates exactly; below atan(friction_coefficients.back()), else no contact could pass.
  // Applied to the hands from above (top_down_grasps) only: that 45.3-degree grasp was one of
  // theirs, and on the local frame's hands the margin cost the mug-handle grasps.
  double normal_uncertainty_rad = 5 * M_PI / 180;
  double clearance_scale_m = 0.01;  // clearance beyond this no longer raises the quality
  double nms_distance_m = 0.01;
  double nms_angle_rad = 30 * M_PI / 180;
  int selection_k = 30;  // nearest cloud points whose highest relevancy a grasp gets
  // Grasps rank by Grasp::smoothed_relevancy; false: by Grasp::relevancy, the raw value (the
  // paper's). Either way the relevant seeds are drawn by the smoothed one.
  bool rank_by_smoothed_relevancy = true;
  // Grasps rank by Grasp::closing_relevancy, the relevancy of what they hold; false: by the
  // highest near their centre (Grasp::relevancy or smoothed_relevancy, the paper's).
  bool rank_by_closing_region = true;
  // Grasps whose ranking relevancy lies within this share of the best rank by quality; with
  // relevancy_tiers false, by relevancy alone, ties by quality (the paper's).
  double relevancy_tie_fraction = 0.2;
  bool relevancy_tiers = true;
  // A grasp holds GraspRequest::answer_W when the point lies within this of the space the
  // closed fingers enclose (the object's width between them, their height and length): the
  // answer is a surface point, which the down-sampled contacts miss by a voxel or so.
  double answer_tolerance_m = 0.005;
  // Grasps holding the answer rank first only with at least this share of the best grasp's
  // quality: a pinch at the edge of its friction cone slips however well it is placed.
  double answer_min_quality_fraction = 0.1;
  // A grasp far from the middle of what it holds lifts it with a torque that turns it between
  // the pads (a screwdriver held at its tip, a marker at its cap end): before suppression, quality
  // is divided by 1 + d / this, d the horizontal distance from the contacts' centre to the centroid
  // of the connected cloud points it holds. 0: off.
  double centroid_distance_scale_m = 0.1;
  // A pinch whose pads overlap the object along the approach by less than this (or than the
  // object's own extent along it, whichever is less) slips on a long part that turns about the
  // contacts: its quality is scaled by the overlap's share of that. 0: off.
  double min_contact_depth_m = 0.01;
  // Points between the fingers that fall into groups separated by gaps wider than this along the
  // closing direction are separate bodies (two pens side by side): such a pinch holds each by one
  // pad, and its quality is divided by the number of groups. 0: off.
  double body_gap_m = 0.006;
  // Finger openings tried, narrowest last, after the full one where that holds nothing or more
  // than one body: the agent opens the hand only as wide as its path was checked with
  // (Grasp::opening_m), so a hand opened 2.5 cm pinches one of two pens 2 cm apart where the
  // fully open one takes both or hits one.
  std::vector<double> narrow_openings_m = {0.045, 0.025};
  int max_grasps = 50;  // the ranked list is cut here (0: all)
  uint64_t seed = 0;
  int threads = 0;  // 0: all cores

  // Errors name the option and its value.
  absl::Status Validate() const;
};

// Why hands were rejected, summed over all seeds and orientations.
struct RejectCounts {
  int64_t finger_collision = 0;  // no finger placement free of points
  int64_t empty = 0;             // nothing between the fingers
  int64_t too_wide = 0;  // no free placement centred on the object (or wider than the opening)
  int64_t too_narrow = 0;
  int64_t table = 0;             // a finger or the palm below the table clearance
  int64_t palm_or_corridor = 0;  // points in the palm or its approach corridor
  // Outside the friction cone at the highest coefficient (for hands from above, reduced by
  // normal_uncertainty_rad).
  int64_t not_antipodal = 0;
  int64_t unstable = 0;  // at a width maximum: turning narrows the object
  int64_t off_pads = 0;  // a finger's contact lies behind its pad, deeper than pad_length_m
};

struct GraspStats {
  size_t input_points = 0;
  size_t cloud_points = 0;  // above the table in the workspace, down-sampled
  int seeds = 0;
  int64_t hands = 0;   // orientations x depths x placements looked at
  int candidates = 0;  // passed every test, before suppression
  int after_nms = 0;
  RejectCounts rejects;
  // The same for the seeds in the relevant region alone: why the named part got no grasp.
  int relevant_seeds = 0;
  int relevant_candidates = 0;
  RejectCounts relevant_rejects;
  double prepare_ms = 0;  // crop, down-sample, normals, search trees
  double search_ms = 0;
  double select_ms = 0;  // suppression, relevancy, ranking
};

struct GraspResult {
  std::vector<Grasp> grasps;  // ranked: the first is the chosen grasp
  std::string empty_reason;   // set when grasps is empty: why nothing is graspable
  GraspStats stats;
};

// Bad options or a channel the cloud lacks are INVALID_ARGUMENT; a scene with nothing graspable
// is an empty result with its reason. Deterministic for a given options.seed.
absl::StatusOr<GraspResult> GenerateGrasps(const PointCloud& cloud_W, const GraspRequest& request,
                                           const GraspOptions& options = {});

}  // namespace p2a::grasp
