// A uniform hash grid over a point set for fixed-radius neighbour queries (smoothing, clustering,
// k-nearest within a radius). Header-light on purpose: no PCL in widely included headers.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace p2a {

class PointGrid {
 public:
  // points must outlive the grid. cell_m is usually the query radius.
  PointGrid(const std::vector<Eigen::Vector3f>& points, float cell_m);

  // Indices of the points within radius_m of p (radius_m <= cell_m for a 27-cell search).
  void Within(const Eigen::Vector3f& p, float radius_m, std::vector<uint32_t>* out) const;

  // Up to k nearest points within max_radius_m, nearest first.
  std::vector<uint32_t> Nearest(const Eigen::Vector3f& p, int k, float max_radius_m) const;

 private:
  int64_t Key(int x, int y, int z) const;
  const std::vector<Eigen::Vector3f>& points_;
  float cell_m_;
  std::unordered_map<int64_t, std::vector<uint32_t>> cells_;
};

}  // namespace p2a
