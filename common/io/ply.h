// PLY files of point clouds (binary little-endian), readable by MeshLab, CloudCompare and Open3D.
// Named channels become float vertex properties of the same name.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"

namespace p2a {

// The file's bytes, for sending a cloud without writing it (the server's PointCloudReady).
absl::StatusOr<std::string> EncodePly(const PointCloud& cloud);
absl::Status WritePly(const PointCloud& cloud, const std::filesystem::path& path);
// Reads what WritePly writes (and any binary little-endian PLY with float x y z vertices).
absl::StatusOr<PointCloud> ReadPly(const std::filesystem::path& path);
// ReadPly from bytes in memory (a PointCloudReady's ply); `name` says where they came from in
// errors.
absl::StatusOr<PointCloud> DecodePly(std::string_view bytes, const std::string& name = "PLY bytes");

}  // namespace p2a
