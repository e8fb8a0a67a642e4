#include "common/geometry/point_grid.h"

#include <algorithm>
#include <cmath>

namespace p2a {

PointGrid::PointGrid(const std::vector<Eigen::Vector3f>& points, float cell_m)
    : points_(points), cell_m_(cell_m) {
  cells_.reserve(points.size() / 4 + 1);
  for (uint32_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    cells_[Key(static_cast<int>(std::floor(p.x() / cell_m_)),
               static_cast<int>(std::floor(p.y() / cell_m_)),
               static_cast<int>(std::floor(p.z() / cell_m_)))]
        .push_back(i);
  }
}

int64_t PointGrid::Key(int x, int y, int z) const {
  // 21 bits per axis: +-1e6 cells, kilometres at millimetre cells.
  const int64_t mask = (int64_t{1} << 21) - 1;
  return ((x & mask) << 42) | ((y & mask) << 21) | (z & mask);
}

void PointGrid::Within(const Eigen::Vector3f& p, float radius_m, std::vector<uint32_t>* out) const {
  out->clear();
  const int span = static_cast<int>(std::ceil(radius_m / cell_m_));
  const int cx = static_cast<int>(std::floor(p.x() / cell_m_));
  const int cy = static_cast<int>(std::floor(p.y() / cell_m_));
  const int cz = static_cast<int>(std::floor(p.z() / cell_m_));
  const float r2 = radius_m * radius_m;
  for (int z = cz - span; z <= cz + span; ++z) {
    for (int y = cy - span; y <= cy + span; ++y) {
      for (int x = cx - span; x <= cx + span; ++x) {
        const auto it = cells_.find(Key(x, y, z));
        if (it == cells_.end()) continue;
        for (uint32_t i : it->second) {
          if ((points_[i] - p).squaredNorm() <= r2) out->push_back(i);
        }
      }
    }
  }
}

std::vector<uint32_t> PointGrid::Nearest(const Eigen::Vector3f& p, int k,
                                         float max_radius_m) const {
  std::vector<uint32_t> candidates;
  Within(p, max_radius_m, &candidates);
  const auto closer = [&](uint32_t a, uint32_t b) {
    return (points_[a] - p).squaredNorm() < (points_[b] - p).squaredNorm();
  };
  if (static_cast<int>(candidates.size()) > k) {
    std::partial_sort(candidates.begin(), candidates.begin() + k, candidates.end(), closer);
    candidates.resize(k);
  } else {
    std::sort(candidates.begin(), candidates.end(), closer);
  }
  return candidates;
}

}  // namespace p2a
