#include "server/grasp/grasp.h"

#include <algorithm>
#include <cmath>

namespace p2a::grasp {

std::array<float, 17> ToGraspnetArray(const Grasp& grasp, int object_id) {
  std::array<float, 17> row;
  row[0] = static_cast<float>(grasp.quality);
  row[1] = static_cast<float>(grasp.width_m);
  row[2] = static_cast<float>(grasp.height_m);
  row[3] = static_cast<float>(grasp.depth_m);
  const Eigen::Matrix3d& R = grasp.X_WG.rotation();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) row[4 + 3 * r + c] = static_cast<float>(R(r, c));
  }
  for (int i = 0; i < 3; ++i) row[13 + i] = static_cast<float>(grasp.X_WG.translation()[i]);
  row[16] = static_cast<float>(object_id);
  return row;
}

std::optional<double> LowestFrictionInCone(const Eigen::Vector3d& contact_a,
                                           const Eigen::Vector3d& normal_a,
                                           const Eigen::Vector3d& contact_b,
                                           const Eigen::Vector3d& normal_b,
                                           const std::vector<double>& coefficients) {
  const Eigen::Vector3d line = contact_b - contact_a;
  if (line.norm() < 1e-9 || normal_a.norm() < 1e-9 || normal_b.norm() < 1e-9) return std::nullopt;
  const Eigen::Vector3d d = line.normalized();
  // Finger a pushes along +d, so its contact's outward normal must point along -d; b's along +d.
  const double cos_a = std::clamp(-normal_a.normalized().dot(d), -1.0, 1.0);
  const double cos_b = std::clamp(normal_b.normalized().dot(d), -1.0, 1.0);
  return LowestFrictionForAngle(std::max(std::acos(cos_a), std::acos(cos_b)), coefficients);
}

std::optional<double> LowestFrictionForAngle(double angle_rad,
                                             const std::vector<double>& coefficients) {
  for (double mu : coefficients) {
    if (angle_rad <= std::atan(mu)) return mu;
  }
  return std::nullopt;
}

double GripperAngle(const Eigen::Matrix3d& R_WG1, const Eigen::Matrix3d& R_WG2) {
  auto angle = [](const Eigen::Matrix3d& R) {
    return std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0));
  };
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();  // half turn about x
  const Eigen::Matrix3d R_12 = R_WG1.transpose() * R_WG2;
  return std::min(angle(R_12), angle(R_12 * flip));
}

std::vector<Grasp> SuppressNonMaxima(const std::vector<Grasp>& grasps, double distance_m,
                                     double angle_rad) {
  std::vector<Grasp> kept;
  for (const Grasp& g : grasps) {
    bool suppressed = false;
    for (const Grasp& k : kept) {
      if ((g.X_WG.translation() - k.X_WG.translation()).norm() < distance_m &&
          GripperAngle(g.X_WG.rotation(), k.X_WG.rotation()) < angle_rad) {
        suppressed = true;
        break;
      }
    }
    if (!suppressed) kept.push_back(g);
  }
  return kept;
}

}  // namespace p2a::grasp
