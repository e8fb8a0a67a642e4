// What a session runs with: the client's SessionConfig checked against the server's limits, with
// the options' defaults filled in. Errors are INVALID_ARGUMENT with a message that starts with
// the field's path, e.g. "config.prompts[1]: empty".
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/geometry/pinhole_camera.h"
#include "common/geometry/rigid_transform.h"
#include "common/util/compute_device.h"
#include "point2act/v1/grounding.pb.h"
#include "server/pipeline/grounding_method.h"

namespace p2a::server {

// The server's limits on what a session may ask for; the same for every session.
struct ServerLimits {
  int max_frames = 64;
  int max_image_width = 1280;
  int max_image_height = 720;
  int max_prompts = 8;  // in the config; AddPrompt may add more, up to the field's 16
  int max_prompt_chars = 1000;
  int64_t max_voxels = 25'000'000;
  absl::Duration pointing_timeout = absl::Seconds(30);
  // A prompt is answered from the views whose MLLM call succeeded when at least this many did;
  // fewer fail the session (UNAVAILABLE) rather than give an answer from too little.
  int min_answered_views = 1;
  ComputeDevice device = ComputeDevice::kCpu;
  // GROUNDING_MODE_RGB: rays per training batch (the iterations are the session's option).
  int rgb_rays_per_batch = 4096;
  int max_priority = 9;  // highest options.priority a session may ask for
};

// How far from W's origin (the robot's base) a camera or a workspace corner may be: farther is
// a unit or frame mistake that a robot's reach cannot hold, and breaks the field's float maths.
inline constexpr double kMaxDistanceFromBaseM = 100;

// The most prompts a session's field holds in `mode` (AddPrompt stops there).
int MaxFieldPrompts(point2act::v1::GroundingMode mode);

struct SessionSettings {
  std::string requested_id;  // empty: the server makes one up
  std::vector<std::string> prompts;
  point2act::v1::GroundingMode mode = point2act::v1::GROUNDING_MODE_RGBD;
  std::optional<PinholeCamera> camera;  // frames without intrinsics need it
  Eigen::AlignedBox3d workspace_W;
  point2act::v1::GroundingOptions options;  // defaults filled in
  // How the answers are chosen and the grasps ranked: options.method's, or any mix of the
  // switches set here by an in-process caller (a benchmark's OfflineSession).
  GroundingMethod method;
  std::string simulated_scene;
  std::optional<point2act::v1::TaskSpec> task;  // checked: two prompts, a human position
};

absl::StatusOr<SessionSettings> SettingsFromConfig(const point2act::v1::SessionConfig& config,
                                                   const ServerLimits& limits);

// A prompt trimmed of blanks: 1 to max_prompt_chars characters of UTF-8. `field` names it in
// errors ("config.prompts[0]", "prompt").
absl::StatusOr<std::string> CheckPrompt(std::string_view prompt, std::string_view field,
                                        const ServerLimits& limits);

// A pose X_W* from the wire: RigidTransformFromProto's checks, and a translation within
// kMaxDistanceFromBaseM of W's origin. `field` names it in errors ("frame.X_WC").
absl::StatusOr<RigidTransform> PoseFromProto(const point2act::v1::RigidTransform& proto,
                                             std::string_view field);

// The most pixels a frame of the session may have: what its admission estimated the stored
// frames at (EstimateSessionMemory), the config's intrinsics or else the server's largest image.
int64_t AdmittedFramePixels(const SessionSettings& settings, const ServerLimits& limits);

// A session id: letters, digits, '-' and '_', 1 to 64 characters.
absl::Status CheckSessionId(std::string_view id, std::string_view field);

// The field path an error message starts with ("frame.X_WC.rotation" of
// "frame.X_WC.rotation: ..."); empty when it starts with prose.
std::string FieldOf(const absl::Status& status);

}  // namespace p2a::server
