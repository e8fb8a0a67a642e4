#include "sim/primitives.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sim/random.h"

namespace p2a::sim {
namespace {

using Eigen::Vector3d;

std::vector<Shape> AllShapes() {
  return {Shape::Box(Vector3d(0.1, 0.06, 0.03)), Shape::Cylinder(0.04, 0.1),
          Shape::Capsule(0.02, 0.08), Shape::Sphere(0.05)};
}

Vector3d RandomDirection(Rng* rng) {
  const double z = 2 * rng->Uniform() - 1, phi = 2 * M_PI * rng->Uniform();
  const double rho = std::sqrt(1 - z * z);
  return Vector3d(rho * std::cos(phi), rho * std::sin(phi), z);
}

// Every hit lies on the surface (signed distance 0), its normal is the distance's gradient, and
// nothing along the ray before it is inside the solid.
TEST(PrimitivesTest, RayHitsAgreeWithSignedDistance) {
  Rng rng(7);
  for (const Shape& shape : AllShapes()) {
    int hits = 0;
    for (int i = 0; i < 2000; ++i) {
      const Vector3d origin = 0.3 * RandomDirection(&rng);
      // Aim near the shape, with a non-unit direction: the renderer's rays have z = 1.
      const Vector3d aim =
          0.04 * Vector3d(rng.Uniform() - 0.5, rng.Uniform() - 0.5, rng.Uniform() - 0.5);
      const Vector3d direction = 1.7 * (aim - origin);
      RayHit hit;
      if (!IntersectRay(shape, origin, direction, 0, 1e9, &hit)) continue;
      ++hits;
      const Vector3d p = origin + hit.t * direction;
      EXPECT_NEAR(SignedDistance(shape, p), 0, 1e-9);
      EXPECT_NEAR(hit.normal.norm(), 1, 1e-9);
      const double e = 1e-7;
      Vector3d gradient;
      for (int a = 0; a < 3; ++a) {
        Vector3d d = Vector3d::Zero();
        d[a] = e;
        gradient[a] = (SignedDistance(shape, p + d) - SignedDistance(shape, p - d)) / (2 * e);
      }
      // The gradient is undefined on edges; skip points within 0.1 mm of one.
      if (std::abs(gradient.norm() - 1) < 1e-3) {
        EXPECT_GT(hit.normal.dot(gradient), 0.999);
      }
      for (double s : {0.1, 0.5, 0.9, 0.99}) {
        EXPECT_GT(SignedDistance(shape, origin + s * hit.t * direction), -1e-12);
      }
    }
    EXPECT_GT(hits, 1000) << static_cast<int>(shape.kind);
  }
}

TEST(PrimitivesTest, RayFromInsideHitsOnTheWayOut) {
  for (const Shape& shape : AllShapes()) {
    RayHit hit;
    ASSERT_TRUE(IntersectRay(shape, Vector3d::Zero(), Vector3d(0.3, 0.2, 0.1), 0, 1e9, &hit));
    EXPECT_NEAR(SignedDistance(shape, hit.t * Vector3d(0.3, 0.2, 0.1)), 0, 1e-9);
  }
}

TEST(PrimitivesTest, MissesAndRangeLimits) {
  const Shape sphere = Shape::Sphere(0.05);
  RayHit hit;
  EXPECT_FALSE(IntersectRay(sphere, Vector3d(1, 0.06, 0), Vector3d(-1, 0, 0), 0, 1e9, &hit));
  ASSERT_TRUE(IntersectRay(sphere, Vector3d(1, 0, 0), Vector3d(-1, 0, 0), 0, 1e9, &hit));
  EXPECT_NEAR(hit.t, 0.95, 1e-12);
  EXPECT_FALSE(IntersectRay(sphere, Vector3d(1, 0, 0), Vector3d(-1, 0, 0), 0, 0.9, &hit));
}

TEST(PrimitivesTest, SamplesLieOnTheSurfaceAndInsideTheBounds) {
  Rng rng(3);
  for (const Shape& shape : AllShapes()) {
    const Eigen::AlignedBox3d bounds = LocalBounds(shape);
    for (int i = 0; i < 1000; ++i) {
      const Vector3d p = SampleSurface(shape, rng.Uniform(), rng.Uniform(), rng.Uniform());
      EXPECT_NEAR(SignedDistance(shape, p), 0, 1e-12);
      EXPECT_TRUE(bounds.contains(p));
    }
  }
}

TEST(PrimitivesTest, SurfaceAreas) {
  EXPECT_NEAR(SurfaceArea(Shape::Box(Vector3d(1, 2, 3))), 22, 1e-12);
  EXPECT_NEAR(SurfaceArea(Shape::Sphere(1)), 4 * M_PI, 1e-12);
  EXPECT_NEAR(SurfaceArea(Shape::Cylinder(1, 2)), 6 * M_PI, 1e-12);
  EXPECT_NEAR(SurfaceArea(Shape::Capsule(1, 2)), 8 * M_PI, 1e-12);
}

}  // namespace
}  // namespace p2a::sim
