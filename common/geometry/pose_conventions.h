// Converters between our camera poses (X_WC, OpenCV axes) and the conventions of other tools.
// This is the one place that knows about them; every converter has a round-trip test.
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"

namespace p2a {

// OpenGL / nerfstudio / Blender `transform_matrix`: camera-to-world, camera looking along -z with
// y up. Ours looks along +z with y down: the two differ by a flip of the camera's y and z axes.
absl::StatusOr<CameraPose> CameraPoseFromOpenGl(const Eigen::Matrix4d& transform_matrix);
Eigen::Matrix4d CameraPoseToOpenGl(const CameraPose& pose);

// One row of LLFF's poses_bounds.npy: a row-major 3x5 [R | t | (height, width, focal)] whose
// camera-to-world rotation columns are (down, right, backwards), then the near and far bounds.
struct LlffCamera {
  CameraPose pose;
  double height = 0, width = 0, focal = 0;
  double near = 0, far = 0;
};
absl::StatusOr<LlffCamera> LlffCameraFromRow(std::span<const double> row);
std::array<double, 17> LlffCameraToRow(const LlffCamera& camera);

// Redwood / Open3D `.log` trajectory: per frame a line of three integers (metadata, usually
// "id id frame") and a 4x4 camera-to-world matrix in OpenCV axes.
struct RedwoodLogEntry {
  std::array<int, 3> metadata = {0, 0, 0};
  CameraPose pose;
};
absl::StatusOr<std::vector<RedwoodLogEntry>> ParseRedwoodLog(std::string_view text);
std::string FormatRedwoodLog(const std::vector<RedwoodLogEntry>& entries);

// tsdf-fusion `frame-XXXXXX.pose.txt`: one 4x4 camera-to-world matrix in OpenCV axes, as text.
// `what` names the source in errors.
absl::StatusOr<CameraPose> ParsePoseTxt(std::string_view text, std::string_view what);
std::string FormatPoseTxt(const CameraPose& pose);

}  // namespace p2a
