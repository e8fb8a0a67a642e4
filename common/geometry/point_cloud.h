// A point cloud with optional per-point normals, colours and named scalar channels (relevancy
// per prompt, confidence, ...). Points are in one frame, usually the world W.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace p2a {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;                // empty, or one per point
  std::vector<std::array<uint8_t, 3>> colors_rgb;      // empty, or one per point
  std::map<std::string, std::vector<float>> channels;  // each empty or one value per point

  size_t size() const { return points.size(); }
};

}  // namespace p2a
