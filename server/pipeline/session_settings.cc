#include "server/pipeline/session_settings.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/ascii.h"
#include "absl/strings/str_format.h"
#include "common/util/utf8.h"
#include "proto/api_convert.h"
#include "server/field/nerf/rgb_field.h"
#include "server/field/tsdf/rgbd_field.h"

namespace p2a::server {
namespace {

constexpr int kMaxNerfIterations = 20000;  // a session's training, bounded

namespace v1 = point2act::v1;

// Characters of UTF-8 text (bytes that do not continue a character).
int64_t Utf8Length(std::string_view text) {
  int64_t n = 0;
  for (unsigned char c : text) n += (c & 0xC0) != 0x80;
  return n;
}

// `what` then " (x, y, z) is D m from W's origin ...": a point a robot base frame can hold.
absl::Status CheckNearBase(const Eigen::Vector3d& p, std::string_view what) {
  // stableNorm: 1e300 squared would overflow to inf and print as such.
  if (p.stableNorm() <= kMaxDistanceFromBaseM) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrFormat("%s (%g, %g, %g) is %g m from W's origin (the robot's base), at most %g m",
                      what, p.x(), p.y(), p.z(), p.stableNorm(), kMaxDistanceFromBaseM));
}

absl::StatusOr<Eigen::AlignedBox3d> WorkspaceFromProto(const v1::SessionConfig& config) {
  if (!config.has_workspace()) {
    return absl::InvalidArgumentError("config.workspace: unset; the box to reconstruct, in W");
  }
  const v1::Vec3 &lo = config.workspace().min(), &hi = config.workspace().max();
  const Eigen::Vector3d min(lo.x(), lo.y(), lo.z()), max(hi.x(), hi.y(), hi.z());
  if (!min.allFinite() || !max.allFinite() || (max.array() <= min.array()).any() ||
      ((max - min).array() > 10).any()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "config.workspace: min (%g, %g, %g) to max (%g, %g, %g) must be finite, with max above "
        "min on every axis by at most 10 m",
        min.x(), min.y(), min.z(), max.x(), max.y(), max.z()));
  }
  for (const Eigen::Vector3d& corner : {min, max}) {
    if (absl::Status st = CheckNearBase(corner, "config.workspace: corner"); !st.ok()) return st;
  }
  return Eigen::AlignedBox3d(min, max);
}

// Options with defaults for unset (zero) fields, each checked.
absl::StatusOr<v1::GroundingOptions> OptionsWithDefaults(const v1::GroundingOptions& given,
                                                         const ServerLimits& limits) {
  v1::GroundingOptions o = given;
  if (o.max_grasps() == 0) o.set_max_grasps(10);
  if (o.voxel_size_m() == 0) o.set_voxel_size_m(0.002);
  if (o.nerf_iterations() == 0) o.set_nerf_iterations(300);
  if (o.mask_sigma_px() == 0) o.set_mask_sigma_px(4);
  if (o.max_modes() == 0) o.set_max_modes(3);
  if (o.method() == v1::GROUNDING_METHOD_UNSPECIFIED) o.set_method(v1::GROUNDING_METHOD_POINT2ACT);
  if (o.max_grasps() < 0 || o.max_grasps() > 100) {
    return absl::InvalidArgumentError(
        absl::StrFormat("config.options.max_grasps: %d is outside [1, 100]", o.max_grasps()));
  }
  if (!(o.voxel_size_m() >= 0.0005 && o.voxel_size_m() <= 0.05)) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "config.options.voxel_size_m: %g m is outside [0.0005, 0.05]", o.voxel_size_m()));
  }
  if (!(o.mask_sigma_px() > 0 && o.mask_sigma_px() <= 100)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("config.options.mask_sigma_px: %g is outside (0, 100]", o.mask_sigma_px()));
  }
  if (o.single_view_frame() < 0 || o.single_view_frame() >= limits.max_frames) {
    return absl::InvalidArgumentError(
        absl::StrFormat("config.options.single_view_frame: %d is outside [0, %d)",
                        o.single_view_frame(), limits.max_frames));
  }
  if (o.priority() < 0 || o.priority() > limits.max_priority) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "config.options.priority: %d is outside [0, %d] (the server's max_priority)", o.priority(),
        limits.max_priority));
  }
  if (o.max_modes() < 1 || o.max_modes() > 16) {
    return absl::InvalidArgumentError(
        absl::StrFormat("config.options.max_modes: %d is outside [1, 16]", o.max_modes()));
  }
  if (o.nerf_iterations() > kMaxNerfIterations) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "config.options.nerf_iterations: %d, at most %d", o.nerf_iterations(), kMaxNerfIterations));
  }
  if (o.nerf_iterations() < 0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("config.options.nerf_iterations: %d is negative", o.nerf_iterations()));
  }
  return o;
}

}  // namespace

