// Synthetic clouds and views that the answer tests share (FindAnswer's and the grounding
// method's): flat patches of constant relevancy, views whose MLLM answer lies at a chosen point.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "common/geometry/point_cloud.h"
#include "server/field/answer.h"

namespace p2a::testing {

// A flat patch of points 4 mm apart on z = centre.z around centre, with constant relevancy in
// "relevancy_0".
void AddPatch(PointCloud* cloud, Eigen::Vector3f centre, float half_m, float relevancy);

// A 640x360 view from `eye` looking at the origin whose answer lies offset_px right of answer_W.
ViewAnswer View(Eigen::Vector3d eye, const Eigen::Vector3f& answer_W, double offset_px);

// Where the methods part ways: above a table, part A (relevancy 0.6, 2 cm square) holds one point
// of 1.0, the raw argmax; part B (0.7, 4 cm square) is the smoothed argmax, and the three views
// all point at B's middle. A's 36 points are under half of a 2 cm ball's on the table (81).
struct SpikeScene {
  Eigen::Vector3f part_a = Eigen::Vector3f(0.05f, 0.02f, 0.05f);
  Eigen::Vector3f part_b = Eigen::Vector3f(-0.06f, -0.05f, 0.05f);
  PointCloud cloud;
  size_t spike = 0;  // A's point of 1.0
  std::vector<ViewAnswer> views;
};
SpikeScene MakeSpikeScene();

}  // namespace p2a::testing
