#include "server/pipeline/frame_check.h"

#include <cmath>
#include <cstdint>

#include "absl/strings/str_format.h"
#include "common/io/image_codec.h"
#include "proto/api_convert.h"

namespace p2a::server {
namespace {

namespace v1 = point2act::v1;

bool NeedsDepth(v1::GroundingMode mode) {
  return mode == v1::GROUNDING_MODE_RGBD || mode == v1::GROUNDING_MODE_SINGLE_VIEW;
}

// A frame no larger than its session was admitted for: a frame's own intrinsics must not carry
// it past the memory the scheduler reserved from the config's.
absl::Status CheckAdmittedSize(int width, int height, const SessionSettings& settings,
                               const ServerLimits& limits) {
  const int64_t admitted = AdmittedFramePixels(settings, limits);
  if (int64_t{width} * height <= admitted) return absl::OkStatus();
  const std::string admitted_as =
      settings.camera ? absl::StrFormat("config.intrinsics' %dx%d", settings.camera->width(),
                                        settings.camera->height())
                      : absl::StrFormat("the server's largest image, %dx%d", limits.max_image_width,
                                        limits.max_image_height);
  return absl::InvalidArgumentError(absl::StrFormat(
      "frame.color: %dx%d is %d pixels, more than the %d (%s) the session was admitted for; "
      "set config.intrinsics to the largest camera",
      width, height, int64_t{width} * height, admitted, admitted_as));
}

}  // namespace

absl::StatusOr<CheckedFrame> CheckFrame(const v1::Frame& frame, const SessionSettings& settings,
                                        const ServerLimits& limits) {
  CheckedFrame out;
  if (frame.index() < 0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame.index: %d is negative", frame.index()));
  }
  out.index = frame.index();

  const std::string& color = frame.color();
  if (color.empty())
    return absl::InvalidArgumentError("frame.color: empty; send JPEG or PNG bytes");
  const std::optional<std::pair<int, int>> size = ImageSizeFromHeader(color);
  if (!size) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame.color: %d bytes that are not a JPEG or PNG image", color.size()));
  }
  const auto [width, height] = *size;
  if (width < 1 || height < 1 || width > limits.max_image_width ||
      height > limits.max_image_height) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame.color: %dx%d, the server takes 1x1 to %dx%d", width, height,
                        limits.max_image_width, limits.max_image_height));
  }
  if (absl::Status st = CheckAdmittedSize(width, height, settings, limits); !st.ok()) return st;

  if (frame.has_intrinsics()) {
    absl::StatusOr<PinholeCamera> camera = CameraFromProto(frame.intrinsics(), "frame.intrinsics");
    if (!camera.ok()) return camera.status();
    out.frame.camera = *camera;
  } else if (settings.camera) {
    out.frame.camera = *settings.camera;
  } else {
    return absl::InvalidArgumentError(
        "frame.intrinsics: unset, and the session's config.intrinsics is unset too");
  }
  const std::string camera_field =
      frame.has_intrinsics() ? "frame.intrinsics" : "config.intrinsics";
  if (out.frame.camera.width() != width || out.frame.camera.height() != height) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame.color: %dx%d, but %s are for %dx%d", width, height, camera_field,
                        out.frame.camera.width(), out.frame.camera.height()));
  }

  if (!frame.has_x_wc()) return absl::InvalidArgumentError("frame.X_WC: unset; the camera's pose");
  absl::StatusOr<RigidTransform> X_WC = PoseFromProto(frame.x_wc(), "frame.X_WC");
  if (!X_WC.ok()) return X_WC.status();
  out.frame.pose = CameraPose::FromWorldFromCamera(*X_WC);

  if (!std::isfinite(frame.capture_time_s())) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame.capture_time_s: %g is not finite", frame.capture_time_s()));
  }
  out.frame.timestamp_s = frame.capture_time_s();

  absl::StatusOr<cv::Mat> decoded = DecodeColor(color);
  if (!decoded.ok()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "frame.color: %d bytes that do not decode (%s)", color.size(), decoded.status().message()));
  }
  if (decoded->cols != width || decoded->rows != height) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame.color: decodes to %dx%d, its header says %dx%d", decoded->cols,
                        decoded->rows, width, height));
  }
  out.frame.color = *std::move(decoded);

  if (frame.has_depth()) {
    const v1::DepthImage& depth = frame.depth();
    const double scale = depth.metres_per_unit();
    if (!(scale > 0 && scale <= 1)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "frame.depth.metres_per_unit: %g; give the depth scale in (0, 1], e.g. 0.001 for mm",
          scale));
    }
    const std::optional<std::pair<int, int>> depth_size = ImageSizeFromHeader(depth.png());
    if (depth_size != size) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "frame.depth.png: %s; send a 16-bit PNG of frame.color's %dx%d",
          depth_size ? absl::StrFormat("%dx%d", depth_size->first, depth_size->second)
                     : absl::StrFormat("%d bytes that are not a PNG image", depth.png().size()),
          width, height));
    }
    absl::StatusOr<cv::Mat> depth_m = DecodeDepthPng(depth.png(), scale);
    if (!depth_m.ok()) {
      return absl::InvalidArgumentError(
          absl::StrFormat("frame.depth.png: %s", depth_m.status().message()));
    }
    out.frame.depth = *std::move(depth_m);
  } else if (NeedsDepth(settings.mode)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("frame.depth: unset, but %s needs depth in every frame",
                        v1::GroundingMode_Name(settings.mode)));
  }
  out.frame.id = absl::StrFormat("frame_%05d", out.index);
  out.color_bytes = color;
  return out;
}

}  // namespace p2a::server