absl::StatusOr<std::string> CheckPrompt(std::string_view prompt, std::string_view field,
                                        const ServerLimits& limits) {
  const std::string trimmed(
      absl::StripAsciiWhitespace(absl::string_view(prompt.data(), prompt.size())));
  if (trimmed.empty()) return absl::InvalidArgumentError(absl::StrFormat("%s: empty", field));
  if (const int64_t n = Utf8Length(trimmed); n > limits.max_prompt_chars) {
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: %d characters, at most %d", field, n, limits.max_prompt_chars));
  }
  return trimmed;
}

absl::StatusOr<RigidTransform> PoseFromProto(const v1::RigidTransform& proto,
                                             std::string_view field) {
  absl::StatusOr<RigidTransform> pose = RigidTransformFromProto(proto, field);
  if (!pose.ok()) return pose.status();
  if (absl::Status st = CheckNearBase(pose->translation(), std::string(field) + ".translation:");
      !st.ok()) {
    return st;
  }
  return pose;
}

int64_t AdmittedFramePixels(const SessionSettings& settings, const ServerLimits& limits) {
  if (settings.camera) return int64_t{settings.camera->width()} * settings.camera->height();
  return int64_t{limits.max_image_width} * limits.max_image_height;
}

absl::Status CheckSessionId(std::string_view id, std::string_view field) {
  bool ok = !id.empty() && id.size() <= 64;
  for (char c : id) ok &= absl::ascii_isalnum(c) || c == '-' || c == '_';
  if (!ok) {
    // LogSafe: the message is logged and shown, and the id may hold a newline.
    return absl::InvalidArgumentError(
        absl::StrFormat("%s: \"%s\" must be 1 to 64 letters, digits, '-' or '_'", field,
                        LogSafe(absl::string_view(id.data(), id.size()), 80)));
  }
  return absl::OkStatus();
}

std::string FieldOf(const absl::Status& status) {
  const std::string message(status.message());
  const size_t colon = message.find(": ");
  if (colon == std::string::npos) return "";
  const std::string head = message.substr(0, colon);
  for (char c : head) {
    if (!absl::ascii_isalnum(c) && c != '_' && c != '.' && c != '[' && c != ']') return "";
  }
  return std::string(head);
}

namespace {

// A task needs two prompts and a field; a handover a human position.
absl::Status CheckTask(const v1::TaskSpec& task, const SessionSettings& s) {
  if (task.kind_case() == v1::TaskSpec::KIND_NOT_SET) {
    return absl::InvalidArgumentError(
        "config.task: set handover or pick_place, or leave the task unset");
  }
  if (s.prompts.size() < 2) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "config.task: a %s needs 2 prompts (prompts[0] what to grasp, prompts[1] the %s), got "
        "%d",
        task.has_handover() ? "handover" : "pick and place",
        task.has_handover() ? "dangerous part" : "place region", s.prompts.size()));
  }
  if (s.mode == v1::GROUNDING_MODE_SINGLE_VIEW) {
    return absl::InvalidArgumentError(
        "config.task: needs a relevancy field (GROUNDING_MODE_RGBD or GROUNDING_MODE_RGB), got "
        "GROUNDING_MODE_SINGLE_VIEW");
  }
  if (!task.has_handover()) return absl::OkStatus();
  const v1::HandoverSpec& h = task.handover();
  if (!h.has_human_p_w()) {
    return absl::InvalidArgumentError(
        "config.task.handover.human_p_W: required (the human's hand in W, metres)");
  }
  const Eigen::Vector3d human(h.human_p_w().x(), h.human_p_w().y(), h.human_p_w().z());
  constexpr double kMaxHumanDistanceM = 3;
  if (!human.allFinite() || (human - s.workspace_W.center()).norm() > kMaxHumanDistanceM) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "config.task.handover.human_p_W: (%g, %g, %g) must be finite and within %g m of the "
        "workspace's centre",
        human.x(), human.y(), human.z(), kMaxHumanDistanceM));
  }
  if (!std::isfinite(h.lift_m()) || h.lift_m() < 0 || h.lift_m() > 0.5) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "config.task.handover.lift_m: %g, give 0 to 0.5 m (0: the default 0.2)", h.lift_m()));
  }
  return absl::OkStatus();
}

}  // namespace

