#include "sim/graspability.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_format.h"
#include "common/geometry/plane.h"

namespace p2a::sim {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;
// Lines through a finger slab: every millimetre along the approach (so that a thin edge meets
// one and a lying rod's widest line lies within 0.5 mm of one), every quarter finger width
// across it.
constexpr double kRowStep = 0.001;
constexpr int kColumnsPerHalfFinger = 2;
// Lines whose contact lies this near the section's outermost point share the pad's contact.
constexpr double kContactBand = 0.001;

// ---- convex solids and GJK -------------------------------------------------------------------

Vector3d LocalSupport(const Shape& s, const Vector3d& d) {
  const auto sign = [](double v) { return v >= 0 ? 1.0 : -1.0; };
  const double n = d.norm();
  switch (s.kind) {
    case ShapeKind::kBox:
      return Vector3d(sign(d.x()) * s.half_size.x(), sign(d.y()) * s.half_size.y(),
                      sign(d.z()) * s.half_size.z());
    case ShapeKind::kCylinder: {
      const double radial = std::hypot(d.x(), d.y());
      Vector3d p(0, 0, sign(d.z()) * s.half_length);
      if (radial > 1e-12) p.head<2>() = s.radius / radial * d.head<2>();
      return p;
    }
    case ShapeKind::kCapsule: {
      Vector3d p(0, 0, sign(d.z()) * s.half_length);
      if (n > 1e-12) p += s.radius / n * d;
      return p;
    }
    case ShapeKind::kSphere:
      return n > 1e-12 ? Vector3d(s.radius / n * d) : Vector3d::Zero();
  }
  return Vector3d::Zero();
}

// A primitive in its placement, grown by margin.
struct Solid {
  const Shape* shape = nullptr;
  const RigidTransform* X_WS = nullptr;
  double margin = 0;

  Vector3d Support(const Vector3d& d_W) const {
    const Matrix3d& R = X_WS->rotation();
    Vector3d p = R * LocalSupport(*shape, R.transpose() * d_W) + X_WS->translation();
    const double n = d_W.norm();
    if (margin > 0 && n > 1e-12) p += margin / n * d_W;
    return p;
  }
};

// The simplex's feature nearest the origin, for a line from a (the newest point) to b, and the
// direction from it towards the origin.
void ReduceLine(Vector3d a, Vector3d b, std::vector<Vector3d>* s, Vector3d* d) {
  const Vector3d ab = b - a, ao = -a;
  if (ab.dot(ao) > 0) {
    *s = {b, a};
    *d = ab.cross(ao).cross(ab);
  } else {
    *s = {a};
    *d = ao;
  }
}

void ReduceTriangle(Vector3d a, Vector3d b, Vector3d c, std::vector<Vector3d>* s, Vector3d* d) {
  const Vector3d ab = b - a, ac = c - a, ao = -a;
  const Vector3d abc = ab.cross(ac);
  if (abc.cross(ac).dot(ao) > 0) {
    if (ac.dot(ao) > 0) {
      *s = {c, a};
      *d = ac.cross(ao).cross(ac);
    } else {
      ReduceLine(a, b, s, d);
    }
  } else if (ab.cross(abc).dot(ao) > 0) {
    ReduceLine(a, b, s, d);
  } else {
    *s = {c, b, a};
    *d = abc.dot(ao) > 0 ? abc : Vector3d(-abc);
  }
}

// True when the tetrahedron (t[3] the newest point) holds the origin; otherwise reduces it to
// the face the origin lies beyond. Each face's normal is turned away from the opposite vertex,
// so the vertices' order does not matter.
bool ReduceTetrahedron(std::vector<Vector3d> t, std::vector<Vector3d>* s, Vector3d* d) {
  const Vector3d a = t[3];
  const int faces[3][3] = {{2, 1, 0}, {1, 0, 2}, {0, 2, 1}};  // two vertices, then the opposite
  for (const auto& f : faces) {
    Vector3d n = (t[f[0]] - a).cross(t[f[1]] - a);
    if (n.dot(t[f[2]] - a) > 0) n = -n;
    if (n.dot(-a) > 0) {
      ReduceTriangle(a, t[f[0]], t[f[1]], s, d);
      return false;
    }
  }
  return true;
}

// GJK on the Minkowski difference A - B: whether it holds the origin.
bool Intersect(const Solid& A, const Solid& B) {
  const auto support = [&](const Vector3d& d) -> Vector3d { return A.Support(d) - B.Support(-d); };
  Vector3d d = A.X_WS->translation() - B.X_WS->translation();
  if (d.squaredNorm() < 1e-24) d = Vector3d::UnitX();
  std::vector<Vector3d> s = {support(d)};
  d = -s[0];
  for (int i = 0; i < 64; ++i) {
    if (d.squaredNorm() < 1e-28) return true;  // the origin lies on the simplex
    const Vector3d p = support(d);
    if (p.dot(d) < 0) return false;  // d separates the two
    s.push_back(p);
    if (s.size() == 2) {
      ReduceLine(s[1], s[0], &s, &d);
    } else if (s.size() == 3) {
      ReduceTriangle(s[2], s[1], s[0], &s, &d);
    } else if (ReduceTetrahedron(s, &s, &d)) {
      return true;
    }
  }
  return true;  // undecided after many steps: as near as touching
}

// ---- the part and the hand -----------------------------------------------------------------

struct Frame {
  Vector3d a, c, b;  // approach, closing, a x c (the finger's width)
};

// A box of the hand in the grasp frame G: x along a with the fingertips at x = 0, y along c
// with the pads centred on y = 0, z along b.
struct HandBox {
  Vector3d center, half;
};

struct Context {
  Context(const SceneModel& s, const GripperGeometry& gripper) : scene(s), g(gripper) {}

