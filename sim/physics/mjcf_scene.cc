#include "sim/physics/mjcf_scene.h"

#include <cmath>
#include <numbers>

#include "absl/strings/str_format.h"

namespace p2a::sim::mjcf {
namespace {

using Eigen::Vector3d;

// Parts without a mass get this density (kg/m^3): between the hollow plastic and the solid wood
// of tabletop things, so a 5 cm cube weighs 62 g.
constexpr double kDefaultDensity = 500;
// Coulomb friction where the scene gives none (0 in the file): plastic or wood on rubber pads.
constexpr double kDefaultPartFriction = 0.6;
constexpr double kDefaultTableFriction = 0.5;
// Torsional friction (a length, m), so that a point contact of a pad on a cylinder resists the
// object turning about the closing axis as a real pad's contact patch of a few mm does.
constexpr double kTorsionalFriction = 0.005;
constexpr double kRollingFriction = 0.0001;

// The hand's Cartesian servos: stiff like the Franka arm under position control, critically
// damped for the hand's mass.
constexpr double kHandStiffness = 20000;  // N/m
constexpr double kHandDamping = 250;      // N s/m
// The fingers hold their opening with this stiffness; closing, their servo saturates at the
// grasp force and their damping sets the closing speed. The armature stands for the geared
// motor's inertia and keeps the stiff servo stable at a 2 ms step.
constexpr double kFingerStiffness = 5000;  // N/m
constexpr double kFingerArmature = 0.1;    // kg

// Collision classes: the gripper's geoms (contype 2) touch scene geoms but not each other
// (conaffinity 0); scene geoms (contype 1, conaffinity 3) touch everything.
constexpr char kSceneCollision[] = R"(contype="1" conaffinity="3")";
constexpr char kGripperCollision[] = R"(contype="2" conaffinity="0")";

std::string Num(double v) { return absl::StrFormat("%.9g", v); }

std::string Vec(const Vector3d& v) {
  return absl::StrFormat("%s %s %s", Num(v.x()), Num(v.y()), Num(v.z()));
}

// pos and quat attributes of a pose (MuJoCo's quaternions are w x y z, as Eigen's are).
std::string PoseAttributes(const RigidTransform& X) {
  const Eigen::Quaterniond q = X.quaternion();
  return absl::StrFormat(R"(pos="%s" quat="%s %s %s %s")", Vec(X.translation()), Num(q.w()),
                         Num(q.x()), Num(q.y()), Num(q.z()));
}

double Volume(const Shape& s) {
  constexpr double kPi = std::numbers::pi;
  switch (s.kind) {
    case ShapeKind::kBox:
      return 8 * s.half_size.prod();
    case ShapeKind::kCylinder:
      return kPi * s.radius * s.radius * 2 * s.half_length;
    case ShapeKind::kCapsule:
      return kPi * s.radius * s.radius * (2 * s.half_length + 4.0 / 3.0 * s.radius);
    case ShapeKind::kSphere:
      return 4.0 / 3.0 * kPi * s.radius * s.radius * s.radius;
  }
  return 0;
}

// MuJoCo has all four of our primitives with the same conventions (centred, axis along z, the
// capsule's length between its caps' centres), so each maps to one geom without approximation.
std::string ShapeAttributes(const Shape& s) {
  switch (s.kind) {
    case ShapeKind::kBox:
      return absl::StrFormat(R"(type="box" size="%s")", Vec(s.half_size));
    case ShapeKind::kCylinder:
      return absl::StrFormat(R"(type="cylinder" size="%s %s")", Num(s.radius), Num(s.half_length));
    case ShapeKind::kCapsule:
      return absl::StrFormat(R"(type="capsule" size="%s %s")", Num(s.radius), Num(s.half_length));
    case ShapeKind::kSphere:
      return absl::StrFormat(R"(type="sphere" size="%s")", Num(s.radius));
  }
  return "";
}

// A box of the gripper. No friction of its own: every contact it makes takes the other geom's
// (see the priorities below).
std::string GripperBox(std::string_view name, const Vector3d& center, const Vector3d& half,
                       double mass) {
  return absl::StrFormat(R"(<geom name="%s" type="box" pos="%s" size="%s" mass="%s" %s/>)", name,
                         Vec(center), Vec(half), Num(mass), kGripperCollision);
}

// One finger in G: its pad, 4 mm thick, flush with the finger's inner face at y = 0 of the
// finger's body (which its joint moves to y = +-opening/2), and the finger's link recessed 2 mm
// behind the pad, as on the Franka fingers where only the rubber pad meets a narrow object.
std::string Finger(int side, const LiftOptions& options) {
  const double s = side == 0 ? 1 : -1;  // left finger at +y, right at -y
  const double base_x = kFlangeToFingerBase - kFlangeToTcp;
  const double tip_x = base_x + kFingerLength;
  const std::string name(kFingerBodies[side]);
  const double pad_mass = 0.2 * kFingerMass;
  std::string xml = absl::StrFormat(R"(<body name="%s" pos="0 0 0">)", name);
  // Closing at full force, the finger moves at kFingerCloseSpeed against its damping.
  absl::StrAppendFormat(&xml,
                        R"(<joint name="%s" type="slide" axis="0 %s 0" limited="true" )"
                        R"(range="0 %s" damping="%s" armature="%s"/>)",
                        kFingerJoints[side], Num(s), Num(kFingerTravel),
                        Num(options.grasp_force_n / kFingerCloseSpeed), Num(kFingerArmature));
  xml += GripperBox(name + "_link", Vector3d(0.5 * (base_x + tip_x), s * 0.008, 0),
                    Vector3d(0.5 * kFingerLength, 0.006, 0.5 * kPadWidth), kFingerMass - pad_mass);
  // The pad in two halves across the finger: MuJoCo collides a cylinder with a box at a single
  // point, so a cylinder held across the pads (a lying marker, a standing bottle) would pivot on
  // it; with two halves it meets each finger at two points along its axis.
  for (double z : {-0.25 * kPadWidth, 0.25 * kPadWidth}) {
    xml += GripperBox(absl::StrFormat("%s_pad_%d", name, z < 0 ? 0 : 1), Vector3d(0, s * 0.002, z),
                      Vector3d(0.5 * kPadLength, 0.002, 0.25 * kPadWidth), 0.5 * pad_mass);
  }
  xml += "</body>";
  return xml;
}

}  // namespace

std::string ObjectBodyName(int object_index) { return absl::StrFormat("object_%d", object_index); }

std::string PartGeomName(int label, int primitive) {
  return absl::StrFormat("part_%d_%d", label, primitive);
}

std::string BuildLiftMjcf(const SceneModel& scene, const LiftOptions& options,
                          const std::vector<std::pair<int, int>>& excluded_pairs) {
  std::string xml = R"(<mujoco model="lift_check">)";
  xml += R"(<compiler angle="radian" inertiafromgeom="true" boundmass="1e-5" )"
         R"(boundinertia="1e-10"/>)";
  // Elliptic friction cones with a high impratio keep a squeezed object from creeping out of
  // the pads, which pyramidal cones with soft friction let it do.
  absl::StrAppendFormat(&xml,
                        R"(<option timestep="%s" integrator="Euler" cone="elliptic" )"
                        R"(impratio="10" solver="Newton" iterations="50" tolerance="1e-8"/>)",
                        Num(options.timestep_s));
  xml += R"(<size nconmax="200" njmax="500" nstack="300000"/>)";
  // Stiff contacts and finger limits: MuJoCo's default (a 20 ms time constant, impedance up to
  // 0.95) lets a soft constraint give way in proportion to the acceleration pushing into it, and
  // a finger squeezing at 70 N sank 1 cm into a light marker and through its joint limit. A time
  // constant of two steps (the least MuJoCo advises) and impedance up to 0.99 leave a tenth of a
  // millimetre.
  absl::StrAppendFormat(&xml,
                        R"(<default><geom solref="%s 1" solimp="0.95 0.99 0.001"/>)"
                        R"(<joint solreflimit="%s 1" solimplimit="0.95 0.99 0.001"/></default>)",
                        Num(2 * options.timestep_s), Num(2 * options.timestep_s));
  xml += "<worldbody>";

  // The table top as a static plane at its top face. Why a plane and not a box: MuJoCo collides
  // a cylinder with a box through its general convex routine, which yields one contact point, so
  // a standing mug rocks on it; a plane gives a cylinder, box, capsule or sphere several points.
  // The plane is unbounded, which only matters for objects pushed off the table's edge.
  const PartInfo& table = scene.parts()[0];
  const PlacedPrimitive& top = scene.primitives()[table.primitive_indices[0]];
  const Vector3d top_center = top.X_WP * Vector3d(0, 0, top.shape.half_size.z());
  // The table's friction wins in contacts with objects (priority 2 over their 1).
  absl::StrAppendFormat(&xml,
                        R"(<geom name="%s" type="plane" pos="%s" zaxis="%s" size="%s %s 0.01" )"
                        R"(friction="%s %s %s" priority="2" %s/>)",
                        kTableGeom, Vec(top_center), Vec(scene.table_plane().normal),
                        Num(top.shape.half_size.x()), Num(top.shape.half_size.y()),
                        Num(table.friction > 0 ? table.friction : kDefaultTableFriction),
                        Num(kTorsionalFriction), Num(kRollingFriction), kSceneCollision);

  // Objects: free bodies at X_WO, one geom per primitive. A part's mass is shared among its
  // primitives by volume; the part's friction wins in contacts with the fingers (priority 1 over
  // the gripper's 0), so the scene's friction is what holds an object.
  for (int oi = 1; oi < static_cast<int>(scene.objects().size()); ++oi) {
    const ObjectInfo& object = scene.objects()[oi];
    absl::StrAppendFormat(&xml, R"(<body name="%s" %s><freejoint/>)", ObjectBodyName(oi),
                          PoseAttributes(object.X_WO));
    const RigidTransform X_OW = object.X_WO.inverse();
    for (int pi : object.part_indices) {
      const PartInfo& part = scene.parts()[pi];
      double part_volume = 0;
      for (int k : part.primitive_indices) part_volume += Volume(scene.primitives()[k].shape);
      const double friction = part.friction > 0 ? part.friction : kDefaultPartFriction;
      for (size_t k = 0; k < part.primitive_indices.size(); ++k) {
        const PlacedPrimitive& p = scene.primitives()[part.primitive_indices[k]];
        const std::string mass =
            part.mass > 0
                ? absl::StrFormat(R"(mass="%s")", Num(part.mass * Volume(p.shape) / part_volume))
                : absl::StrFormat(R"(density="%s")", Num(kDefaultDensity));
        absl::StrAppendFormat(&xml,
                              R"(<geom name="%s" %s %s %s friction="%s %s %s" condim="4" )"
                              R"(priority="1" %s/>)",
                              PartGeomName(part.label, static_cast<int>(k)),
                              ShapeAttributes(p.shape), PoseAttributes(X_OW * p.X_WP), mass,
                              Num(friction), Num(kTorsionalFriction), Num(kRollingFriction),
                              kSceneCollision);
      }
    }
    xml += "</body>";
  }

  // The gripper: a carriage translated by three slide joints along W's axes carries the hand,
  // which does not turn, as the arm holds the hand's orientation through the grasp. The hand's
  // pose on the carriage is set per grasp in the compiled model (body_pos, body_quat), so that
  // one model serves every grasp in the scene.
  absl::StrAppendFormat(&xml,
                        R"(<body name="%s"><inertial pos="0 0 0" mass="0.001" )"
                        R"(diaginertia="1e-6 1e-6 1e-6"/>)",
                        kCarriageBody);
  for (int axis = 0; axis < 3; ++axis) {
    absl::StrAppendFormat(&xml, R"(<joint name="%s" type="slide" axis="%s" damping="%s"/>)",
                          kHandJoints[axis], Vec(Vector3d::Unit(axis)), Num(kHandDamping));
  }
  absl::StrAppendFormat(&xml, R"(<body name="%s">)", kHandBody);
  // The palm: the hand's housing between the flange and the fingers' base, 0.204 m wide along
  // the closing direction and 0.063 m deep.
  const double palm_x = -kFlangeToTcp + 0.5 * kFlangeToFingerBase;
  xml += GripperBox("palm", Vector3d(palm_x, 0, 0),
                    Vector3d(0.5 * kFlangeToFingerBase, 0.102, 0.0315), kHandMass);
  for (int side = 0; side < 2; ++side) xml += Finger(side, options);
  xml += "</body></body></worldbody><contact>";
  for (auto [a, b] : excluded_pairs) {
    absl::StrAppendFormat(&xml, R"(<exclude body1="%s" body2="%s"/>)", ObjectBodyName(a),
                          ObjectBodyName(b));
  }
  xml += "</contact><actuator>";
  for (int axis = 0; axis < 3; ++axis) {
    absl::StrAppendFormat(&xml, R"(<position name="%s" joint="%s" kp="%s"/>)", kHandJoints[axis],
                          kHandJoints[axis], Num(kHandStiffness));
  }
  for (int side = 0; side < 2; ++side) {
    absl::StrAppendFormat(&xml,
                          R"(<position name="%s" joint="%s" kp="%s" forcelimited="true" )"
                          R"(forcerange="%s %s"/>)",
                          kFingerJoints[side], kFingerJoints[side], Num(kFingerStiffness),
                          Num(-options.grasp_force_n), Num(options.grasp_force_n));
  }
  xml += "</actuator></mujoco>";
  return xml;
}

}  // namespace p2a::sim::mjcf