int MaxFieldPrompts(v1::GroundingMode mode) {
  return mode == v1::GROUNDING_MODE_RGB ? RgbField::kMaxPrompts : RgbdField::kMaxPrompts;
}

absl::StatusOr<SessionSettings> SettingsFromConfig(const v1::SessionConfig& config,
                                                   const ServerLimits& limits) {
  SessionSettings s;
  switch (config.mode()) {
    case v1::GROUNDING_MODE_RGBD:
    case v1::GROUNDING_MODE_RGB:
    case v1::GROUNDING_MODE_SINGLE_VIEW:
      s.mode = config.mode();
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrFormat("config.mode: %d; choose GROUNDING_MODE_RGBD, GROUNDING_MODE_RGB or "
                          "GROUNDING_MODE_SINGLE_VIEW",
                          static_cast<int>(config.mode())));
  }
  const int max_prompts = std::min(limits.max_prompts, MaxFieldPrompts(s.mode));
  if (config.prompts().empty() || config.prompts_size() > max_prompts) {
    return absl::InvalidArgumentError(absl::StrFormat("config.prompts: %d prompts, give 1 to %d",
                                                      config.prompts_size(), max_prompts));
  }
  for (int i = 0; i < config.prompts_size(); ++i) {
    absl::StatusOr<std::string> prompt =
        CheckPrompt(config.prompts(i), absl::StrFormat("config.prompts[%d]", i), limits);
    if (!prompt.ok()) return prompt.status();
    s.prompts.push_back(*std::move(prompt));
  }
  if (config.has_intrinsics()) {
    absl::StatusOr<PinholeCamera> camera =
        CameraFromProto(config.intrinsics(), "config.intrinsics");
    if (!camera.ok()) return camera.status();
    if (camera->width() > limits.max_image_width || camera->height() > limits.max_image_height) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "config.intrinsics: %dx%d is larger than the server's limit of %dx%d", camera->width(),
          camera->height(), limits.max_image_width, limits.max_image_height));
    }
    s.camera = *camera;
  }
  absl::StatusOr<Eigen::AlignedBox3d> workspace = WorkspaceFromProto(config);
  if (!workspace.ok()) return workspace.status();
  s.workspace_W = *workspace;
  absl::StatusOr<v1::GroundingOptions> options = OptionsWithDefaults(config.options(), limits);
  if (!options.ok()) return options.status();
  s.options = *std::move(options);
  absl::StatusOr<GroundingMethod> method = MethodFromProto(s.options.method());
  if (!method.ok()) return method.status();
  s.method = *method;
  if (s.mode == v1::GROUNDING_MODE_RGBD) {
    const Eigen::Vector3d cells = (s.workspace_W.sizes() / s.options.voxel_size_m()).array().ceil();
    const double voxels = cells.prod();
    if (voxels > static_cast<double>(limits.max_voxels)) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "config.options.voxel_size_m: %g m over a %.2f x %.2f x %.2f m workspace is %.0f "
          "voxels, at most %d",
          s.options.voxel_size_m(), s.workspace_W.sizes().x(), s.workspace_W.sizes().y(),
          s.workspace_W.sizes().z(), voxels, limits.max_voxels));
    }
  }
  if (!config.session_id().empty()) {
    if (absl::Status st = CheckSessionId(config.session_id(), "config.session_id"); !st.ok()) {
      return st;
    }
    s.requested_id = config.session_id();
  }
  if (config.simulated_scene().size() > 256) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "config.simulated_scene: %d characters, at most 256", config.simulated_scene().size()));
  }
  s.simulated_scene = config.simulated_scene();
  if (config.has_task()) {
    if (absl::Status st = CheckTask(config.task(), s); !st.ok()) return st;
    s.task = config.task();
  }
  return s;
}

}  // namespace p2a::server
