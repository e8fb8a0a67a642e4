#include "server/grasp/clusters.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace p2a::grasp {
namespace {

using Cell = Eigen::Matrix<int64_t, 3, 1>;

int64_t Key(const Cell& c) {
  // 21 bits per axis: cells of a centimetre cover kilometres.
  constexpr int64_t kMask = (int64_t{1} << 21) - 1;
  return ((c.x() & kMask) << 42) | ((c.y() & kMask) << 21) | (c.z() & kMask);
}

}  // namespace

std::vector<int> ConnectedComponents(const std::vector<Eigen::Vector3d>& points, double link_m) {
  std::unordered_map<int64_t, std::vector<int>> cells;
  std::vector<Cell> cell_of(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    cell_of[i] = (points[i] / link_m).array().floor().cast<int64_t>();
    cells[Key(cell_of[i])].push_back(static_cast<int>(i));
  }
  std::vector<int> component(points.size(), -1);
  std::vector<int> stack;
  int next = 0;
  const double link2 = link_m * link_m;
  for (size_t start = 0; start < points.size(); ++start) {
    if (component[start] >= 0) continue;
    component[start] = next;
    stack.assign(1, static_cast<int>(start));
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dz = -1; dz <= 1; ++dz) {
            auto it = cells.find(Key(cell_of[i] + Cell(dx, dy, dz)));
            if (it == cells.end()) continue;
            for (int j : it->second) {
              if (component[j] < 0 && (points[j] - points[i]).squaredNorm() <= link2) {
                component[j] = next;
                stack.push_back(j);
              }
            }
          }
        }
      }
    }
    ++next;
  }
  return component;
}

RelevantRegions FindRelevantRegions(const PointCloud& cloud_W, const std::vector<float>& values,
                                    const Eigen::AlignedBox3d& workspace_W, double fraction,
                                    double link_m) {
  float top = 0;
  for (size_t i = 0; i < cloud_W.size(); ++i) {
    if (workspace_W.contains(cloud_W.points[i].cast<double>())) top = std::max(top, values[i]);
  }
  RelevantRegions regions;
  if (!(top > 0)) return regions;
  std::vector<Eigen::Vector3d> points;
  for (size_t i = 0; i < cloud_W.size(); ++i) {
    const Eigen::Vector3d p = cloud_W.points[i].cast<double>();
    if (values[i] >= fraction * top && workspace_W.contains(p)) {
      regions.indices.push_back(static_cast<int>(i));
      points.push_back(p);
    }
  }
  regions.component = ConnectedComponents(points, link_m);
  for (int c : regions.component) regions.count = std::max(regions.count, c + 1);
  return regions;
}

}  // namespace p2a::grasp
