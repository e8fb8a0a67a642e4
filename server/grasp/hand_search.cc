#include "server/grasp/hand_search.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>

#include "common/geometry/grasp_execution.h"
#include "server/grasp/hand_search_stages.h"

namespace p2a::grasp {
namespace hand_search {
namespace {

LocalFrame FrameAt(const GraspCloud& cloud, int seed, double radius_m) {
  std::vector<int> near;
  cloud.RadiusSearch(cloud.points()[seed], static_cast<float>(radius_m), &near);
  const Eigen::Vector3f& seed_normal = cloud.normals()[seed];
  LocalFrame f{seed_normal, seed_normal.unitOrthogonal(), {}};
  if (near.size() >= 3) {
    Eigen::Matrix3f scatter = Eigen::Matrix3f::Zero();
    for (int i : near) scatter += cloud.normals()[i] * cloud.normals()[i].transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> eigen(scatter);
    f.normal = eigen.eigenvectors().col(2);
    if (f.normal.dot(seed_normal) < 0) f.normal = -f.normal;
    f.axis = eigen.eigenvectors().col(0);
    f.axis = (f.axis - f.axis.dot(f.normal) * f.normal).normalized();
  }
  f.binormal = f.normal.cross(f.axis);
  return f;
}

// The cloud points a hand at `seed_W` can touch in any of its frames.
std::vector<int> PointsInReach(const GraspCloud& cloud, const Eigen::Vector3f& seed_W,
                               const GraspOptions& options) {
  const GripperModel& g = options.gripper;
  const double m = options.collision_margin_m;
  const double w = g.max_opening_m, t = g.finger_thickness_m, L = g.finger_length_m;
  const double half_h = g.finger_height_m / 2;
  const double y_ext = w + t + m;
  std::vector<int> near;
  cloud.RadiusSearch(
      seed_W, static_cast<float>(std::sqrt(L * L + y_ext * y_ext + half_h * half_h) + m), &near);
  return near;
}

// The lowest height above `plane` of a box with centre c_W, axes R_WB and half sizes `half`.
double LowestHeight(const Plane& plane, const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& c_W,
                    const Eigen::Vector3d& half) {
  return plane.Height(c_W) - (R_WB.transpose() * plane.normal).cwiseAbs().dot(half);
}

// Hands from straight above: fingertip depths in these steps, from this close past the seed.
constexpr double kTopDownDepthStepM = 0.001;
constexpr double kTopDownMinDepthM = 0.002;
// A part whose lowest cloud point lies within this of the table band's top reaches down to the
// table (its lower sides are in the band, or hidden).
constexpr double kOutlineReachM = 0.002;

// Turning the closing direction by this about either other hand axis must not narrow the
// object by more than kWidthTolerance: a grasp at a width maximum (a box squeezed across its
// diagonal or on an edge) twists into another one when the fingers close.
constexpr double kTurn = 20 * M_PI / 180;
constexpr double kWidthTolerance = 0.001;

// Whether the width of `inner` (hand coordinates) along y is a minimum over small turns.
bool StableWidth(const std::vector<Eigen::Vector3d>& inner, double width) {
  for (int axis : {0, 2}) {  // turns about z (in the x-y plane) and about x (in the y-z plane)
    for (double turn : {-kTurn, kTurn}) {
      double lo = INFINITY, hi = -INFINITY;
      for (const Eigen::Vector3d& p : inner) {
        const double y = std::cos(turn) * p.y() + std::sin(turn) * p[axis];
        lo = std::min(lo, y);
        hi = std::max(hi, y);
      }
      if (hi - lo < width - kWidthTolerance) return false;
    }
  }
  return true;
}

// A part lying on the table, pinched from above with the fingertips below all of it: the flat
// pads meet its outline in the horizontal plane, whose normals are horizontal, while the cloud's
// own normals there are those of a smoothed bump (a normal estimate over 8 mm on a 9 mm spoon
// handle points up). The outline's tilt against the closing direction on each side: a line
// fitted to the outermost point of each slice along the hand's axis, over the slices within
// `patch` of the extreme. Hand coordinates: x along the approach, y closing, z the axis.
double OutlineAngle(const std::vector<Eigen::Vector3d>& inner, double y_min, double y_max,
                    double patch) {
  constexpr double kSlice = 0.002;
  double angle = 0;
  for (int side = 0; side < 2; ++side) {
    std::map<int, double> outermost;  // slice -> the outermost y (sign-flipped on side 1)
    for (const Eigen::Vector3d& p : inner) {
      const double y = side == 0 ? p.y() : -p.y();
      const int slice = static_cast<int>(std::floor(p.z() / kSlice));
      auto [it, added] = outermost.emplace(slice, y);
      if (!added) it->second = std::min(it->second, y);
    }
    const double extreme = side == 0 ? y_min : -y_max;
    double n = 0, sz = 0, sy = 0, szz = 0, szy = 0;
    for (const auto& [slice, y] : outermost) {
      if (y > extreme + patch) continue;
      const double z = (slice + 0.5) * kSlice;
      n += 1;
      sz += z;
      sy += y;
      szz += z * z;
      szy += z * y;
    }
    const double var = szz - sz * sz / std::max(n, 1.0);
    if (n < 2 || var <= 0) continue;  // one slice: the pad touches a point at its extreme
    angle = std::max(angle, std::atan(std::abs((szy - sz * sy / n) / var)));
  }
  return angle;
}

// Whether p (hand coordinates) lies between the fingers of a hand opened `opening` wide, centred
// at y_mid with its fingertips at `tip`.
bool BetweenFingers(const Eigen::Vector2d& p, double tip, double y_mid, double opening,
                    const GraspOptions& options) {
  const double L = options.gripper.finger_length_m;
  return !(p.x() < tip - L || p.x() > tip || std::abs(p.y() - y_mid) >= opening / 2);
}

// From above, on a part that reaches down into the table band (below the fingertips there is
// only the band): the pads meet its outline, and below the band it goes on down to the table.
bool ReachesBand(const HandPose& pose, const InnerSpan& span, const GraspOptions& options) {
  return pose.from_above &&
         pose.seed_height - span.lowest_inner_x <= options.table_band_m + kOutlineReachM;
}

}  // namespace

double ContactDepthFactor(const HandPose& pose, const InnerSpan& span, double tip,
                          const GraspOptions& options) {
  if (options.min_contact_depth_m <= 0 || span.inner.empty()) return 1;
  double x_min = INFINITY, x_max = -INFINITY;
  for (const Eigen::Vector3d& p : span.inner) {
    x_min = std::min(x_min, p.x());
    x_max = std::max(x_max, p.x());
  }
  // Below the table band the part goes on down to the table, unseen.
  if (ReachesBand(pose, span, options)) x_max = std::max(x_max, pose.seed_height);
  const double overlap = std::min(tip, x_max) - std::max(tip - options.gripper.pad_length_m, x_min);
  const double required = std::min(options.min_contact_depth_m, x_max - x_min);
  return required > 0 ? std::clamp(overlap / required, 0.0, 1.0) : 1.0;
}

int SeparateBodies(const InnerSpan& span, const GraspOptions& options) {
  if (options.body_gap_m <= 0 || span.inner.empty()) return 1;
  std::vector<double> ys;
  ys.reserve(span.inner.size());
  for (const Eigen::Vector3d& p : span.inner) ys.push_back(p.y());
  std::sort(ys.begin(), ys.end());
  int bodies = 1;
  for (size_t i = 1; i < ys.size(); ++i) bodies += ys[i] - ys[i - 1] > options.body_gap_m;
  return bodies;
}

namespace {

Grasp MakeGrasp(const HandPose& pose, const FingerRun& run, const InnerSpan& span,
                const Contacts& contacts, const Friction& friction, double tip,
                const GraspOptions& options) {
  Grasp grasp;
  grasp.X_WG = RigidTransform(pose.R_WG, HandToWorld(pose, span.x0, span.y0));
  grasp.width_m = span.width;
  grasp.opening_m = span.opening;
  grasp.bodies = SeparateBodies(span, options);
  grasp.depth_m = tip - span.x0;
  grasp.height_m = options.gripper.finger_height_m;
  grasp.friction_mu = friction.mu;
  grasp.clearance_m = std::min(span.y0 - run.lo * kCell, run.hi * kCell - span.y0);
  const double clearance = std::min(1.0, grasp.clearance_m / options.clearance_scale_m);
  // An outline pinch ranks below every grasp its normals confirm: its contact normals are
  // inferred, not measured. A shallow pinch and one across separate bodies slip where a deep one
  // on one body holds.
  grasp.quality = std::clamp((1.1 - friction.mu) * (0.5 + 0.5 * clearance), 0.0, 1.0) *
                  (friction.outline_pinch ? 0.5 : 1.0) *
                  ContactDepthFactor(pose, span, tip, options) / grasp.bodies;
  grasp.contacts_W = {contacts.points_W[0], contacts.points_W[1]};
  grasp.robot =
      RobotPosesFor(options.gripper, grasp.X_WG, grasp.depth_m, options.pregrasp_distance_m);
  return grasp;
}

}  // namespace

int64_t& CountOf(Reject reject, RejectCounts* counts) {
  switch (reject) {
    case Reject::kFingerCollision:
      return counts->finger_collision;
    case Reject::kEmpty:
      return counts->empty;
    case Reject::kTooWide:
      return counts->too_wide;
    case Reject::kTooNarrow:
      return counts->too_narrow;
    case Reject::kTable:
      return counts->table;
    case Reject::kPalmOrCorridor:
      return counts->palm_or_corridor;
    case Reject::kNotAntipodal:
      return counts->not_antipodal;
    case Reject::kUnstable:
      return counts->unstable;
    case Reject::kOffPads:
      return counts->off_pads;
  }
  return counts->finger_collision;  // unreachable: every enumerator returns above
}

CountGrid::CountGrid(double x0, double x1, double y0, double y1)
    : x0_(x0),
      y0_(y0),
      nx_(static_cast<int>(std::ceil((x1 - x0) / kCell))),
      ny_(static_cast<int>(std::ceil((y1 - y0) / kCell))),
      sums_(static_cast<size_t>(nx_ + 1) * (ny_ + 1), 0) {}

void CountGrid::Add(double x, double y) {
  const int i = static_cast<int>(std::floor((x - x0_) / kCell));
  const int j = static_cast<int>(std::floor((y - y0_) / kCell));
  if (i >= 0 && i < nx_ && j >= 0 && j < ny_) ++sums_[(i + 1) * (ny_ + 1) + j + 1];
}

void CountGrid::Integrate() {
  for (int i = 1; i <= nx_; ++i) {
    for (int j = 1; j <= ny_; ++j) {
      sums_[i * (ny_ + 1) + j] += sums_[(i - 1) * (ny_ + 1) + j] + sums_[i * (ny_ + 1) + j - 1] -
                                  sums_[(i - 1) * (ny_ + 1) + j - 1];
    }
  }
}

int CountGrid::Count(double xa, double xb, double ya, double yb) const {
  const int i0 = std::max(0, static_cast<int>(std::floor((xa - x0_) / kCell)));
  const int i1 = std::min(nx_ - 1, static_cast<int>(std::floor((xb - x0_) / kCell)));
  const int j0 = std::max(0, static_cast<int>(std::floor((ya - y0_) / kCell)));
  const int j1 = std::min(ny_ - 1, static_cast<int>(std::floor((yb - y0_) / kCell)));
  if (i0 > i1 || j0 > j1) return 0;
  auto at = [&](int i, int j) { return sums_[i * (ny_ + 1) + j]; };
  return at(i1 + 1, j1 + 1) - at(i0, j1 + 1) - at(i1 + 1, j0) + at(i0, j0);
}

std::vector<HandFrame> HandFrames(const LocalFrame& local, const Plane& support,
                                  const GraspOptions& options) {
  std::vector<HandFrame> frames;
  for (int hand_axis = 0; hand_axis < options.hand_axes; ++hand_axis) {
    frames.push_back(
        {hand_axis == 0 ? local : LocalFrame{local.normal, local.binormal, -local.axis}, true});
  }
  if (!options.top_down_grasps) return frames;
  // "Above" is the table's side: along its normal, tilted or not.
  const Eigen::Vector3f up = support.normal.cast<float>();
  for (int hand_axis = 0; hand_axis < options.hand_axes; ++hand_axis) {
    Eigen::Vector3f axis = hand_axis == 0 ? local.axis : local.binormal;
    axis -= axis.dot(up) * up;
    // A nearly vertical axis has no horizontal direction to keep.
    if (axis.norm() < 0.3f) continue;
    axis.normalize();
    frames.push_back({LocalFrame{up, axis, up.cross(axis)}, false});
  }
  return frames;
}

std::vector<BandPoint> BandAround(const GraspCloud& cloud, const std::vector<int>& near,
                                  const Eigen::Vector3f& seed_W, const LocalFrame& frame,
                                  const GraspOptions& options) {
  const double half_h = options.gripper.finger_height_m / 2;
  const double m = options.collision_margin_m;
  std::vector<BandPoint> band;
  for (int i : near) {
    const Eigen::Vector3f q = cloud.points()[i] - seed_W;
    if (std::abs(q.dot(frame.axis)) >= half_h + m) continue;
    band.push_back({-q.dot(frame.normal), q.dot(frame.binormal), q.dot(frame.axis), i});
  }
  return band;
}

HandPose PoseAt(const HandFrame& hand_frame, double theta, const Eigen::Vector3f& seed_W,
                const Plane& table, const GraspOptions& options) {
  const GripperModel& g = options.gripper;
  const double w = g.max_opening_m, t = g.finger_thickness_m, L = g.finger_length_m;
  const LocalFrame& frame = hand_frame.frame;
  HandPose pose;
  pose.cos_theta = std::cos(theta);
  pose.sin_theta = std::sin(theta);
  const double c = pose.cos_theta, sn = pose.sin_theta;
  // Rotating about the axis: approach from -normal toward the binormal, closing with it.
  const Eigen::Vector3d n = frame.normal.cast<double>(), b = frame.binormal.cast<double>();
  pose.R_WG.col(0) = -c * n + sn * b;
  pose.R_WG.col(1) = sn * n + c * b;
  pose.R_WG.col(2) = frame.axis.cast<double>();
  pose.from_above = !hand_frame.rotate;
  pose.seed_W = seed_W;
  pose.table = table;
  pose.seed_height = table.Height(seed_W);
  const double palm_back = L + g.palm_depth_m + options.pregrasp_distance_m;
  pose.finger_half = Eigen::Vector3d(L / 2, (w + 2 * t) / 2, g.finger_height_m / 2);
  pose.palm_half = Eigen::Vector3d(palm_back / 2 - L / 2, g.palm_width_m / 2, g.palm_height_m / 2);
  return pose;
}

Eigen::Vector3d HandToWorld(const HandPose& pose, double x, double y) {
  return pose.seed_W.cast<double>() + x * pose.R_WG.col(0) + y * pose.R_WG.col(1);
}

double Clearance(const HandPose& pose, double tip, double y, const GraspOptions& options) {
  const double L = options.gripper.finger_length_m;
  const Eigen::Matrix3d& R_WG = pose.R_WG;
  const Eigen::Vector3d hand_W = HandToWorld(pose, tip, y);
  return std::min(LowestHeight(pose.table, R_WG, hand_W - (L / 2) * R_WG.col(0), pose.finger_half) -
                      options.fingertip_clearance_m,
                  LowestHeight(pose.table, R_WG, hand_W - (L + pose.palm_half.x()) * R_WG.col(0),
                               pose.palm_half) -
                      options.table_clearance_m);
}

Depths DepthsFor(bool from_above, const GraspOptions& options) {
  // Hands from above try fingertip depths in finer steps, from closer to the seed: on a part
  // that lies flat (scissors 4-7.5 mm tall) the fingertips must stop between the table's
  // fingertip clearance and the seed, a window of a few millimetres.
  Depths depths;
  depths.step =
      from_above ? std::min(options.depth_step_m, kTopDownDepthStepM) : options.depth_step_m;
  depths.tip_min = from_above ? std::min(options.min_fingertip_depth_m, kTopDownMinDepthM)
                              : options.min_fingertip_depth_m;
  depths.count = static_cast<int>(
      std::floor((options.gripper.finger_length_m - depths.tip_min) / depths.step + 1e-9));
  depths.tip_max = depths.tip_min + depths.count * depths.step;
  return depths;
}

std::optional<Reject> CheckApproach(const HandPose& pose, const Depths& depths,
                                    const GraspOptions& options) {
  const double w = options.gripper.max_opening_m;
  auto clearance = [&](double tip, double y) { return Clearance(pose, tip, y, options); };
  if (std::max({clearance(depths.tip_min, -w / 2), clearance(depths.tip_min, w / 2),
                clearance(depths.tip_max, -w / 2), clearance(depths.tip_max, w / 2)}) < 0) {
    return Reject::kTable;
  }
  return std::nullopt;
}

HandSlice SliceFor(const std::vector<BandPoint>& band, const HandPose& pose,
                   const GraspOptions& options) {
  const GripperModel& g = options.gripper;
  const double m = options.collision_margin_m;
  const double w = g.max_opening_m, t = g.finger_thickness_m, L = g.finger_length_m;
  // Every finger placement keeps the seed between the fingers, so the fingers stay within
  // |x| <= L + m and |y| <= w + t + m of it.
  const double x_lo = std::min(options.min_fingertip_depth_m, kTopDownMinDepthM) - L - m;
  const double x_hi = L + m;
  const double y_ext = w + t + m;
  HandSlice slice{std::vector<Eigen::Vector2d>(band.size()), CountGrid(x_lo, x_hi, -y_ext, y_ext)};
  const double c = pose.cos_theta, sn = pose.sin_theta;
  for (size_t i = 0; i < band.size(); ++i) {
    slice.xy[i] = {c * band[i].u + sn * band[i].v, -sn * band[i].u + c * band[i].v};
    slice.grid.Add(slice.xy[i].x(), slice.xy[i].y());
  }
  slice.grid.Integrate();
  return slice;
}

std::optional<Reject> CheckTable(const HandPose& pose, double tip, double y_a, double y_b,
                                 const GraspOptions& options) {
  if (std::max(Clearance(pose, tip, y_a, options), Clearance(pose, tip, y_b, options)) < 0) {
    return Reject::kTable;
  }
  return std::nullopt;
}

std::optional<Reject> PlaceFingers(const CountGrid& grid, double tip, double opening,
                                   const GraspOptions& options, FingerRun* run, int64_t* hands) {
  const GripperModel& g = options.gripper;
  const double m = options.collision_margin_m;
  const double w = opening, t = g.finger_thickness_m, L = g.finger_length_m;
  const int placements = static_cast<int>(std::floor(w / 2 / kCell));
  int best_lo = 0, best_hi = -1, run_lo = 0;
  bool any_free = false, in_run = false;
  for (int j = -placements; j <= placements + 1; ++j) {
    bool valid = false;
    if (j <= placements) {
      ++*hands;
      const double yc = j * kCell;
      const double xa = tip - L - m, xb = tip + m;
      const bool free = grid.Count(xa, xb, yc - w / 2 - t - m, yc - w / 2 + m) == 0 &&
                        grid.Count(xa, xb, yc + w / 2 - m, yc + w / 2 + t + m) == 0;
      any_free |= free;
      valid = free && grid.Count(tip - L, tip, yc - w / 2 + m, yc + w / 2 - m) > 0;
    }
    if (valid && !in_run) run_lo = j;
    if (!valid && in_run) {
      // The longest run, and of equal runs the one nearest the seed.
      const int lo = run_lo, hi = j - 1;
      const bool better =
          hi - lo > best_hi - best_lo ||
          (hi - lo == best_hi - best_lo && std::abs(lo + hi) < std::abs(best_lo + best_hi));
      if (best_hi < best_lo || better) {
        best_lo = lo;
        best_hi = hi;
      }
    }
    in_run = valid;
  }
  if (best_hi < best_lo) return any_free ? Reject::kEmpty : Reject::kFingerCollision;
  *run = {best_lo, best_hi, opening};
  return std::nullopt;
}

std::optional<Reject> MeasureInnerSpan(const std::vector<BandPoint>& band, const HandSlice& slice,
                                       double tip, const FingerRun& run,
                                       const GraspOptions& options, InnerSpan* span) {
  const double m = options.collision_margin_m, w = run.opening;
  span->y_mid = 0.5 * (run.lo + run.hi) * kCell;
  span->opening = run.opening;
  double y_min = INFINITY, y_max = -INFINITY, x_sum = 0;
  double lowest_inner_x = -INFINITY;
  span->inner.clear();
  for (size_t i = 0; i < band.size(); ++i) {
    const Eigen::Vector2d& p = slice.xy[i];
    if (!BetweenFingers(p, tip, span->y_mid, w, options)) continue;
    y_min = std::min(y_min, p.y());
    y_max = std::max(y_max, p.y());
    x_sum += p.x();
    lowest_inner_x = std::max(lowest_inner_x, p.x());
    span->inner.emplace_back(p.x(), p.y(), band[i].z);
  }
  if (span->inner.empty()) return Reject::kEmpty;
  span->y_min = y_min;
  span->y_max = y_max;
  span->lowest_inner_x = lowest_inner_x;
  span->width = y_max - y_min;
  span->y0 = 0.5 * (y_min + y_max);
  span->x0 = x_sum / span->inner.size();
  if (span->width < options.gripper.min_width_m) return Reject::kTooNarrow;
  // The hand centred on the object must itself be a free placement, and a hand opened less than
  // fully must leave kOpenMarginM of it beyond the object: pose errors of a few millimetres.
  const bool narrow = w < options.gripper.max_opening_m;
  if (span->width > w - 2 * m || (narrow && span->width + kOpenMarginM > w) ||
      span->y0 < run.lo * kCell || span->y0 > run.hi * kCell) {
    return Reject::kTooWide;
  }
  return std::nullopt;
}

std::optional<Reject> FindContacts(const GraspCloud& cloud, const std::vector<BandPoint>& band,
                                   const HandSlice& slice, double tip, const InnerSpan& span,
                                   const GraspOptions& options, Contacts* contacts) {
  contacts->patch = std::min(options.voxel_size_m, span.width / 3);
  const double patch = contacts->patch;
  bool on_pads[2] = {false, false};
  for (size_t i = 0; i < band.size(); ++i) {
    const Eigen::Vector2d& p = slice.xy[i];
    if (!BetweenFingers(p, tip, span.y_mid, span.opening, options)) continue;
    const int side = p.y() <= span.y_min + patch ? 0 : (p.y() >= span.y_max - patch ? 1 : -1);
    if (side < 0) continue;
    contacts->touching[side].push_back(band[i].index);
    on_pads[side] |= p.x() >= tip - options.gripper.pad_length_m;
  }
  // Only the pads touch (the finger behind them is recessed): with fingertips this deep, a
  // side's patch lies behind its pad.
  if (!on_pads[0] || !on_pads[1]) return Reject::kOffPads;
  // A contact is the patch's point nearest to the patch's middle: on the surface, where a mean
  // over a curved patch would lie inside it.
  for (int side = 0; side < 2; ++side) {
    Eigen::Vector3d middle = Eigen::Vector3d::Zero();
    for (int i : contacts->touching[side]) middle += cloud.points()[i].cast<double>();
    middle /= contacts->touching[side].size();
    double nearest = INFINITY;
    for (int i : contacts->touching[side]) {
      const double d = (cloud.points()[i].cast<double>() - middle).squaredNorm();
      if (d < nearest) {
        nearest = d;
        contacts->points_W[side] = cloud.points()[i].cast<double>();
      }
    }
  }
  return std::nullopt;
}

std::optional<Reject> TestFriction(const GraspCloud& cloud, const HandPose& pose,
                                   const InnerSpan& span, const GraspOptions& options,
                                   Contacts* contacts, Friction* friction) {
  // Every contact normal takes the friction-cone test, not their mean: at an edge the mean of
  // two faces' normals would look antipodal while neither face is.
  double angle = 0;
  const Eigen::Vector3d line = (contacts->points_W[1] - contacts->points_W[0]).normalized();
  for (int side = 0; side < 2; ++side) {
    std::vector<double> angles;
    for (int i : contacts->touching[side]) {
      const double along = cloud.normals()[i].cast<double>().dot(line);
      angles.push_back(std::acos(std::clamp(side == 0 ? -along : along, -1.0, 1.0)));
    }
    // A few noisy normals may stray: the cone must hold three quarters of them.
    const size_t q = (3 * angles.size()) / 4;
    std::nth_element(angles.begin(), angles.begin() + q, angles.end());
    angle = std::max(angle, angles[std::min(q, angles.size() - 1)]);
  }
  // The estimated normals may be off by normal_uncertainty_rad: a hand from above must hold its
  // contacts that much inside the cone, so that the recorded coefficient holds by the true
  // normals. Only those: they close along a horizontal direction that is not fitted to the
  // normals, so their contacts sit near a cone's edge (one desk_markers grasp was 45.3 deg off
  // the true normal); the local frame's hands close along the normals' own binormal, and the
  // margin cost them the mug-handle grasps the agent tests need.
  const double margin = pose.from_above ? options.normal_uncertainty_rad : 0.0;
  const std::vector<double>& coefficients = options.friction_coefficients;
  std::optional<double> mu = LowestFrictionForAngle(angle + margin, coefficients);
  // From above, on a part that reaches down into the table band, the pads meet its outline
  // (OutlineAngle): where the cloud's normals fail the test, the outline's may pass. Such a
  // grasp records the highest coefficient (a closed scissors' pivot beside its handles).
  friction->outline_pinch = false;
  if (!mu && ReachesBand(pose, span, options) &&
      LowestFrictionForAngle(
          OutlineAngle(span.inner, span.y_min, span.y_max, contacts->patch) + margin,
          coefficients)) {
    mu = coefficients.back();
    friction->outline_pinch = true;
    // The pads meet the outline below the cloud's points: at its lowest seen height.
    for (Eigen::Vector3d& c : contacts->points_W) {
      c -= (pose.table.Height(c) - (pose.seed_height - span.lowest_inner_x)) * pose.table.normal;
    }
  }
  if (!mu) return Reject::kNotAntipodal;
  friction->mu = *mu;
  return std::nullopt;
}

std::optional<Reject> CheckStableWidth(const HandPose& pose, const InnerSpan& span,
                                       const GraspOptions& options) {
  if (!ReachesBand(pose, span, options)) {
    if (!StableWidth(span.inner, span.width)) return Reject::kUnstable;
    return std::nullopt;
  }
  // Below the band the part goes on down to the table, unseen: a 7 mm spoon bowl of which the
  // cloud holds the top 3 mm is a disc, not a sheet that tilts between the pads.
  std::vector<Eigen::Vector3d> down_to_table = span.inner;
  for (const Eigen::Vector3d& p : span.inner) {
    down_to_table.emplace_back(pose.seed_height, p.y(), p.z());
  }
  if (!StableWidth(down_to_table, span.width)) return Reject::kUnstable;
  return std::nullopt;
}

std::optional<Reject> CheckPalm(const GraspCloud& cloud, const HandPose& pose,
                                const InnerSpan& span, double tip, const GraspOptions& options) {
  const double L = options.gripper.finger_length_m, m = options.collision_margin_m;
  const Eigen::Vector3d palm_c = HandToWorld(pose, span.x0, span.y0) +
                                 (tip - span.x0 - L - pose.palm_half.x()) * pose.R_WG.col(0);
  const Eigen::Vector3f palm_half_m = (pose.palm_half + Eigen::Vector3d::Constant(m)).cast<float>();
  if (cloud.AnyPointInBox(pose.R_WG.cast<float>(), palm_c.cast<float>(), palm_half_m)) {
    return Reject::kPalmOrCorridor;
  }
  return std::nullopt;
}

std::optional<Reject> TryDepth(const GraspCloud& cloud, const HandPose& pose,
                               const std::vector<BandPoint>& band, const HandSlice& slice,
                               double tip, double opening, const GraspOptions& options,
                               Grasp* grasp, int64_t* hands) {
  if (std::optional<Reject> r = CheckTable(pose, tip, -opening / 2, opening / 2, options)) return r;
  FingerRun run;
  if (std::optional<Reject> r = PlaceFingers(slice.grid, tip, opening, options, &run, hands)) {
    return r;
  }
  if (std::optional<Reject> r = CheckTable(pose, tip, run.lo * kCell, run.hi * kCell, options)) {
    return r;
  }
  InnerSpan span;
  if (std::optional<Reject> r = MeasureInnerSpan(band, slice, tip, run, options, &span)) return r;
  // Every corner of the fingers, the palm and the corridor of the hand centred on the object.
  if (std::optional<Reject> r = CheckTable(pose, tip, span.y0, span.y0, options)) return r;
  Contacts contacts;
  if (std::optional<Reject> r = FindContacts(cloud, band, slice, tip, span, options, &contacts)) {
    return r;
  }
  Friction friction;
  if (std::optional<Reject> r = TestFriction(cloud, pose, span, options, &contacts, &friction)) {
    return r;
  }
  if (std::optional<Reject> r = CheckStableWidth(pose, span, options)) return r;
  if (std::optional<Reject> r = CheckPalm(cloud, pose, span, tip, options)) return r;
  *grasp = MakeGrasp(pose, run, span, contacts, friction, tip, options);
  return std::nullopt;
}

std::optional<Grasp> SearchDepths(const GraspCloud& cloud, const HandPose& pose,
                                  const std::vector<BandPoint>& band, double opening,
                                  const GraspOptions& options, RejectCounts* rejects,
                                  int64_t* hands) {
  const Depths depths = DepthsFor(pose.from_above, options);
  if (std::optional<Reject> reject = CheckApproach(pose, depths, options)) {
    CountOf(*reject, rejects) += depths.count + 1;  // one for each depth
    return std::nullopt;
  }
  const HandSlice slice = SliceFor(band, pose, options);
  Grasp grasp;
  // From the deepest the fingers allow up to the shallowest.
  for (int depth = depths.count; depth >= 0; --depth) {
    const double tip = depths.tip_min + depth * depths.step;
    const std::optional<Reject> reject =
        TryDepth(cloud, pose, band, slice, tip, opening, options, &grasp, hands);
    if (!reject) return grasp;
    ++CountOf(*reject, rejects);
  }
  return std::nullopt;
}

}  // namespace hand_search

std::vector<Grasp> SearchSeed(const GraspCloud& cloud, int seed, const GraspRequest& request,
                              const GraspOptions& options, RejectCounts* rejects, int64_t* hands) {
  const Eigen::Vector3f& s = cloud.points()[seed];
  const std::vector<hand_search::HandFrame> frames = hand_search::HandFrames(
      hand_search::FrameAt(cloud, seed, options.frame_radius_m), request.support, options);
  const std::vector<int> near = hand_search::PointsInReach(cloud, s, options);
  std::vector<Grasp> found;
  for (const hand_search::HandFrame& hand_frame : frames) {
    const std::vector<hand_search::BandPoint> band =
        hand_search::BandAround(cloud, near, s, hand_frame.frame, options);
    const int rotations = hand_frame.rotate ? options.num_rotations : 1;
    for (int k = 0; k < rotations; ++k) {
      const double theta = rotations == 1 ? 0 : -M_PI / 2 + M_PI * k / (rotations - 1);
      const hand_search::HandPose pose =
          hand_search::PoseAt(hand_frame, theta, s, request.support, options);
      // Fully open first; then, where that holds nothing or more than one body, ever narrower
      // openings until one holds a single body: the agent opens the hand as wide as its path was
      // checked with (Grasp::opening_m), so a narrow hand fits between neighbours that the open
      // one hits.
      std::optional<Grasp> grasp = hand_search::SearchDepths(
          cloud, pose, band, options.gripper.max_opening_m, options, rejects, hands);
      for (double opening : options.narrow_openings_m) {
        if (grasp && grasp->bodies == 1) break;
        std::optional<Grasp> narrow =
            hand_search::SearchDepths(cloud, pose, band, opening, options, rejects, hands);
        if (!narrow) continue;
        if (grasp) found.push_back(*std::move(grasp));
        grasp = std::move(narrow);
      }
      if (grasp) found.push_back(*std::move(grasp));
    }
  }
  return found;
}

}  // namespace p2a::grasp
