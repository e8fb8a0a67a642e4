#include "sim/scene_model.h"

#include <cctype>
#include <cmath>
#include <set>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "point2act/v1/scene.pb.h"
#include "sim/random.h"

namespace p2a::sim {
namespace {

namespace pb = ::point2act::v1;
using Eigen::Vector3d;

absl::Status FieldError(const std::string& field, std::string_view problem) {
  return absl::InvalidArgumentError(absl::StrFormat("%s %s", field, problem));
}

absl::Status CheckPositive(const std::string& field, double value) {
  if (!(value > 0) || !std::isfinite(value)) {
    return FieldError(field, absl::StrFormat("must be > 0, got %g", value));
  }
  return absl::OkStatus();
}

absl::Status CheckFinite(const std::string& field, const pb::Vec3& v) {
  for (double x : {v.x(), v.y(), v.z()}) {
    if (!std::isfinite(x)) {
      return FieldError(field,
                        absl::StrFormat("must be finite, got (%g, %g, %g)", v.x(), v.y(), v.z()));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckName(const std::string& field, const std::string& name) {
  if (name.empty()) return FieldError(field, "must not be empty");
  for (char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) {
      return FieldError(
          field, absl::StrFormat("must hold only letters, digits and '_', got \"%s\"", name));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<Vector3d> ToColor(const std::string& field, const pb::Color& c) {
  for (double x : {c.r(), c.g(), c.b()}) {
    if (!(x >= 0 && x <= 1)) {
      return FieldError(field, absl::StrFormat("channels must lie in [0, 1], got (%g, %g, %g)",
                                               c.r(), c.g(), c.b()));
    }
  }
  return Vector3d(c.r(), c.g(), c.b());
}

Vector3d ToVector(const pb::Vec3& v) { return Vector3d(v.x(), v.y(), v.z()); }

absl::StatusOr<RigidTransform> ToTransform(const std::string& field, const pb::Pose& pose) {
  if (absl::Status s = CheckFinite(field + ".translation", pose.translation()); !s.ok()) return s;
  if (absl::Status s = CheckFinite(field + ".rpy", pose.rpy()); !s.ok()) return s;
  return RigidTransform(RotationFromRpy(pose.rpy().x(), pose.rpy().y(), pose.rpy().z()),
                        ToVector(pose.translation()));
}

absl::StatusOr<Shape> ToShape(const std::string& field, const pb::Primitive& p) {
  switch (p.shape_case()) {
    case pb::Primitive::kBox: {
      const pb::Vec3& size = p.box().size();
      for (auto [axis, v] :
           {std::pair{"x", size.x()}, std::pair{"y", size.y()}, std::pair{"z", size.z()}}) {
        if (absl::Status s = CheckPositive(field + ".box.size." + axis, v); !s.ok()) return s;
      }
      return Shape::Box(ToVector(size));
    }
    case pb::Primitive::kCylinder:
      if (absl::Status s = CheckPositive(field + ".cylinder.radius", p.cylinder().radius());
          !s.ok()) {
        return s;
      }
      if (absl::Status s = CheckPositive(field + ".cylinder.length", p.cylinder().length());
          !s.ok()) {
        return s;
      }
      return Shape::Cylinder(p.cylinder().radius(), p.cylinder().length());
    case pb::Primitive::kCapsule:
      if (absl::Status s = CheckPositive(field + ".capsule.radius", p.capsule().radius());
          !s.ok()) {
        return s;
      }
      // A zero-length capsule is a sphere; negative is a mistake.
      if (!(p.capsule().length() >= 0) || !std::isfinite(p.capsule().length())) {
        return FieldError(field + ".capsule.length",
                          absl::StrFormat("must be >= 0, got %g", p.capsule().length()));
      }
      return Shape::Capsule(p.capsule().radius(), p.capsule().length());
    case pb::Primitive::kSphere:
      if (absl::Status s = CheckPositive(field + ".sphere.radius", p.sphere().radius()); !s.ok()) {
        return s;
      }
      return Shape::Sphere(p.sphere().radius());
    case pb::Primitive::SHAPE_NOT_SET:
      break;
  }
  return FieldError(field, "must set one of box, cylinder, capsule, sphere");
}

absl::StatusOr<SurfaceStyle> ToStyle(const std::string& field, const pb::Color& color,
                                     const pb::Texture& texture, std::string_view seed_name) {
  SurfaceStyle style;
  absl::StatusOr<Vector3d> c = ToColor(field + ".color", color);
  if (!c.ok()) return c.status();
  style.color = *c;
  if (texture.has_secondary()) {
    absl::StatusOr<Vector3d> s = ToColor(field + ".texture.secondary", texture.secondary());
    if (!s.ok()) return s.status();
    style.secondary = *s;
  } else {
    style.secondary = 0.6 * style.color;  // a darker shade of the same colour
  }
  static constexpr double kDefaultScale[] = {0.004, 0.02, 0.003, 0.01, 0.015, 0.01, 0.004, 0.006};
  const int kind = texture.kind();
  if (kind < 0 || kind > 7) {
    return FieldError(field + ".texture.kind", absl::StrFormat("is unknown: %d", kind));
  }
  style.texture = static_cast<TextureKind>(kind);
  if (texture.scale() < 0 || !std::isfinite(texture.scale())) {
    return FieldError(field + ".texture.scale",
                      absl::StrFormat("must be >= 0, got %g", texture.scale()));
  }
  style.scale = texture.scale() > 0 ? texture.scale() : kDefaultScale[kind];
  style.seed = HashString(seed_name);
  return style;
}

Eigen::AlignedBox3d TransformBounds(const RigidTransform& X_WP, const Eigen::AlignedBox3d& b) {
  Eigen::AlignedBox3d out;
  for (int i = 0; i < 8; ++i) {
    out.extend(X_WP * b.corner(static_cast<Eigen::AlignedBox3d::CornerType>(i)));
  }
  return out;
}

}  // namespace

Eigen::Matrix3d RotationFromRpy(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll, Vector3d::UnitX()))
      .toRotationMatrix();
}

absl::StatusOr<SceneModel> SceneModel::Create(const pb::Scene& scene) {
  SceneModel model;
  if (absl::Status s = CheckName("scene.name", scene.name()); !s.ok()) return s;
  model.name_ = scene.name();

  const pb::Workspace& ws = scene.workspace();
  if (absl::Status s = CheckFinite("scene.workspace.min", ws.min()); !s.ok()) return s;
  if (absl::Status s = CheckFinite("scene.workspace.max", ws.max()); !s.ok()) return s;
  model.workspace_W_ = Eigen::AlignedBox3d(ToVector(ws.min()), ToVector(ws.max()));
  if (!((model.workspace_W_.max() - model.workspace_W_.min()).array() > 0).all()) {
    return FieldError("scene.workspace",
                      absl::StrFormat("max must exceed min on every axis, got min=(%g, %g, %g) "
                                      "max=(%g, %g, %g)",
                                      ws.min().x(), ws.min().y(), ws.min().z(), ws.max().x(),
                                      ws.max().y(), ws.max().z()));
  }

  if (scene.has_light()) {
    const pb::Light& l = scene.light();
    const Vector3d d = ToVector(l.direction());
    if (!(d.norm() > 0) || !d.allFinite()) {
      return FieldError("scene.light.direction", "must be a non-zero finite vector");
    }
    if (!(l.ambient() >= 0 && l.ambient() <= 1)) {
      return FieldError("scene.light.ambient",
                        absl::StrFormat("must lie in [0, 1], got %g", l.ambient()));
    }
    if (!(l.diffuse() >= 0) || !std::isfinite(l.diffuse())) {
      return FieldError("scene.light.diffuse",
                        absl::StrFormat("must be >= 0, got %g", l.diffuse()));
    }
    model.light_ = {d.normalized(), l.ambient(), l.diffuse(), l.shadows()};
  }
  if (scene.has_background()) {
    absl::StatusOr<Vector3d> bg = ToColor("scene.background", scene.background());
    if (!bg.ok()) return bg.status();
    model.background_ = *bg;
  }

  auto add_primitive = [&model](const Shape& shape, const RigidTransform& X_WP, int part_index) {
    PlacedPrimitive p;
    p.shape = shape;
    p.X_WP = X_WP;
    p.X_PW = X_WP.inverse();
    p.bounds_W = TransformBounds(X_WP, LocalBounds(shape));
    p.part_index = part_index;
    const int index = static_cast<int>(model.primitives_.size());
    model.primitives_.push_back(p);
    PartInfo& part = model.parts_[part_index];
    part.primitive_indices.push_back(index);
    ObjectInfo& object = model.objects_[part.object_index];
    object.primitive_indices.push_back(index);
    object.bounds_W.extend(p.bounds_W);
  };

  // The table: object 0, a box whose top face is centred on top_center.
  const pb::Table& table = scene.table();
  if (absl::Status s = CheckFinite("scene.table.top_center", table.top_center()); !s.ok()) return s;
  for (auto [axis, v] : {std::pair{"x", table.size().x()}, std::pair{"y", table.size().y()},
                         std::pair{"z", table.size().z()}}) {
    if (absl::Status s = CheckPositive(std::string("scene.table.size.") + axis, v); !s.ok()) {
      return s;
    }
  }
  {
    ObjectInfo object;
    object.name = std::string(kTableName);
    object.category = "table";
    model.objects_.push_back(object);
    PartInfo part;
    part.object_name = object.name;
    part.part_name = "top";
    part.full_name = "table/top";
    part.label = 1;
    absl::StatusOr<SurfaceStyle> style =
        ToStyle("scene.table", table.color(), table.texture(), "table/top");
    if (!style.ok()) return style.status();
    part.style = *style;
    part.friction = table.friction();
    model.parts_.push_back(part);
    model.objects_[0].part_indices.push_back(0);
    Vector3d normal = Vector3d::UnitZ();
    if (table.has_normal()) {
      if (absl::Status s = CheckFinite("scene.table.normal", table.normal()); !s.ok()) return s;
      normal = ToVector(table.normal());
      if (!(normal.norm() > 0) || normal.normalized().z() < std::cos(30 * M_PI / 180)) {
        return FieldError("scene.table.normal",
                          absl::StrFormat("must be within 30 degrees of +z, got (%g, %g, %g)",
                                          normal.x(), normal.y(), normal.z()));
      }
      normal.normalize();
    }
    const Vector3d top = ToVector(table.top_center());
    model.table_plane_ = Plane::Through(top, normal);
    const Eigen::Matrix3d R =
        Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), normal).toRotationMatrix();
    add_primitive(Shape::Box(ToVector(table.size())),
                  RigidTransform(R, top - 0.5 * table.size().z() * normal), 0);
  }

  std::set<std::string> object_names = {std::string(kTableName)};
  for (int oi = 0; oi < scene.objects_size(); ++oi) {
    const pb::Object& o = scene.objects(oi);
    const std::string of = absl::StrFormat("scene.objects[%d]", oi);
    if (absl::Status s = CheckName(of + ".name", o.name()); !s.ok()) return s;
    if (!object_names.insert(o.name()).second) {
      return FieldError(of + ".name", absl::StrFormat("\"%s\" is used twice (\"table\" is "
                                                      "reserved for the table)",
                                                      o.name()));
    }
    absl::StatusOr<RigidTransform> X_WO = ToTransform(of + ".pose", o.pose());
    if (!X_WO.ok()) return X_WO.status();
    if (o.parts_size() == 0) return FieldError(of + ".parts", "must hold at least one part");
    ObjectInfo object;
    object.name = o.name();
    object.category = o.category();
    object.X_WO = *X_WO;
    const int object_index = static_cast<int>(model.objects_.size());
    model.objects_.push_back(object);

    std::set<std::string> part_names;
    for (int pi = 0; pi < o.parts_size(); ++pi) {
      const pb::Part& p = o.parts(pi);
      const std::string pf = absl::StrFormat("%s.parts[%d]", of, pi);
      if (absl::Status s = CheckName(pf + ".name", p.name()); !s.ok()) return s;
      if (!part_names.insert(p.name()).second) {
        return FieldError(pf + ".name", absl::StrFormat("\"%s\" is used twice in object \"%s\"",
                                                        p.name(), o.name()));
      }
      if (p.primitives_size() == 0) {
        return FieldError(pf + ".primitives", "must hold at least one primitive");
      }
      if (!(p.mass() >= 0) || !std::isfinite(p.mass())) {
        return FieldError(pf + ".mass", absl::StrFormat("must be >= 0, got %g", p.mass()));
      }
      if (!(p.friction() >= 0) || !std::isfinite(p.friction())) {
        return FieldError(pf + ".friction", absl::StrFormat("must be >= 0, got %g", p.friction()));
      }
      PartInfo part;
      part.object_name = o.name();
      part.part_name = p.name();
      part.full_name = o.name() + "/" + p.name();
      part.object_index = object_index;
      part.label = static_cast<int>(model.parts_.size()) + 1;
      absl::StatusOr<SurfaceStyle> style = ToStyle(pf, p.color(), p.texture(), part.full_name);
      if (!style.ok()) return style.status();
      part.style = *style;
      part.mass = p.mass();
      part.friction = p.friction();
      const int part_index = static_cast<int>(model.parts_.size());
      model.parts_.push_back(part);
      model.objects_[object_index].part_indices.push_back(part_index);
      for (int ki = 0; ki < p.primitives_size(); ++ki) {
        const std::string kf = absl::StrFormat("%s.primitives[%d]", pf, ki);
        absl::StatusOr<Shape> shape = ToShape(kf, p.primitives(ki));
        if (!shape.ok()) return shape.status();
        absl::StatusOr<RigidTransform> X_OP = ToTransform(kf + ".pose", p.primitives(ki).pose());
        if (!X_OP.ok()) return X_OP.status();
        add_primitive(*shape, *X_WO * *X_OP, part_index);
      }
    }
    // Objects must fit the workspace (1 mm of slack for rounding in hand-written files).
    const Eigen::AlignedBox3d& b = model.objects_[object_index].bounds_W;
    Eigen::AlignedBox3d slack = model.workspace_W_;
    slack.min().array() -= 1e-3;
    slack.max().array() += 1e-3;
    if (!slack.contains(b)) {
      return FieldError(of, absl::StrFormat("(\"%s\") spans (%.3f, %.3f, %.3f)..(%.3f, %.3f, "
                                            "%.3f), outside scene.workspace",
                                            o.name(), b.min().x(), b.min().y(), b.min().z(),
                                            b.max().x(), b.max().y(), b.max().z()));
    }
  }
  model.proto_ = std::make_shared<const pb::Scene>(scene);
  return model;
}

absl::StatusOr<int> SceneModel::LabelOf(std::string_view object_slash_part) const {
  for (const PartInfo& p : parts_) {
    if (p.full_name == object_slash_part) return p.label;
  }
  return absl::NotFoundError(absl::StrFormat("scene \"%s\" has no part \"%s\" (write object/part)",
                                             name_, object_slash_part));
}

std::string SceneModel::LabelName(int label) const {
  if (label < 1 || label > static_cast<int>(parts_.size())) return "";
  return parts_[label - 1].full_name;
}

}  // namespace p2a::sim
