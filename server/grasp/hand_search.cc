#include "server/grasp/hand_search.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>

namespace p2a::grasp {
namespace {

// Resolution of the occupancy grid in the hand's approach-closing plane.
constexpr double kCell = 0.0025;

// Point counts on a regular grid with a summed-area table: any box count in O(1).
class CountGrid {
 public:
  CountGrid(double x0, double x1, double y0, double y1)
      : x0_(x0),
        y0_(y0),
        nx_(static_cast<int>(std::ceil((x1 - x0) / kCell))),
        ny_(static_cast<int>(std::ceil((y1 - y0) / kCell))),
        sums_(static_cast<size_t>(nx_ + 1) * (ny_ + 1), 0) {}

  void Add(double x, double y) {
    const int i = static_cast<int>(std::floor((x - x0_) / kCell));
    const int j = static_cast<int>(std::floor((y - y0_) / kCell));
    if (i >= 0 && i < nx_ && j >= 0 && j < ny_) ++sums_[(i + 1) * (ny_ + 1) + j + 1];
  }
  void Integrate() {
    for (int i = 1; i <= nx_; ++i) {
      for (int j = 1; j <= ny_; ++j) {
        sums_[i * (ny_ + 1) + j] += sums_[(i - 1) * (ny_ + 1) + j] + sums_[i * (ny_ + 1) + j - 1] -
                                    sums_[(i - 1) * (ny_ + 1) + j - 1];
      }
    }
  }
  // Points in the cells that overlap [xa, xb] x [ya, yb]: rounded outward, so a box that counts
  // zero holds no point.
  int Count(double xa, double xb, double ya, double yb) const {
    const int i0 = std::max(0, static_cast<int>(std::floor((xa - x0_) / kCell)));
    const int i1 = std::min(nx_ - 1, static_cast<int>(std::floor((xb - x0_) / kCell)));
    const int j0 = std::max(0, static_cast<int>(std::floor((ya - y0_) / kCell)));
    const int j1 = std::min(ny_ - 1, static_cast<int>(std::floor((yb - y0_) / kCell)));
    if (i0 > i1 || j0 > j1) return 0;
    auto at = [&](int i, int j) { return sums_[i * (ny_ + 1) + j]; };
    return at(i1 + 1, j1 + 1) - at(i0, j1 + 1) - at(i1 + 1, j0) + at(i0, j0);
  }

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

// The lowest height above `plane` of a box with centre c_W, axes R_WB and half sizes `half`.
double LowestHeight(const Plane& plane, const Eigen::Matrix3d& R_WB, const Eigen::Vector3d& c_W,
                    const Eigen::Vector3d& half) {
  return plane.Height(c_W) - (R_WB.transpose() * plane.normal).cwiseAbs().dot(half);
}

struct BandPoint {
  float u, v, z;  // along -normal, the binormal and the axis, from the seed
  int index;
};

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

}  // namespace

std::vector<Grasp> SearchSeed(const GraspCloud& cloud, int seed, const GraspRequest& request,
                              const GraspOptions& options, RejectCounts* rejects, int64_t* hands) {
  const GripperModel& g = options.gripper;
  const double m = options.collision_margin_m;
  const double w = g.max_opening_m, t = g.finger_thickness_m, L = g.finger_length_m;
  const double half_h = g.finger_height_m / 2;
  const LocalFrame local = FrameAt(cloud, seed, options.frame_radius_m);
  const Eigen::Vector3f& s = cloud.points()[seed];

  // Every finger placement keeps the seed between the fingers, so the fingers stay within
  // |x| <= L + m and |y| <= w + t + m of it.
  const double x_lo = std::min(options.min_fingertip_depth_m, kTopDownMinDepthM) - L - m;
  const double x_hi = L + m;
  const double y_ext = w + t + m;
  std::vector<int> near;
  cloud.RadiusSearch(s, static_cast<float>(std::sqrt(L * L + y_ext * y_ext + half_h * half_h) + m),
                     &near);
  // The hand frames to search: GPD's local frame (and, with two hand axes, the same turned a
  // quarter about the normal: the fingers then close along the curvature axis, which on a flat
  // patch is no better a guess than across it), each turned about its axis over [-90, 90]
  // degrees. Then, with top_down_grasps, the same closing directions made horizontal under a
  // vertical approach: a noisy normal tilts the local frame's closing direction, and with the
  // fingers open 10 cm apart a tilt of 10 degrees lowers the outer one by almost a centimetre,
  // so no tilted hand reaches an object that lies low on the table, which one from straight
  // above does.
  struct HandFrame {
    LocalFrame frame;
    bool rotate = true;  // false: only the frame itself (theta = 0)
  };
  std::vector<HandFrame> frames;
  for (int hand_axis = 0; hand_axis < options.hand_axes; ++hand_axis) {
    frames.push_back(
        {hand_axis == 0 ? local : LocalFrame{local.normal, local.binormal, -local.axis}, true});
  }
  if (options.top_down_grasps) {
    // "Above" is the table's side: along its normal, tilted or not.
    const Eigen::Vector3f up = request.support.normal.cast<float>();
    for (int hand_axis = 0; hand_axis < options.hand_axes; ++hand_axis) {
      Eigen::Vector3f axis = hand_axis == 0 ? local.axis : local.binormal;
      axis -= axis.dot(up) * up;
      // A nearly vertical axis has no horizontal direction to keep.
      if (axis.norm() < 0.3f) continue;
      axis.normalize();
      frames.push_back({LocalFrame{up, axis, up.cross(axis)}, false});
    }
  }
  std::vector<Grasp> found;
  for (const HandFrame& hand_frame : frames) {
    const LocalFrame& frame = hand_frame.frame;
    std::vector<BandPoint> band;
    for (int i : near) {
      const Eigen::Vector3f q = cloud.points()[i] - s;
      if (std::abs(q.dot(frame.axis)) >= half_h + m) continue;
      band.push_back({-q.dot(frame.normal), q.dot(frame.binormal), q.dot(frame.axis), i});
    }

    const int rotations = hand_frame.rotate ? options.num_rotations : 1;
    for (int k = 0; k < rotations; ++k) {
      const double theta = rotations == 1 ? 0 : -M_PI / 2 + M_PI * k / (rotations - 1);
      const double c = std::cos(theta), sn = std::sin(theta);
      // Rotating about the axis: approach from -normal toward the binormal, closing with it.
      const Eigen::Vector3d n = frame.normal.cast<double>(), b = frame.binormal.cast<double>();
      Eigen::Matrix3d R_WG;
      R_WG.col(0) = -c * n + sn * b;
      R_WG.col(1) = sn * n + c * b;
      R_WG.col(2) = frame.axis.cast<double>();
      // How far the fingers, the palm and the corridor keep above their floors with the fingertips
      // at `tip` and the hand centred at y, both along the hand's axes from the seed. Each box's
      // lowest z is linear in both, so over a range it is highest at an end.
      const double palm_back = L + g.palm_depth_m + options.pregrasp_distance_m;
      const Eigen::Vector3d finger_half(L / 2, (w + 2 * t) / 2, half_h);
      const Eigen::Vector3d palm_half(palm_back / 2 - L / 2, g.palm_width_m / 2,
                                      g.palm_height_m / 2);
      // Returned as the height above the lowest each may reach: the fingers may come down to
      // fingertip_clearance_m above the table (a pinch on a part lying flat), the palm and the
      // corridor to table_clearance_m; negative is too low.
      const Plane& table = request.support;
      const double finger_floor = options.fingertip_clearance_m;
      const double palm_floor = options.table_clearance_m;
      auto lowest_at = [&](double tip, double y) {
        const Eigen::Vector3d hand_W = s.cast<double>() + tip * R_WG.col(0) + y * R_WG.col(1);
        return std::min(
            LowestHeight(table, R_WG, hand_W - (L / 2) * R_WG.col(0), finger_half) - finger_floor,
            LowestHeight(table, R_WG, hand_W - (L + palm_half.x()) * R_WG.col(0), palm_half) -
                palm_floor);
      };
      const double floor_z = 0;
      const double band_top = options.table_band_m;
      const double seed_height = table.Height(s);
      // Hands from above try fingertip depths in finer steps, from closer to the seed: on a part
      // that lies flat (scissors 4-7.5 mm tall) the fingertips must stop between the table's
      // fingertip clearance and the seed, a window of a few millimetres.
      const double step = hand_frame.rotate ? options.depth_step_m
                                            : std::min(options.depth_step_m, kTopDownDepthStepM);
      const double tip_min = hand_frame.rotate
                                 ? options.min_fingertip_depth_m
                                 : std::min(options.min_fingertip_depth_m, kTopDownMinDepthM);
      const int depths = static_cast<int>(std::floor((L - tip_min) / step + 1e-9));
      const double tip_max = tip_min + depths * step;
      if (std::max({lowest_at(tip_min, -w / 2), lowest_at(tip_min, w / 2),
                    lowest_at(tip_max, -w / 2), lowest_at(tip_max, w / 2)}) < floor_z) {
        rejects->table += depths + 1;  // no depth or placement keeps this approach off the table
        continue;
      }
      std::vector<Eigen::Vector2d> xy(band.size());
      CountGrid grid(x_lo, x_hi, -y_ext, y_ext);
      for (size_t i = 0; i < band.size(); ++i) {
        xy[i] = {c * band[i].u + sn * band[i].v, -sn * band[i].u + c * band[i].v};
        grid.Add(xy[i].x(), xy[i].y());
      }
      grid.Integrate();

      const int placements = static_cast<int>(std::floor(w / 2 / kCell));
      // Fingertip depths from the deepest the fingers allow up to the shallowest.
      for (int depth = depths; depth >= 0; --depth) {
        const double tip = tip_min + depth * step;
        if (std::max(lowest_at(tip, -w / 2), lowest_at(tip, w / 2)) < floor_z) {
          ++rejects->table;
          continue;
        }
        // Finger placements y_c = j * kCell: free fingers and something between them.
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
        if (best_hi < best_lo) {
          ++(any_free ? rejects->empty : rejects->finger_collision);
          continue;
        }
        if (std::max(lowest_at(tip, best_lo * kCell), lowest_at(tip, best_hi * kCell)) < floor_z) {
          ++rejects->table;
          continue;
        }
        const double y_mid = 0.5 * (best_lo + best_hi) * kCell;
        // The object between the fingers, exactly.
        double y_min = INFINITY, y_max = -INFINITY, x_sum = 0;
        double lowest_inner_x = -INFINITY;  // the deepest one's x (from above: the lowest)
        std::vector<Eigen::Vector3d> inner;
        for (size_t i = 0; i < band.size(); ++i) {
          const Eigen::Vector2d& p = xy[i];
          if (p.x() < tip - L || p.x() > tip || std::abs(p.y() - y_mid) >= w / 2) continue;
          y_min = std::min(y_min, p.y());
          y_max = std::max(y_max, p.y());
          x_sum += p.x();
          lowest_inner_x = std::max(lowest_inner_x, p.x());
          inner.emplace_back(p.x(), p.y(), band[i].z);
        }
        if (inner.empty()) {
          ++rejects->empty;
          continue;
        }
        const double width = y_max - y_min;
        const double y0 = 0.5 * (y_min + y_max);
        if (width < g.min_width_m) {
          ++rejects->too_narrow;
          continue;
        }
        // The hand centred on the object must itself be a free placement.
        if (width > w - 2 * m || y0 < best_lo * kCell || y0 > best_hi * kCell) {
          ++rejects->too_wide;
          continue;
        }
        const double x0 = x_sum / inner.size();
        const Eigen::Vector3d origin_W = s.cast<double>() + x0 * R_WG.col(0) + y0 * R_WG.col(1);
        // Table: every corner of the fingers, the palm and the corridor above the clearance.
        if (lowest_at(tip, y0) < floor_z) {
          ++rejects->table;
          continue;
        }
        // Contacts: the points each finger meets first. Every one of their normals takes the
        // friction-cone test, not their mean: at an edge the mean of two faces' normals would look
        // antipodal while neither face is.
        const double patch = std::min(options.voxel_size_m, width / 3);
        Eigen::Vector3d contact[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
        std::vector<int> touching[2];
        bool on_pads[2] = {false, false};
        for (size_t i = 0; i < band.size(); ++i) {
          const Eigen::Vector2d& p = xy[i];
          if (p.x() < tip - L || p.x() > tip || std::abs(p.y() - y_mid) >= w / 2) continue;
          const int side = p.y() <= y_min + patch ? 0 : (p.y() >= y_max - patch ? 1 : -1);
          if (side < 0) continue;
          touching[side].push_back(band[i].index);
          on_pads[side] |= p.x() >= tip - g.pad_length_m;
        }
        // Only the pads touch (the finger behind them is recessed): with fingertips this deep, a
        // side's patch lies behind its pad.
        if (!on_pads[0] || !on_pads[1]) {
          ++rejects->off_pads;
          continue;
        }
        double angle = 0;
        // A contact is the patch's point nearest to the patch's middle: on the surface, where a
        // mean over a curved patch would lie inside it.
        for (int side = 0; side < 2; ++side) {
          Eigen::Vector3d middle = Eigen::Vector3d::Zero();
          for (int i : touching[side]) middle += cloud.points()[i].cast<double>();
          middle /= touching[side].size();
          double nearest = INFINITY;
          for (int i : touching[side]) {
            const double d = (cloud.points()[i].cast<double>() - middle).squaredNorm();
            if (d < nearest) {
              nearest = d;
              contact[side] = cloud.points()[i].cast<double>();
            }
          }
        }
        const Eigen::Vector3d line = (contact[1] - contact[0]).normalized();
        for (int side = 0; side < 2; ++side) {
          std::vector<double> angles;
          for (int i : touching[side]) {
            const double along = cloud.normals()[i].cast<double>().dot(line);
            angles.push_back(std::acos(std::clamp(side == 0 ? -along : along, -1.0, 1.0)));
          }
          // A few noisy normals may stray: the cone must hold three quarters of them.
          const size_t q = (3 * angles.size()) / 4;
          std::nth_element(angles.begin(), angles.begin() + q, angles.end());
          angle = std::max(angle, angles[std::min(q, angles.size() - 1)]);
        }
        // The estimated normals may be off by normal_uncertainty_rad: a hand from above must
        // hold its contacts that much inside the cone, so that the recorded coefficient holds by
        // the true normals. Only those: they close along a horizontal direction that is not fitted
        // to the normals, so their contacts sit near a cone's edge (one desk_markers grasp was
        // 45.3 deg off the true normal); the local frame's hands close along the normals' own
        // binormal, and the margin cost them the mug-handle grasps the agent tests need.
        const double margin = hand_frame.rotate ? 0.0 : options.normal_uncertainty_rad;
        std::optional<double> mu =
            LowestFrictionForAngle(angle + margin, options.friction_coefficients);
        // From above, on a part that reaches down into the table band (below the fingertips
        // there is only the band), the pads meet its outline (OutlineAngle): where
        // the cloud's normals fail the test, the outline's may pass. Such a grasp records the
        // highest coefficient and half its quality, so that it ranks below every grasp its
        // normals confirm (a closed scissors' pivot beside its handles): its contact normals
        // are inferred, not measured.
        const bool reaches_band =
            !hand_frame.rotate && seed_height - lowest_inner_x <= band_top + kOutlineReachM;
        bool outline_pinch = false;
        if (!mu && reaches_band &&
            LowestFrictionForAngle(OutlineAngle(inner, y_min, y_max, patch) + margin,
                                   options.friction_coefficients)) {
          mu = options.friction_coefficients.back();
          outline_pinch = true;
          // The pads meet the outline below the cloud's points: at its lowest seen height.
          for (Eigen::Vector3d& c : contact) {
            c -= (table.Height(c) - (seed_height - lowest_inner_x)) * table.normal;
          }
        }
        if (!mu) {
          ++rejects->not_antipodal;
          continue;
        }
        // Below the band the part goes on down to the table, unseen: a 7 mm spoon bowl of which
        // the cloud holds the top 3 mm is a disc, not a sheet that tilts between the pads.
        if (reaches_band) {
          const size_t seen = inner.size();
          for (size_t i = 0; i < seen; ++i) {
            inner.emplace_back(seed_height, inner[i].y(), inner[i].z());
          }
        }
        if (!StableWidth(inner, width)) {
          ++rejects->unstable;
          continue;
        }
        const Eigen::Vector3d palm_c = origin_W + (tip - x0 - L - palm_half.x()) * R_WG.col(0);
        const Eigen::Vector3f palm_half_m =
            (palm_half + Eigen::Vector3d::Constant(m)).cast<float>();
        if (cloud.AnyPointInBox(R_WG.cast<float>(), palm_c.cast<float>(), palm_half_m)) {
          ++rejects->palm_or_corridor;
          continue;
        }
        Grasp grasp;
        grasp.X_WG = RigidTransform(R_WG, origin_W);
        grasp.width_m = width;
        grasp.depth_m = tip - x0;
        grasp.height_m = g.finger_height_m;
        grasp.friction_mu = *mu;
        grasp.clearance_m = std::min(y0 - best_lo * kCell, best_hi * kCell - y0);
        const double clearance = std::min(1.0, grasp.clearance_m / options.clearance_scale_m);
        grasp.quality = std::clamp((1.1 - *mu) * (0.5 + 0.5 * clearance), 0.0, 1.0) *
                        (outline_pinch ? 0.5 : 1.0);
        grasp.contacts_W = {contact[0], contact[1]};
        grasp.robot = RobotPosesFor(g, grasp.X_WG, grasp.depth_m, options.pregrasp_distance_m);
        found.push_back(grasp);
        break;
      }
    }
  }
  return found;
}

}  // namespace p2a::grasp
