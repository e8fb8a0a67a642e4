// An oriented plane n . p + d = 0 with unit normal n: the support surface (a table top) that the
// grasp and place stages keep the hand above, whether it is horizontal in W or not.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace p2a {

struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, pointing to the side objects are on
  double offset = 0;                                  // d: the plane holds every p with n.p = -d

  // The plane through `point` with (normalised) `normal`.
  static Plane Through(const Eigen::Vector3d& point, const Eigen::Vector3d& normal) {
    const Eigen::Vector3d n = normal.normalized();
    return {n, -n.dot(point)};
  }
  // The horizontal plane z = height.
  static Plane Horizontal(double height) { return {Eigen::Vector3d::UnitZ(), -height}; }

  // Signed distance of p to the plane: positive on the normal's side ("height above the table").
  double Height(const Eigen::Vector3d& p) const { return normal.dot(p) + offset; }
  float Height(const Eigen::Vector3f& p) const {
    return static_cast<float>(normal.dot(p.cast<double>()) + offset);
  }
  // The foot of the perpendicular from p.
  Eigen::Vector3d Project(const Eigen::Vector3d& p) const { return p - Height(p) * normal; }
  // z of the plane's point at (x, y) of W (normal.z() != 0).
  double ZAt(double x, double y) const {
    return -(normal.x() * x + normal.y() * y + offset) / normal.z();
  }
  // Angle between the normal and W's +z, radians.
  double TiltRad() const { return std::acos(std::clamp(normal.z(), -1.0, 1.0)); }
};

}  // namespace p2a
