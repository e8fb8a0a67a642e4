// The four solid primitives scenes are built from (box, cylinder, capsule, sphere), in their own
// frame: analytic ray intersection, signed distance, bounds, area and uniform surface sampling.
// Cylinders and capsules have their axis along z; every shape is centred on its origin.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace p2a::sim {

enum class ShapeKind { kBox, kCylinder, kCapsule, kSphere };

struct Shape {
  ShapeKind kind = ShapeKind::kSphere;
  Eigen::Vector3d half_size = Eigen::Vector3d::Zero();  // box only
  double radius = 0;                                    // cylinder, capsule, sphere
  double half_length = 0;  // cylinder: half its length; capsule: half the segment between caps

  static Shape Box(const Eigen::Vector3d& size);
  static Shape Cylinder(double radius, double length);
  static Shape Capsule(double radius, double length);
  static Shape Sphere(double radius);
};

struct RayHit {
  double t = 0;  // ray parameter: the hit is origin + t * direction
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // outward unit normal, shape frame
};

// The first hit of origin + t * direction with t in (t_min, t_max); direction need not be unit
// length. A ray starting inside the solid hits its surface on the way out.
bool IntersectRay(const Shape& shape, const Eigen::Vector3d& origin,
                  const Eigen::Vector3d& direction, double t_min, double t_max, RayHit* hit);

// Negative inside, zero on the surface, positive outside; its magnitude is the distance to the
// surface (exact for all four shapes).
double SignedDistance(const Shape& shape, const Eigen::Vector3d& p);

Eigen::AlignedBox3d LocalBounds(const Shape& shape);
double SurfaceArea(const Shape& shape);

// A point uniformly distributed on the surface for u0, u1, u2 uniform in [0, 1).
Eigen::Vector3d SampleSurface(const Shape& shape, double u0, double u1, double u2);

}  // namespace p2a::sim
