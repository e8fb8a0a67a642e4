#include "common/geometry/pose_conventions.h"

#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "common/util/text_numbers.h"

namespace p2a {
namespace {

// Rotation of the OpenGL camera frame G in our OpenCV camera frame C (and its own inverse).
Eigen::Matrix4d FlipYZ() { return Eigen::Vector4d(1, -1, -1, 1).asDiagonal(); }

Eigen::Matrix4d RowMajor4x4(std::span<const double> v) {
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = v[4 * r + c];
  }
  return m;
}

std::string FormatMatrix(const Eigen::Matrix4d& m) {
  std::string text;
  for (int r = 0; r < 4; ++r) {
    text += absl::StrFormat("%.9g %.9g %.9g %.9g\n", m(r, 0), m(r, 1), m(r, 2), m(r, 3));
  }
  return text;
}

}  // namespace

absl::StatusOr<CameraPose> CameraPoseFromOpenGl(const Eigen::Matrix4d& transform_matrix) {
  absl::StatusOr<RigidTransform> X_WC = RigidTransform::FromMatrix(transform_matrix * FlipYZ());
  if (!X_WC.ok()) return X_WC.status();
  return CameraPose::FromWorldFromCamera(*X_WC);
}

Eigen::Matrix4d CameraPoseToOpenGl(const CameraPose& pose) {
  return pose.X_WC().matrix() * FlipYZ();
}

absl::StatusOr<LlffCamera> LlffCameraFromRow(std::span<const double> row) {
  if (row.size() != 17 && row.size() != 15) {
    return absl::InvalidArgumentError(
        absl::StrFormat("LLFF poses_bounds row: expected 17 (or 15) numbers, got %d", row.size()));
  }
  Eigen::Matrix4d X_WC = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    const double down = row[5 * r + 0], right = row[5 * r + 1], back = row[5 * r + 2];
    X_WC(r, 0) = right;
    X_WC(r, 1) = down;
    X_WC(r, 2) = -back;
    X_WC(r, 3) = row[5 * r + 3];
  }
  absl::StatusOr<RigidTransform> pose = RigidTransform::FromMatrix(X_WC);
  if (!pose.ok()) return pose.status();
  LlffCamera camera;
  camera.pose = CameraPose::FromWorldFromCamera(*pose);
  camera.height = row[4];
  camera.width = row[9];
  camera.focal = row[14];
  if (row.size() == 17) {
    camera.near = row[15];
    camera.far = row[16];
  }
  return camera;
}

std::array<double, 17> LlffCameraToRow(const LlffCamera& camera) {
  const Eigen::Matrix3d& R = camera.pose.X_WC().rotation();
  const Eigen::Vector3d& t = camera.pose.X_WC().translation();
  const double hwf[3] = {camera.height, camera.width, camera.focal};
  std::array<double, 17> row{};
  for (int r = 0; r < 3; ++r) {
    row[5 * r + 0] = R(r, 1);
    row[5 * r + 1] = R(r, 0);
    row[5 * r + 2] = -R(r, 2);
    row[5 * r + 3] = t(r);
    row[5 * r + 4] = hwf[r];
  }
  row[15] = camera.near;
  row[16] = camera.far;
  return row;
}

absl::StatusOr<std::vector<RedwoodLogEntry>> ParseRedwoodLog(std::string_view text) {
  std::vector<RedwoodLogEntry> entries;
  std::vector<std::string_view> lines;
  for (absl::string_view line : absl::StrSplit(absl::string_view(text.data(), text.size()), '\n')) {
    if (line.find_first_not_of(" \t\r") != absl::string_view::npos) {
      lines.emplace_back(line.data(), line.size());
    }
  }
  if (lines.size() % 5 != 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "Redwood .log: expected 5 lines per frame, got %d non-empty lines", lines.size()));
  }
  for (size_t i = 0; i < lines.size(); i += 5) {
    const std::string what = absl::StrFormat("Redwood .log frame %d", i / 5);
    absl::StatusOr<std::vector<double>> header = ParseNumbers(lines[i], 3, what + " header");
    if (!header.ok()) return header.status();
    std::string matrix_text;
    for (int r = 1; r <= 4; ++r) matrix_text.append(lines[i + r]).append("\n");
    absl::StatusOr<std::vector<double>> values = ParseNumbers(matrix_text, 16, what + " matrix");
    if (!values.ok()) return values.status();
    absl::StatusOr<RigidTransform> X_WC = RigidTransform::FromMatrix(RowMajor4x4(*values));
    if (!X_WC.ok())
      return absl::InvalidArgumentError(
          absl::StrCat(std::string(what), ": ", X_WC.status().message()));
    RedwoodLogEntry entry;
    for (int k = 0; k < 3; ++k) entry.metadata[k] = static_cast<int>((*header)[k]);
    entry.pose = CameraPose::FromWorldFromCamera(*X_WC);
    entries.push_back(entry);
  }
  return entries;
}

std::string FormatRedwoodLog(const std::vector<RedwoodLogEntry>& entries) {
  std::string text;
  for (const RedwoodLogEntry& e : entries) {
    text += absl::StrFormat("%d %d %d\n", e.metadata[0], e.metadata[1], e.metadata[2]);
    text += FormatMatrix(e.pose.X_WC().matrix());
  }
  return text;
}

absl::StatusOr<CameraPose> ParsePoseTxt(std::string_view text, std::string_view what) {
  absl::StatusOr<std::vector<double>> values = ParseNumbers(text, 16, what);
  if (!values.ok()) return values.status();
  absl::StatusOr<RigidTransform> X_WC = RigidTransform::FromMatrix(RowMajor4x4(*values));
  if (!X_WC.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(std::string(what), ": ", X_WC.status().message()));
  }
  return CameraPose::FromWorldFromCamera(*X_WC);
}

std::string FormatPoseTxt(const CameraPose& pose) { return FormatMatrix(pose.X_WC().matrix()); }

}  // namespace p2a
