#include "server/field/single_view.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace p2a {

std::optional<Eigen::Vector3d> UnprojectSingleView(const ViewAnswer& view, int half_window) {
  if (view.points_normalized.empty() || view.depth.empty()) return std::nullopt;
  const Eigen::Vector2d pixel = view.camera.FromNormalized(view.points_normalized.front());
  const int cu = static_cast<int>(std::lround(pixel.x())),
            cv = static_cast<int>(std::lround(pixel.y()));
  std::vector<float> depths;
  for (int v = std::max(0, cv - half_window); v <= std::min(view.depth.rows - 1, cv + half_window);
       ++v) {
    for (int u = std::max(0, cu - half_window);
         u <= std::min(view.depth.cols - 1, cu + half_window); ++u) {
      const float d = view.depth.at<float>(v, u);
      if (d > 0) depths.push_back(d);
    }
  }
  if (depths.empty()) return std::nullopt;
  std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
  return view.pose.CameraToWorld(view.camera.Unproject(pixel, depths[depths.size() / 2]));
}

}  // namespace p2a
