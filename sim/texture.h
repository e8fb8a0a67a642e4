// Procedural surface colour: wood, cloth, stripes, printing and noise patterns evaluated at a
// point of a primitive in its own frame, so that the pattern moves with the object and looks the
// same from every view (what multi-view reconstruction needs).
#pragma once

#include <Eigen/Core>

#include "sim/primitives.h"
#include "sim/scene_model.h"

namespace p2a::sim {

// RGB albedo in [0, 1] at p (shape frame) on the surface with outward normal n (shape frame).
Eigen::Vector3d SurfaceAlbedo(const SurfaceStyle& style, const Shape& shape,
                              const Eigen::Vector3d& p, const Eigen::Vector3d& n);

}  // namespace p2a::sim
