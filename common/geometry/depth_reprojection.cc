#include "common/geometry/depth_reprojection.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_format.h"

namespace p2a {

absl::StatusOr<ReprojectionStats> ReprojectDepth(const PosedFrame& source, const PosedFrame& target,
                                                 const ReprojectionOptions& options) {
  if (source.depth.empty() || target.depth.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "depth reprojection needs depth in both frames (%s, %s)", source.id, target.id));
  }
  if (options.stride < 1) {
    return absl::InvalidArgumentError(
        absl::StrFormat("reprojection stride must be >= 1, got %d", options.stride));
  }
  const RigidTransform X_TS = target.pose.X_CW() * source.pose.X_WC();
  std::vector<double> abs_dz;
  for (int v = 0; v < source.depth.rows; v += options.stride) {
    const float* row = source.depth.ptr<float>(v);
    for (int u = 0; u < source.depth.cols; u += options.stride) {
      if (!(row[u] > 0)) continue;
      const Eigen::Vector3d p_T = X_TS * source.camera.Unproject(Eigen::Vector2d(u, v), row[u]);
      const std::optional<Eigen::Vector2d> pixel = target.camera.Project(p_T);
      if (!pixel || !target.camera.Contains(*pixel)) continue;
      const float z = target.depth.at<float>(static_cast<int>(std::lround(pixel->y())),
                                             static_cast<int>(std::lround(pixel->x())));
      if (z > 0) abs_dz.push_back(std::abs(p_T.z() - z));
    }
  }
  if (abs_dz.empty()) {
    return absl::FailedPreconditionError(absl::StrFormat(
        "no pixel of frame %s lands on valid depth of frame %s", source.id, target.id));
  }
  ReprojectionStats stats;
  stats.compared = abs_dz.size();
  std::nth_element(abs_dz.begin(), abs_dz.begin() + abs_dz.size() / 2, abs_dz.end());
  stats.median_abs_dz_m = abs_dz[abs_dz.size() / 2];
  stats.fraction_within =
      static_cast<double>(std::count_if(abs_dz.begin(), abs_dz.end(),
                                        [&](double d) { return d < options.near_threshold_m; })) /
      abs_dz.size();
  return stats;
}

}  // namespace p2a
