// The stages of the hand search at one seed (SearchSeed, hand_search.h), in the order it runs
// them: the hand frames around the seed; per hand orientation, whether any fingertip depth keeps
// it off the table; per depth, the table again, the finger placement, the object's span between
// the fingers, the contacts on the pads, the friction cone, the width's stability and the palm.
// Each stage returns why it rejects the hand (none: it passes). Exposed for their tests.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "common/geometry/plane.h"
#include "server/grasp/grasp.h"
#include "server/grasp/grasp_cloud.h"
#include "server/grasp/grasp_generator.h"

namespace p2a::grasp::hand_search {

// Resolution of the occupancy grid in the hand's approach-closing plane, and the step between
// finger placements along the closing direction.
inline constexpr double kCell = 0.0025;

// Why a hand is rejected: each reason counts in the RejectCounts field of its name.
enum class Reject {
  kFingerCollision,
  kEmpty,
  kTooWide,
  kTooNarrow,
  kTable,
  kPalmOrCorridor,
  kNotAntipodal,
  kUnstable,
  kOffPads,
};

// The field of *counts that counts `reject`.
int64_t& CountOf(Reject reject, RejectCounts* counts);

// Point counts on a regular grid with a summed-area table: any box count in O(1).
class CountGrid {
 public:
  CountGrid(double x0, double x1, double y0, double y1);

  void Add(double x, double y);
  // Call once, after the last Add and before the first Count.
  void Integrate();
  // Points in the cells that overlap [xa, xb] x [ya, yb]: rounded outward, so a box that counts
  // zero holds no point.
  int Count(double xa, double xb, double ya, double yb) const;