  const SceneModel& scene;
  const GripperGeometry& g;
  std::vector<int> target;             // the part's primitives
  std::vector<int> obstacles;          // every other primitive but the table's
  Vector3d origin = Vector3d::Zero();  // the centre of the part's bounds
  double reach = 0;                    // rays start this far out along the closing direction
  double cos_cone = 1;  // of the largest angle between a contact's normal and the pad's
  // What the failed search saw, for the verdict's words.
  int narrow_sections = 0;
  double narrowest_opposed = kInf;
  std::map<std::string, int> blockers;
};

// Max over the part of u . (p - origin).
double Extent(const Context& ctx, const Vector3d& u) {
  double e = -kInf;
  for (int i : ctx.target) {
    const PlacedPrimitive& p = ctx.scene.primitives()[i];
    e = std::max(e, u.dot(Solid{&p.shape, &p.X_WP}.Support(u) - ctx.origin));
  }
  return e;
}

// One stretch of a line across the fingers (along c) inside the part: where it enters and
// leaves, as coordinates along c, and whether the surface there faces the pad squarely.
struct Interval {
  double start = 0, end = 0;
  bool start_square = false, end_square = false;
};

// Sorts the intervals and merges those that overlap.
void Merge(std::vector<Interval>* v) {
  std::sort(v->begin(), v->end(),
            [](const Interval& x, const Interval& y) { return x.start < y.start; });
  size_t n = 0;
  for (const Interval& i : *v) {
    if (n > 0 && i.start <= (*v)[n - 1].end) {
      Interval& m = (*v)[n - 1];
      if (i.end > m.end) m.end = i.end, m.end_square = i.end_square;
    } else {
      (*v)[n++] = i;
    }
  }
  v->resize(n);
}

// Appends the intervals of the line point_W + s * c through the part, in order along c.
void CutLine(const Context& ctx, const Vector3d& point_W, const Vector3d& c,
             std::vector<Interval>* out) {
  std::vector<Interval> cuts;
  const double r = ctx.reach;
  for (int i : ctx.target) {
    const PlacedPrimitive& p = ctx.scene.primitives()[i];
    const Vector3d d_P = p.X_PW.rotation() * c;
    RayHit in, back;
    if (!IntersectRay(p.shape, p.X_PW * (point_W - r * c), d_P, 0, 2 * r, &in) ||
        !IntersectRay(p.shape, p.X_PW * (point_W + r * c), -d_P, 0, 2 * r, &back)) {
      continue;
    }
    const Matrix3d& R = p.X_WP.rotation();
    cuts.push_back({in.t - r, r - back.t, -(R * in.normal).dot(c) >= ctx.cos_cone,
                    (R * back.normal).dot(c) >= ctx.cos_cone});
  }
  Merge(&cuts);
  out->insert(out->end(), cuts.begin(), cuts.end());
}

// The part's lines on a grid over one frame: rows along a (row 0 at the part's near side),
// columns along b (centred on the part).
struct LineGrid {
  double a0 = 0, b0 = 0;  // coordinates of row 0 and column 0 relative to the origin
  int rows = 0, columns = 0;
  std::vector<Interval> intervals;  // every line's, line after line (row-major)
  std::vector<int> first;           // per line, its first interval; one more entry at the end
};

LineGrid CutGrid(const Context& ctx, const Frame& f) {
  const GripperGeometry& g = ctx.g;
  const double a_min = -Extent(ctx, -f.a), a_max = Extent(ctx, f.a);
  const double b_min = -Extent(ctx, -f.b), b_max = Extent(ctx, f.b);
  const double column_step = 0.5 * g.finger_width / kColumnsPerHalfFinger;
  const int half_columns =
      static_cast<int>(std::ceil((0.5 * (b_max - b_min) + 0.5 * g.finger_width) / column_step));
  LineGrid grid;
  grid.a0 = a_min + 0.5 * kRowStep;
  grid.rows = static_cast<int>(
      std::ceil((std::min(a_max, a_min + g.finger_length) + 0.003 - grid.a0) / kRowStep));
  grid.columns = 2 * half_columns + 1;
  grid.b0 = 0.5 * (b_min + b_max) - half_columns * column_step;
  for (int r = 0; r < grid.rows; ++r) {
    for (int col = 0; col < grid.columns; ++col) {
      grid.first.push_back(static_cast<int>(grid.intervals.size()));
      const Vector3d p =
          ctx.origin + (grid.a0 + r * kRowStep) * f.a + (grid.b0 + col * column_step) * f.b;
      CutLine(ctx, p, f.c, &grid.intervals);
    }
  }
  grid.first.push_back(static_cast<int>(grid.intervals.size()));
  return grid;
}

// The part between the pads: the stretch [lo, hi] along c.
struct Section {
  double lo = kInf, hi = -kInf;
  double width() const { return hi - lo; }
};

// The intervals of the lines between the fingers, their tips on row `tip` and their centre on
// column `column`, each with its row.
struct Slab {
  std::vector<std::pair<int, Interval>> cuts;
  std::vector<Interval> clusters;  // the part's shadow along c: the cuts merged
};

void FillSlab(const Context& ctx, const LineGrid& grid, int tip, int column, Slab* slab) {
  const int first_row = std::max(0, tip - static_cast<int>(ctx.g.finger_length / kRowStep));
  slab->cuts.clear();
  double lo = kInf, hi = -kInf, last_start = -kInf, first_end = kInf;
  bool simple = true;  // one interval a line, all sharing a point: the shadow is one stretch
  for (int r = first_row; r <= tip; ++r) {
    for (int c = column - kColumnsPerHalfFinger; c <= column + kColumnsPerHalfFinger; ++c) {
      const int line = r * grid.columns + c;
      simple &= grid.first[line + 1] - grid.first[line] <= 1;
      for (int i = grid.first[line]; i < grid.first[line + 1]; ++i) {
        const Interval& cut = grid.intervals[i];
        slab->cuts.push_back({r, cut});
        lo = std::min(lo, cut.start), hi = std::max(hi, cut.end);
        last_start = std::max(last_start, cut.start), first_end = std::min(first_end, cut.end);
      }
    }
  }
  slab->clusters.clear();
  if (slab->cuts.empty()) return;
  if (simple && last_start <= first_end) {
    slab->clusters.push_back({lo, hi});
    return;
  }
  for (const auto& [row, cut] : slab->cuts) slab->clusters.push_back(cut);
  Merge(&slab->clusters);
}

// Whether the pads at the window's ends meet the part squarely and overlap it deeply enough.
bool HoldsWindow(const Context& ctx, const Slab& slab, const Section& s) {
  bool left = false, right = false;
  std::vector<int> rows;
  for (const auto& [row, cut] : slab.cuts) {
    if (cut.end < s.lo || cut.start > s.hi) continue;
    left |= cut.start_square && cut.start <= s.lo + kContactBand;
    right |= cut.end_square && cut.end >= s.hi - kContactBand;
    if (rows.empty() || rows.back() != row) rows.push_back(row);
  }
  return left && right && rows.size() * kRowStep >= ctx.g.min_contact_depth - 1e-9;
}

// The half opening the hand takes for a section of this width.
double PreOpening(const GripperGeometry& g, double width) {
  return 0.5 * std::min(g.max_opening, width + 2 * g.pre_open_margin);
}

// The sections the pads can close on: runs of the shadow's stretches narrower than the opening,
// with room for the fingers beside them.
std::vector<Section> Windows(Context* ctx, const Slab& slab) {
  const GripperGeometry& g = ctx->g;
  const double max_width = g.max_opening - 2 * g.width_clearance;
  const std::vector<Interval>& k = slab.clusters;
  std::vector<Section> out;
  for (size_t i = 0; i < k.size(); ++i) {
    for (size_t j = i; j < k.size(); ++j) {
      const Section s{k[i].start, k[j].end};
      if (!HoldsWindow(*ctx, slab, s)) continue;
      ctx->narrowest_opposed = std::min(ctx->narrowest_opposed, s.width());
      if (s.width() > max_width) break;
      // The finger's sweep from open to closed, and the finger, beside the section.
      const double room =
          PreOpening(g, s.width()) - 0.5 * s.width() + g.finger_thickness + g.collision_margin;
      if ((i > 0 && k[i - 1].end > s.lo - room) ||
          (j + 1 < k.size() && k[j + 1].start < s.hi + room)) {
        continue;
      }
      out.push_back(s);
    }
  }
  return out;
}

// The name of a solid the box (in G, placed by X_WG) meets: "" when none does. with_target:
// the part itself counts (the palm and the approach must clear it; the closing pads touch it).
std::string BoxHits(const Context& ctx, const HandBox& box, const RigidTransform& X_WG,
                    bool with_target) {
  const RigidTransform X_WB = X_WG * RigidTransform::FromTranslation(box.center);
  const Shape shape = Shape::Box(2 * box.half);
  const Vector3d reach = X_WB.rotation().cwiseAbs() * box.half;
  const Eigen::AlignedBox3d bounds(X_WB.translation() - reach, X_WB.translation() + reach);
  const Solid hand{&shape, &X_WB};
  const auto hits = [&](int i) {
    const PlacedPrimitive& p = ctx.scene.primitives()[i];
    Eigen::AlignedBox3d grown = p.bounds_W;
    grown.min().array() -= ctx.g.collision_margin;
    grown.max().array() += ctx.g.collision_margin;
    return bounds.intersects(grown) &&
           Intersect(hand, Solid{&p.shape, &p.X_WP, ctx.g.collision_margin});
  };
  for (int i : ctx.obstacles) {
    if (hits(i)) return ctx.scene.parts()[ctx.scene.primitives()[i].part_index].full_name;
  }
  if (with_target) {
    for (int i : ctx.target) {
      if (hits(i)) return ctx.scene.parts()[ctx.scene.primitives()[i].part_index].full_name;
    }
  }
  return "";
}

// Whether every corner of the box keeps the clearance above the table.
bool AboveTable(const Context& ctx, const HandBox& box, const RigidTransform& X_WG) {
  const Plane& table = ctx.scene.table_plane();
  const Vector3d n_G = X_WG.rotation().transpose() * table.normal;
  const double lowest = table.Height(X_WG * box.center) - n_G.cwiseAbs().dot(box.half);
  return lowest >= ctx.g.table_clearance;
}

// The hand holding the section (the fingertips' centre at tip_W): "" when it fits, else what it
// meets.
std::string HandCollision(const Context& ctx, const Frame& f, const Vector3d& tip_W, double width) {
  const GripperGeometry& g = ctx.g;
  const double pre = PreOpening(g, width);
  const double inner = 0.5 * width + g.collision_margin, outer = pre + g.finger_thickness;
  const double L = g.finger_length, D = g.approach_distance;
  Matrix3d R;
  R << f.a, f.c, f.b;
  const RigidTransform X_WG(R, tip_W);
  const HandBox palm{Vector3d(-L - 0.5 * (g.palm_length + D), 0, 0),
                     Vector3d(0.5 * (g.palm_length + D), 0.5 * g.palm_span, 0.5 * g.palm_depth)};
  for (double side : {1.0, -1.0}) {
    // The finger's sweep from open to the section, and the open finger on its approach.
    const HandBox closing{Vector3d(-0.5 * L, side * 0.5 * (inner + outer), 0),
                          Vector3d(0.5 * L, 0.5 * (outer - inner), 0.5 * g.finger_width)};
    if (!AboveTable(ctx, closing, X_WG)) return "the table";
    if (std::string hit = BoxHits(ctx, closing, X_WG, false); !hit.empty()) return hit;
    const HandBox approach{Vector3d(-0.5 * (L + D), side * (pre + 0.5 * g.finger_thickness), 0),
                           Vector3d(0.5 * (L + D), 0.5 * g.finger_thickness, 0.5 * g.finger_width)};
    if (std::string hit = BoxHits(ctx, approach, X_WG, true); !hit.empty()) return hit;
  }
  if (!AboveTable(ctx, palm, X_WG)) return "the table";
  return BoxHits(ctx, palm, X_WG, true);
}

// ---- the search ------------------------------------------------------------------------------

// A unit direction along the table (W's x for a level table).
Vector3d AlongTable(const Vector3d& up) {
  return (std::abs(up.y()) < 0.9 ? Vector3d::UnitY() : Vector3d::UnitX()).cross(up).normalized();
}

// From above first (most grasps are found there), then at 45 degrees, then from the side.
std::vector<Vector3d> ApproachDirections(const Vector3d& up) {
  const Vector3d e1 = AlongTable(up);
  const Vector3d e2 = up.cross(e1);
  std::vector<Vector3d> out = {-up};
  for (double tilt : {kPi / 4, kPi / 2}) {
    for (int k = 0; k < 8; ++k) {
      const Vector3d h = std::cos(k * kPi / 4) * e1 + std::sin(k * kPi / 4) * e2;
      out.push_back((-std::cos(tilt) * up + std::sin(tilt) * h).normalized());
    }
  }
  return out;
}

// Every 15 degrees about the approach, and the part's primitives' axes across it (so that a
// box's faces are met square).
std::vector<Vector3d> ClosingDirections(const Context& ctx, const Vector3d& a, const Vector3d& up) {
  Vector3d p1 = up.cross(a);  // horizontal, except from straight above
  p1 = p1.norm() > 1e-6 ? p1.normalized() : AlongTable(up).cross(a).normalized();
  const Vector3d p2 = a.cross(p1);
  std::vector<Vector3d> out;
  for (int k = 0; k < 12; ++k) {
    out.push_back(std::cos(k * kPi / 12) * p1 + std::sin(k * kPi / 12) * p2);
  }
  for (int i : ctx.target) {
    for (int axis = 0; axis < 3; ++axis) {
      const Vector3d u = ctx.scene.primitives()[i].X_WP.rotation().col(axis);
      const Vector3d across = u - u.dot(a) * a;
      if (across.norm() < 0.3) continue;
      const Vector3d c = across.normalized();
      if (std::none_of(out.begin(), out.end(),
                       [&](const Vector3d& o) { return std::abs(o.dot(c)) > 0.9995; })) {
        out.push_back(c);
      }
    }
  }
  return out;
}

std::string_view ApproachWords(const Vector3d& a, const Vector3d& up) {
  const double down = -a.dot(up);
  return down > 0.9 ? "from above" : down > 0.3 ? "at 45 degrees" : "from the side";
}

// Tries every finger placement of one frame; true (and *out filled) at the first grasp.
bool SearchFrame(Context* ctx, const Frame& f, Graspability* out) {
  const LineGrid grid = CutGrid(*ctx, f);
  const double column_step = 0.5 * ctx->g.finger_width / kColumnsPerHalfFinger;
  Slab slab;
  for (int tip = 0; tip < grid.rows; ++tip) {
    for (int col = kColumnsPerHalfFinger; col + kColumnsPerHalfFinger < grid.columns; ++col) {
      FillSlab(*ctx, grid, tip, col, &slab);
      for (const Section& s : Windows(ctx, slab)) {
        ++ctx->narrow_sections;
        const Vector3d tip_W = ctx->origin + (grid.a0 + tip * kRowStep) * f.a +
                               (grid.b0 + col * column_step) * f.b + 0.5 * (s.lo + s.hi) * f.c;
        const std::string hit = HandCollision(*ctx, f, tip_W, s.width());
        if (!hit.empty()) {
          ++ctx->blockers[hit];
          continue;
        }
        out->verdict = GraspVerdict::kGraspable;
        out->tip_center_W = tip_W;
        out->approach_W = f.a;
        out->closing_W = f.c;
        out->width = s.width();
        return true;
      }
    }
  }
  return false;
}

std::string BlockedWords(const Context& ctx) {
  std::vector<std::pair<int, std::string>> by_count;
  for (const auto& [name, count] : ctx.blockers) by_count.push_back({-count, name});
  std::sort(by_count.begin(), by_count.end());
  std::string names;
  for (size_t i = 0; i < by_count.size() && i < 2; ++i) {
    absl::StrAppendFormat(&names, "%s%s (%d)", i ? ", " : "", by_count[i].second,
                          -by_count[i].first);
  }
  return absl::StrFormat(
      "each of its %d sections narrower than the opening is blocked: the hand meets %s",
      ctx.narrow_sections, names);
}

}  // namespace

