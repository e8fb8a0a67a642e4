#include "sim/primitives.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace p2a::sim {
namespace {

using Eigen::Vector3d;

// Smallest root of a t^2 + 2 b t + c = 0 inside (t_min, t_max), either root allowed.
bool SolveQuadratic(double a, double b, double c, double t_min, double t_max, double* t) {
  if (a <= 0) return false;
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  const double t0 = (-b - s) / a;
  const double t1 = (-b + s) / a;
  if (t0 > t_min && t0 < t_max) {
    *t = t0;
    return true;
  }
  if (t1 > t_min && t1 < t_max) {
    *t = t1;
    return true;
  }
  return false;
}

bool IntersectSphereAt(const Vector3d& center, double radius, const Vector3d& o, const Vector3d& d,
                       double t_min, double t_max, RayHit* hit) {
  const Vector3d oc = o - center;
  double t;
  if (!SolveQuadratic(d.dot(d), oc.dot(d), oc.dot(oc) - radius * radius, t_min, t_max, &t)) {
    return false;
  }
  hit->t = t;
  hit->normal = (oc + t * d) / radius;
  return true;
}

bool IntersectBox(const Shape& s, const Vector3d& o, const Vector3d& d, double t_min, double t_max,
                  RayHit* hit) {
  double t_near = -std::numeric_limits<double>::infinity();
  double t_far = std::numeric_limits<double>::infinity();
  int near_axis = 0, far_axis = 0;
  for (int i = 0; i < 3; ++i) {
    const double h = s.half_size[i];
    if (d[i] == 0) {
      if (o[i] < -h || o[i] > h) return false;
      continue;
    }
    double t0 = (-h - o[i]) / d[i];
    double t1 = (h - o[i]) / d[i];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_near) {
      t_near = t0;
      near_axis = i;
    }
    if (t1 < t_far) {
      t_far = t1;
      far_axis = i;
    }
  }
  if (t_near > t_far) return false;
  int axis;
  if (t_near > t_min && t_near < t_max) {
    hit->t = t_near;
    axis = near_axis;
  } else if (t_far > t_min && t_far < t_max) {
    hit->t = t_far;
    axis = far_axis;
  } else {
    return false;
  }
  const Vector3d p = o + hit->t * d;
  hit->normal = Vector3d::Zero();
  hit->normal[axis] = p[axis] > 0 ? 1 : -1;
  return true;
}

// Infinite cylinder around z clipped to |z| <= h, without caps.
bool IntersectTube(double r, double h, const Vector3d& o, const Vector3d& d, double t_min,
                   double t_max, RayHit* hit) {
  const double a = d.x() * d.x() + d.y() * d.y();
  const double b = o.x() * d.x() + o.y() * d.y();
  const double c = o.x() * o.x() + o.y() * o.y() - r * r;
  if (a <= 0) return false;
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  for (double t : {(-b - s) / a, (-b + s) / a}) {
    if (t <= t_min || t >= t_max) continue;
    const Vector3d p = o + t * d;
    if (std::abs(p.z()) > h) continue;
    hit->t = t;
    hit->normal = Vector3d(p.x() / r, p.y() / r, 0);
    return true;
  }
  return false;
}

bool IntersectCylinder(const Shape& s, const Vector3d& o, const Vector3d& d, double t_min,
                       double t_max, RayHit* hit) {
  bool found = false;
  RayHit best;
  best.t = t_max;
  RayHit h;
  if (IntersectTube(s.radius, s.half_length, o, d, t_min, best.t, &h)) {
    best = h;
    found = true;
  }
  if (d.z() != 0) {
    for (double zc : {-s.half_length, s.half_length}) {
      const double t = (zc - o.z()) / d.z();
      if (t <= t_min || t >= best.t) continue;
      const Vector3d p = o + t * d;
      if (p.x() * p.x() + p.y() * p.y() > s.radius * s.radius) continue;
      best.t = t;
      best.normal = Vector3d(0, 0, zc > 0 ? 1 : -1);
      found = true;
    }
  }
  if (found) *hit = best;
  return found;
}

bool IntersectCapsule(const Shape& s, const Vector3d& o, const Vector3d& d, double t_min,
                      double t_max, RayHit* hit) {
  bool found = false;
  RayHit best;
  best.t = t_max;
  RayHit h;
  if (IntersectTube(s.radius, s.half_length, o, d, t_min, best.t, &h)) {
    best = h;
    found = true;
  }
  for (double zc : {-s.half_length, s.half_length}) {
    if (!IntersectSphereAt(Vector3d(0, 0, zc), s.radius, o, d, t_min, best.t, &h)) continue;
    // Only the outer hemisphere belongs to the surface; the inner one lies inside the tube.
    const double z = o.z() + h.t * d.z();
    if ((zc > 0 && z < zc) || (zc < 0 && z > zc)) continue;
    best = h;
    found = true;
  }
  if (found) *hit = best;
  return found;
}

}  // namespace

Shape Shape::Box(const Eigen::Vector3d& size) {
  Shape s;
  s.kind = ShapeKind::kBox;
  s.half_size = 0.5 * size;
  return s;
}

Shape Shape::Cylinder(double radius, double length) {
  Shape s;
  s.kind = ShapeKind::kCylinder;
  s.radius = radius;
  s.half_length = 0.5 * length;
  return s;
}

Shape Shape::Capsule(double radius, double length) {
  Shape s;
  s.kind = ShapeKind::kCapsule;
  s.radius = radius;
  s.half_length = 0.5 * length;
  return s;
}

