// Checks the grasp tests share: a returned grasp against the cloud it came from, the table and
// the gripper, computed here from the gripper's geometry and not by the generator's code.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "common/geometry/plane.h"
#include "common/geometry/point_cloud.h"
#include "server/grasp/grasp.h"
#include "server/grasp/grasp_generator.h"
#include "sim/scenario.h"

namespace p2a::grasp::testing {

// A library scene scanned with 10 noisy views and fused, once per test program.
struct ScannedScene {
  sim::Scenario scenario;
  PointCloud cloud;
  std::vector<Eigen::Vector3d> viewpoints_W;
};
const ScannedScene& Scan(const std::string& name);
// The same for any scenario, uncached.
ScannedScene ScanScenario(const sim::Scenario& scenario);

// Where the open hand of `grasp` is: the two fingers, and the palm with its approach corridor
// (the palm swept back by the pre-grasp distance), as boxes in G.
struct HandBox {
  Eigen::Vector3d center_G, half;
};
std::vector<HandBox> HandBoxes(const Grasp& grasp, const GraspOptions& options);

// The grasp is collision-free with the cloud's points above the table band (boxes shrunk by
// tolerance_m, the down-sampling error), its hand stays above the table (`support`), and its
// width is within the opening.
::testing::AssertionResult IsCollisionFree(const Grasp& grasp, const PointCloud& cloud_W,
                                           const GraspOptions& options, const Plane& support,
                                           double tolerance_m);

// The true surface's outward normals at a point: one on a face; at an edge or a corner those of
// the faces that meet there, whose normal cone (the directions between them) holds the
// contact's normal.
using NormalCone = std::function<std::vector<Eigen::Vector3d>(const Eigen::Vector3d&)>;

// The friction-cone test at both contacts, at the highest coefficient of options: some normal
// of each contact's normal cone lies within the friction angle of the line between them.
::testing::AssertionResult IsAntipodal(const Grasp& grasp, const NormalCone& normals,
                                       const GraspOptions& options);

}  // namespace p2a::grasp::testing
