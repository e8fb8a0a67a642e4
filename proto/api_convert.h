// Conversions between the API's messages (types.proto) and the project's geometry types, with
// the API's checks: errors name the field path given by the caller and the value.
#pragma once

#include <string_view>

#include "absl/status/statusor.h"
#include "common/geometry/pinhole_camera.h"
#include "common/geometry/rigid_transform.h"
#include "point2act/v1/types.pb.h"

namespace p2a {

// A pose X_AB from the wire. The quaternion must be finite and within 1e-3 of unit length (it is
// then normalised); `field` is the message's path in errors, e.g. "X_WC".
absl::StatusOr<RigidTransform> RigidTransformFromProto(const point2act::v1::RigidTransform& proto,
                                                       std::string_view field);
point2act::v1::RigidTransform RigidTransformToProto(const RigidTransform& X_AB);

absl::StatusOr<PinholeCamera> CameraFromProto(const point2act::v1::CameraIntrinsics& proto,
                                              std::string_view field);
point2act::v1::CameraIntrinsics CameraToProto(const PinholeCamera& camera);

// The rule every executor of a prompt's grasp applies (the agent, the task planner, the grasp
// benchmark): a grasp is on the prompt when it holds the field's answer or its relevancy
// reaches min_relevancy; below both, nothing the prompt names was graspable.
inline bool GraspOnPrompt(const point2act::v1::Grasp& grasp, double min_relevancy) {
  return grasp.holds_answer() || grasp.relevancy() >= min_relevancy;
}

}  // namespace p2a