std::string_view VerdictName(GraspVerdict verdict) {
  switch (verdict) {
    case GraspVerdict::kGraspable:
      return "graspable";
    case GraspVerdict::kFlat:
      return "flat";
    case GraspVerdict::kTooWide:
      return "too wide";
    case GraspVerdict::kBlocked:
      return "blocked";
  }
  return "unknown";
}

bool PrimitivesIntersect(const Shape& a, const RigidTransform& X_WA, const Shape& b,
                         const RigidTransform& X_WB, double margin) {
  return Intersect(Solid{&a, &X_WA, margin}, Solid{&b, &X_WB});
}

absl::StatusOr<Graspability> JudgeGraspability(const SceneModel& scene, int label,
                                               const GripperGeometry& gripper) {
  if (label < 1 || label >= scene.num_labels()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("label must lie in [1, %d) for scene \"%s\", got %d", scene.num_labels(),
                        scene.name(), label));
  }
  const int part_index = label - 1;
  const PartInfo& part = scene.PartOfLabel(label);
  Context ctx(scene, gripper);
  Eigen::AlignedBox3d bounds;
  for (int i = 0; i < static_cast<int>(scene.primitives().size()); ++i) {
    const PlacedPrimitive& p = scene.primitives()[i];
    if (p.part_index == part_index) {
      ctx.target.push_back(i);
      bounds.extend(p.bounds_W);
    } else if (scene.parts()[p.part_index].object_index != 0) {
      ctx.obstacles.push_back(i);
    }
  }
  if (ctx.target.empty()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("part \"%s\" (label %d) has no primitives", part.full_name, label));
  }
  ctx.origin = bounds.center();
  ctx.reach = bounds.diagonal().norm() + 0.01;
  const double friction = part.friction > 0 ? part.friction : gripper.default_friction;
  ctx.cos_cone = std::cos(std::min(std::atan(friction), gripper.max_contact_angle_deg * kPi / 180));

  const Vector3d up = scene.table_plane().normal;
  Graspability result;
  const double top = scene.table_plane().Height(ctx.origin) + Extent(ctx, up);
  if (top <= gripper.flat_height + 1e-6) {
    result.verdict = GraspVerdict::kFlat;
    result.why = absl::StrFormat(
        "its top is %.1f mm above the table (flat at %.0f mm or less): nothing to pinch", 1e3 * top,
        1e3 * gripper.flat_height);
    return result;
  }
  for (const Vector3d& a : ApproachDirections(up)) {
    for (const Vector3d& c : ClosingDirections(ctx, a, up)) {
      if (SearchFrame(&ctx, Frame{a, c, a.cross(c)}, &result)) {
        result.why = absl::StrFormat("a %.1f cm section, approached %s", 100 * result.width,
                                     ApproachWords(a, up));
        return result;
      }
    }
  }
  if (ctx.narrow_sections == 0) {
    result.verdict = GraspVerdict::kTooWide;
    result.why = absl::StrFormat(
        "no section within the fingers' reach fits the %.1f cm opening with %.0f mm to spare on "
        "each side and opposed contacts",
        100 * gripper.max_opening, 1e3 * gripper.width_clearance);
    if (ctx.narrowest_opposed < kInf) {
      absl::StrAppendFormat(&result.why, ": the narrowest with opposed contacts is %.1f cm",
                            100 * ctx.narrowest_opposed);
    }
    return result;
  }
  result.verdict = GraspVerdict::kBlocked;
  result.why = BlockedWords(ctx);
  return result;
}

}  // namespace p2a::sim