 private:
  double x0_, y0_;
  int nx_, ny_;
  std::vector<int> sums_;
};

// GPD's local frame: the normal and the minor curvature axis are the largest and smallest
// eigenvectors of the normals' scatter around the seed.
struct LocalFrame {
  Eigen::Vector3f normal, axis, binormal;
};

// A frame whose hands approach along -normal, close along the binormal and are turned about
// the axis.
struct HandFrame {
  LocalFrame frame;
  bool rotate = true;  // false: a hand from above, the frame itself only (theta = 0)
};

// The hand frames to search at a seed whose local frame is `local`: that frame (and, with two
// hand axes, the same turned a quarter about the normal: the fingers then close along the
// curvature axis, which on a flat patch is no better a guess than across it), each turned about
// its axis over [-90, 90] degrees. Then, with top_down_grasps, the same closing directions made
// horizontal under a vertical approach: a noisy normal tilts the local frame's closing
// direction, and with the fingers open 10 cm apart a tilt of 10 degrees lowers the outer one by
// almost a centimetre, so no tilted hand reaches an object that lies low on the table, which one
// from straight above does.
std::vector<HandFrame> HandFrames(const LocalFrame& local, const Plane& support,
                                  const GraspOptions& options);

struct BandPoint {
  float u, v, z;  // along -normal, the binormal and the axis, from the seed
  int index;      // in the cloud
};

// The points of `near` (cloud indices) that lie within the fingers' height (plus the collision
// margin) of seed_W along the frame's axis, in frame coordinates.
std::vector<BandPoint> BandAround(const GraspCloud& cloud, const std::vector<int>& near,
                                  const Eigen::Vector3f& seed_W, const LocalFrame& frame,
                                  const GraspOptions& options);

// A hand turned by theta about its frame's axis at the seed. Hand coordinates: x along the
// approach, y along the closing direction, from the seed.
struct HandPose {
  Eigen::Matrix3d R_WG;
  double cos_theta = 1, sin_theta = 0;
  bool from_above = false;
  Eigen::Vector3f seed_W;
  Plane table;
  double seed_height = 0;  // the seed's above the table
  // The boxes the table must stay below: a finger (both, with the opening between them), and
  // the palm swept back over the approach corridor.
  Eigen::Vector3d finger_half, palm_half;
};
HandPose PoseAt(const HandFrame& hand_frame, double theta, const Eigen::Vector3f& seed_W,
                const Plane& table, const GraspOptions& options);

// The world point at hand coordinates (x, y).
Eigen::Vector3d HandToWorld(const HandPose& pose, double x, double y);

// How far the fingers and the palm with its corridor keep above their floors with the
// fingertips at `tip` and the hand centred at y: the fingers may come down to
// fingertip_clearance_m above the table (a pinch on a part lying flat), the palm and the
// corridor to table_clearance_m; negative is too low. Each box's lowest point is linear in tip
// and y, so over a range it is highest at an end.
double Clearance(const HandPose& pose, double tip, double y, const GraspOptions& options);

// The fingertip depths past the seed a hand tries, deepest first: tip_min + i * step for i from
// count down to 0.
struct Depths {
  double tip_min = 0, step = 0;
  int count = 0;
  double tip_max = 0;
};
Depths DepthsFor(bool from_above, const GraspOptions& options);

// kTable when no fingertip depth and finger placement keeps the hand off the table.
std::optional<Reject> CheckApproach(const HandPose& pose, const Depths& depths,
                                    const GraspOptions& options);

// The band in hand coordinates (x, y), index for index, and its occupancy grid.
struct HandSlice {
  std::vector<Eigen::Vector2d> xy;
  CountGrid grid;
};
HandSlice SliceFor(const std::vector<BandPoint>& band, const HandPose& pose,
                   const GraspOptions& options);

// kTable when no hand centred in [y_a, y_b] with its fingertips at `tip` keeps off the table.
std::optional<Reject> CheckTable(const HandPose& pose, double tip, double y_a, double y_b,
                                 const GraspOptions& options);

// The finger placements y = j * kCell for j in [lo, hi]; empty when hi < lo.
struct FingerRun {
  int lo = 0, hi = -1;
  double opening = 0;  // the fingers' inner distance
};

// The longest run of placements of fingers opened `opening` wide that leave both free of points
// with something between them (of equal runs the one nearest the seed). kFingerCollision when every
// placement hits a point, kEmpty when the free ones hold nothing. Adds each placement looked at to
// *hands.
std::optional<Reject> PlaceFingers(const CountGrid& grid, double tip, double opening,
                                   const GraspOptions& options, FingerRun* run, int64_t* hands);

// The object between the fingers centred on a run, exactly.
struct InnerSpan {
  double y_mid = 0;    // the run's centre
  double opening = 0;  // the run's
  double y_min = 0, y_max = 0, width = 0;
  double y0 = 0;                       // the object's centre along y: the grasp's
  double x0 = 0;                       // the points' mean x: the grasp's origin
  double lowest_inner_x = 0;           // the deepest point's x (from above: the lowest)
  std::vector<Eigen::Vector3d> inner;  // hand coordinates, z along the axis
};

// kEmpty when nothing lies between the fingers, kTooNarrow when the object is thinner than the
// gripper's min_width_m, kTooWide when it is wider than the run's opening less the margins (a
// hand opened less than fully: less kOpenMarginM, room for pose errors) or the
// hand centred on it is no free placement.
std::optional<Reject> MeasureInnerSpan(const std::vector<BandPoint>& band, const HandSlice& slice,
                                       double tip, const FingerRun& run,
                                       const GraspOptions& options, InnerSpan* span);

// The points each finger meets first: those within `patch` of the span's side.
struct Contacts {
  double patch = 0;
  std::vector<int> touching[2];  // cloud indices; [0] the -y finger's, [1] the +y finger's
  Eigen::Vector3d points_W[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
};

// kOffPads when a finger's contact patch lies wholly behind its pad.
std::optional<Reject> FindContacts(const GraspCloud& cloud, const std::vector<BandPoint>& band,
                                   const HandSlice& slice, double tip, const InnerSpan& span,
                                   const GraspOptions& options, Contacts* contacts);

struct Friction {
  double mu = 0;
  // Passed by the part's outline in the horizontal plane, not by the cloud's normals.
  bool outline_pinch = false;
};

// kNotAntipodal when the contacts' normals (for a hand from above holding a part that reaches
// into the table band, its outline's) leave the friction cone of the highest coefficient. An
// outline pinch moves the contacts down to where the pads meet the outline.
std::optional<Reject> TestFriction(const GraspCloud& cloud, const HandPose& pose,
                                   const InnerSpan& span, const GraspOptions& options,
                                   Contacts* contacts, Friction* friction);

// kUnstable when the object's width is a maximum over small turns of the closing direction.
std::optional<Reject> CheckStableWidth(const HandPose& pose, const InnerSpan& span,
                                       const GraspOptions& options);

// The share, in [0, 1], of min(options.min_contact_depth_m, the object's extent along the
// approach) by which the pads (the last pad_length_m of the fingers to `tip`) overlap the object.
double ContactDepthFactor(const HandPose& pose, const InnerSpan& span, double tip,
                          const GraspOptions& options);

// How many bodies lie between the fingers: groups of the span's points separated along the
// closing direction by gaps wider than options.body_gap_m.
int SeparateBodies(const InnerSpan& span, const GraspOptions& options);

// kPalmOrCorridor when a point lies in the palm or its approach corridor.
std::optional<Reject> CheckPalm(const GraspCloud& cloud, const HandPose& pose,
                                const InnerSpan& span, double tip, const GraspOptions& options);

// Every stage at one fingertip depth with the fingers opened `opening` wide; on success *grasp is
// the hand.
std::optional<Reject> TryDepth(const GraspCloud& cloud, const HandPose& pose,
                               const std::vector<BandPoint>& band, const HandSlice& slice,
                               double tip, double opening, const GraspOptions& options,
                               Grasp* grasp, int64_t* hands);

// The deepest depth at which a hand opened `opening` wide passes every stage; counts each
// rejected depth's reason.
std::optional<Grasp> SearchDepths(const GraspCloud& cloud, const HandPose& pose,
                                  const std::vector<BandPoint>& band, double opening,
                                  const GraspOptions& options, RejectCounts* rejects,
                                  int64_t* hands);

}  // namespace p2a::grasp::hand_search