Shape Shape::Sphere(double radius) {
  Shape s;
  s.kind = ShapeKind::kSphere;
  s.radius = radius;
  return s;
}

bool IntersectRay(const Shape& shape, const Vector3d& origin, const Vector3d& direction,
                  double t_min, double t_max, RayHit* hit) {
  switch (shape.kind) {
    case ShapeKind::kBox:
      return IntersectBox(shape, origin, direction, t_min, t_max, hit);
    case ShapeKind::kCylinder:
      return IntersectCylinder(shape, origin, direction, t_min, t_max, hit);
    case ShapeKind::kCapsule:
      return IntersectCapsule(shape, origin, direction, t_min, t_max, hit);
    case ShapeKind::kSphere:
      return IntersectSphereAt(Vector3d::Zero(), shape.radius, origin, direction, t_min, t_max,
                               hit);
  }
  return false;
}

double SignedDistance(const Shape& shape, const Vector3d& p) {
  switch (shape.kind) {
    case ShapeKind::kBox: {
      const Vector3d q = p.cwiseAbs() - shape.half_size;
      return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    }
    case ShapeKind::kCylinder: {
      const Eigen::Vector2d q(std::hypot(p.x(), p.y()) - shape.radius,
                              std::abs(p.z()) - shape.half_length);
      return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
    }
    case ShapeKind::kCapsule: {
      const double z = std::clamp(p.z(), -shape.half_length, shape.half_length);
      return (p - Vector3d(0, 0, z)).norm() - shape.radius;
    }
    case ShapeKind::kSphere:
      return p.norm() - shape.radius;
  }
  return 0;
}

Eigen::AlignedBox3d LocalBounds(const Shape& shape) {
  Vector3d h = Vector3d::Zero();
  switch (shape.kind) {
    case ShapeKind::kBox:
      h = shape.half_size;
      break;
    case ShapeKind::kCylinder:
      h = Vector3d(shape.radius, shape.radius, shape.half_length);
      break;
    case ShapeKind::kCapsule:
      h = Vector3d(shape.radius, shape.radius, shape.half_length + shape.radius);
      break;
    case ShapeKind::kSphere:
      h = Vector3d::Constant(shape.radius);
      break;
  }
  return Eigen::AlignedBox3d(-h, h);
}

double SurfaceArea(const Shape& shape) {
  const double r = shape.radius;
  switch (shape.kind) {
    case ShapeKind::kBox: {
      const Vector3d s = 2 * shape.half_size;
      return 2 * (s.x() * s.y() + s.y() * s.z() + s.z() * s.x());
    }
    case ShapeKind::kCylinder:
      return 2 * M_PI * r * (2 * shape.half_length) + 2 * M_PI * r * r;
    case ShapeKind::kCapsule:
      return 2 * M_PI * r * (2 * shape.half_length) + 4 * M_PI * r * r;
    case ShapeKind::kSphere:
      return 4 * M_PI * r * r;
  }
  return 0;
}

namespace {

// Uniform on the unit sphere.
Vector3d UnitSphere(double u0, double u1) {
  const double z = 1 - 2 * u0;
  const double rho = std::sqrt(std::max(0.0, 1 - z * z));
  const double phi = 2 * M_PI * u1;
  return Vector3d(rho * std::cos(phi), rho * std::sin(phi), z);
}

}  // namespace

Vector3d SampleSurface(const Shape& shape, double u0, double u1, double u2) {
  const double r = shape.radius;
  const double h = shape.half_length;
  switch (shape.kind) {
    case ShapeKind::kBox: {
      const Vector3d s = 2 * shape.half_size;
      const double areas[3] = {s.y() * s.z(), s.z() * s.x(),
                               s.x() * s.y()};  // faces normal to x,y,z
      double pick = u0 * (areas[0] + areas[1] + areas[2]);
      int axis = 0;
      while (axis < 2 && pick >= areas[axis]) pick -= areas[axis++];
      // Reuse the remainder of u0 for the side: which of the two opposite faces.
      const bool positive = pick < 0.5 * areas[axis];
      Vector3d p;
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      p[axis] = positive ? shape.half_size[axis] : -shape.half_size[axis];
      p[a1] = (2 * u1 - 1) * shape.half_size[a1];
      p[a2] = (2 * u2 - 1) * shape.half_size[a2];
      return p;
    }
    case ShapeKind::kCylinder: {
      const double side = 2 * M_PI * r * 2 * h, cap = M_PI * r * r;
      const double pick = u0 * (side + 2 * cap);
      const double phi = 2 * M_PI * u1;
      if (pick < side) return Vector3d(r * std::cos(phi), r * std::sin(phi), (2 * u2 - 1) * h);
      const double rho = r * std::sqrt(u2);
      return Vector3d(rho * std::cos(phi), rho * std::sin(phi), pick < side + cap ? h : -h);
    }
    case ShapeKind::kCapsule: {
      const double side = 2 * M_PI * r * 2 * h, caps = 4 * M_PI * r * r;
      const double pick = u0 * (side + caps);
      if (pick < side) {
        const double phi = 2 * M_PI * u1;
        return Vector3d(r * std::cos(phi), r * std::sin(phi), (2 * u2 - 1) * h);
      }
      const Vector3d n = UnitSphere(u1, u2);
      return r * n + Vector3d(0, 0, n.z() >= 0 ? h : -h);
    }
    case ShapeKind::kSphere:
      return r * UnitSphere(u1, u2);
  }
  return Vector3d::Zero();
}

}  // namespace p2a::sim
