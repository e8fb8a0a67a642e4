// A scene ready to render and to reason about: the validated protobuf scene flattened into
// objects, parts and world-placed primitives, with a stable label id for each (object, part).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/plane.h"
#include "common/geometry/rigid_transform.h"
#include "sim/primitives.h"

namespace point2act::v1 {
class Scene;
}

namespace p2a::sim {

// Mirrors point2act.v1.TextureKind, so that users of this header need not include the schema.
enum class TextureKind { kPlain, kWood, kCloth, kStripes, kChecker, kDots, kPrint, kSpeckle };

struct SurfaceStyle {
  Eigen::Vector3d color = Eigen::Vector3d::Constant(0.5);  // RGB in [0, 1]
  Eigen::Vector3d secondary = Eigen::Vector3d::Zero();
  TextureKind texture = TextureKind::kPlain;
  double scale = 0.01;  // metres
  uint64_t seed = 0;    // varies the pattern between parts
};

struct PlacedPrimitive {
  Shape shape;
  RigidTransform X_WP;  // the primitive's frame in the world
  RigidTransform X_PW;  // its inverse, kept because every ray needs it
  Eigen::AlignedBox3d bounds_W;
  int part_index = 0;
};

struct PartInfo {
  std::string object_name;
  std::string part_name;
  std::string full_name;  // "object/part"
  int label = 0;
  int object_index = 0;
  SurfaceStyle style;
  double mass = 0;
  double friction = 0;
  std::vector<int> primitive_indices;
};

struct ObjectInfo {
  std::string name;
  std::string category;
  RigidTransform X_WO;
  Eigen::AlignedBox3d bounds_W;
  std::vector<int> part_indices;
  std::vector<int> primitive_indices;
};

struct LightInfo {
  Eigen::Vector3d direction_W = Eigen::Vector3d(-0.35, 0.3, 0.89).normalized();  // towards light
  double ambient = 0.35;
  double diffuse = 0.7;
  bool shadows = true;
};

class SceneModel {
 public:
  // Validates the scene; errors name the offending field, e.g.
  // "scene.objects[2].parts[0].primitives[1].box.size.y must be > 0, got -0.01".
  static absl::StatusOr<SceneModel> Create(const point2act::v1::Scene& scene);

  // The table is object 0 ("table", part "top"); scene objects follow in file order.
  static constexpr std::string_view kTableName = "table";

  const std::string& name() const { return name_; }
  const std::vector<ObjectInfo>& objects() const { return objects_; }
  const std::vector<PartInfo>& parts() const { return parts_; }
  const std::vector<PlacedPrimitive>& primitives() const { return primitives_; }
  const LightInfo& light() const { return light_; }
  const Eigen::Vector3d& background() const { return background_; }
  const Eigen::AlignedBox3d& workspace_W() const { return workspace_W_; }
  // The table's top face, the true support plane (normal up).
  const Plane& table_plane() const { return table_plane_; }
  const point2act::v1::Scene& proto() const { return *proto_; }

  // Label ids: 0 is background, part i carries label i + 1 (the table top is 1). They follow the
  // file order, so they are stable for a given scene file.
  int num_labels() const { return static_cast<int>(parts_.size()) + 1; }
  absl::StatusOr<int> LabelOf(std::string_view object_slash_part) const;
  // "object/part" of a label, "" for the background or an unknown id.
  std::string LabelName(int label) const;
  const PartInfo& PartOfLabel(int label) const { return parts_[label - 1]; }

 private:
  std::string name_;
  std::vector<ObjectInfo> objects_;
  std::vector<PartInfo> parts_;
  std::vector<PlacedPrimitive> primitives_;
  LightInfo light_;
  Eigen::Vector3d background_ = Eigen::Vector3d(0.55, 0.57, 0.6);
  Eigen::AlignedBox3d workspace_W_;
  Plane table_plane_;
  std::shared_ptr<const point2act::v1::Scene> proto_;
};

// R = Rz(yaw) * Ry(pitch) * Rx(roll), the convention of point2act.v1.Pose.
Eigen::Matrix3d RotationFromRpy(double roll, double pitch, double yaw);

}  // namespace p2a::sim
