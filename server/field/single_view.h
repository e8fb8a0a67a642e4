// The paper's single-view baseline, MLLM*: one view's answer unprojected with its depth.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "server/field/answer.h"

namespace p2a {

// The first answered point of `view` unprojected with the median valid depth in a
// (2 * half_window + 1)^2 window around it; nullopt for "not in image" or no valid depth there.
std::optional<Eigen::Vector3d> UnprojectSingleView(const ViewAnswer& view, int half_window = 2);

}  // namespace p2a
