#include "sim/texture.h"

#include <algorithm>
#include <cmath>

#include "sim/random.h"

namespace p2a::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// One mix per lattice point: textures evaluate millions of them per image.
double LatticeValue(uint64_t seed, int64_t x, int64_t y, int64_t z) {
  return ToUnit(Mix64(seed ^ (static_cast<uint64_t>(x) * 0x9e3779b97f4a7c15ULL) ^
                      (static_cast<uint64_t>(y) * 0xc2b2ae3d27d4eb4fULL) ^
                      (static_cast<uint64_t>(z) * 0x165667b19e3779f9ULL)));
}

double Smooth(double t) { return t * t * (3 - 2 * t); }

// Trilinear value noise in [0, 1] with unit feature size.
double ValueNoise(uint64_t seed, const Vector3d& p) {
  const Vector3d f = p.array().floor();
  const Vector3d t = p - f;
  const int64_t x = static_cast<int64_t>(f.x()), y = static_cast<int64_t>(f.y()),
                z = static_cast<int64_t>(f.z());
  const double sx = Smooth(t.x()), sy = Smooth(t.y()), sz = Smooth(t.z());
  auto lerp = [](double a, double b, double s) { return a + (b - a) * s; };
  double c[2][2];
  for (int dz = 0; dz < 2; ++dz) {
    for (int dy = 0; dy < 2; ++dy) {
      c[dz][dy] = lerp(LatticeValue(seed, x, y + dy, z + dz),
                       LatticeValue(seed, x + 1, y + dy, z + dz), sx);
    }
  }
  return lerp(lerp(c[0][0], c[0][1], sy), lerp(c[1][0], c[1][1], sy), sz);
}

// Two octaves of value noise, in [0, 1].
double Fbm(uint64_t seed, const Vector3d& p) {
  return (2 * ValueNoise(seed, p) + ValueNoise(seed + 1, 2.03 * p)) / 3;
}

// Surface coordinates in metres: wraps around the axis of round shapes, drops the normal's axis on
// flat faces. Printing and stripes use them so they lie on the surface without stretching.
Vector2d SurfaceUv(const Shape& shape, const Vector3d& p, const Vector3d& n) {
  const bool side = shape.kind != ShapeKind::kBox && std::abs(n.z()) < 0.7;
  if (shape.kind == ShapeKind::kBox || !side) {
    int axis;
    n.cwiseAbs().maxCoeff(&axis);
    return Vector2d(p[(axis + 1) % 3], p[(axis + 2) % 3]);
  }
  return Vector2d(std::atan2(p.y(), p.x()) * shape.radius, p.z());
}

// Lines of glyph-like marks on a page: rows of cells, each cell a 3x5 grid of random strokes.
double PrintInk(uint64_t seed, const Vector2d& uv, double scale) {
  const double line = 2.0 * scale, cell = 0.75 * scale;
  const double row_f = uv.y() / line;
  const int64_t row = static_cast<int64_t>(std::floor(row_f));
  const double in_row = row_f - row;
  if (in_row > 0.62) return 0;  // leading between lines
  const double col_f = uv.x() / cell;
  const int64_t col = static_cast<int64_t>(std::floor(col_f));
  const double in_col = col_f - col;
  if (in_col > 0.8) return 0;  // space between glyphs
  // Some cells are word gaps.
  if (LatticeValue(seed, row, col, 7) < 0.18) return 0;
  const int gx = std::min(2, static_cast<int>(in_col / 0.8 * 3));
  const int gy = std::min(4, static_cast<int>(in_row / 0.62 * 5));
  return LatticeValue(seed, row * 8 + gy, col * 4 + gx, 11) < 0.45 ? 1 : 0;
}

}  // namespace

Vector3d SurfaceAlbedo(const SurfaceStyle& style, const Shape& shape, const Vector3d& p,
                       const Vector3d& n) {
  const double s = style.scale;
  double mix = 0;  // 0: primary colour, 1: secondary
  switch (style.texture) {
    case TextureKind::kPlain:
      break;
    case TextureKind::kWood: {
      // Rings around the x axis, wobbled by noise, with fine grain along the fibres.
      const double wobble = 0.6 * Fbm(style.seed, Vector3d(p.x() / (8 * s), p.y() / s, p.z() / s));
      const double r = std::hypot(p.y() + 0.37, p.z() + 0.21) / s + wobble;
      const double ring = 0.5 + 0.5 * std::cos(2 * M_PI * r);
      const double grain = ValueNoise(
          style.seed + 5, Vector3d(p.x() / (20 * s), p.y() / (0.08 * s), p.z() / (0.08 * s)));
      mix = 0.65 * ring * ring + 0.35 * grain;
      break;
    }
    case TextureKind::kCloth: {
      const Vector2d uv = SurfaceUv(shape, p, n) / s;
      const double warp = 0.5 + 0.5 * std::sin(2 * M_PI * uv.x());
      const double weft = 0.5 + 0.5 * std::sin(2 * M_PI * uv.y());
      const bool over =
          (static_cast<int64_t>(std::floor(uv.x())) + static_cast<int64_t>(std::floor(uv.y()))) %
              2 ==
          0;
      mix = 0.7 * (over ? warp : weft) + 0.3 * ValueNoise(style.seed, Vector3d(uv.x(), uv.y(), 0));
      break;
    }
    case TextureKind::kStripes: {
      const double v = p.z() / s + 0.3 * Fbm(style.seed, p / (4 * s));
      mix = (v - std::floor(v)) < 0.5 ? 1 : 0;
      break;
    }
    case TextureKind::kChecker: {
      const Vector3d q = (p / s).array().floor();
      mix = static_cast<int64_t>(q.x() + q.y() + q.z()) % 2 == 0 ? 1 : 0;
      break;
    }
    case TextureKind::kDots: {
      const Vector2d uv = SurfaceUv(shape, p, n) / s;
      const Vector2d d = uv - uv.array().floor().matrix() - Vector2d(0.5, 0.5);
      mix = d.norm() < 0.28 ? 1 : 0;
      break;
    }
    case TextureKind::kPrint:
      mix = PrintInk(style.seed, SurfaceUv(shape, p, n), s);
      break;
    case TextureKind::kSpeckle:
      mix = std::clamp(1.6 * Fbm(style.seed, p / s) - 0.3, 0.0, 1.0);
      break;
  }
  Vector3d albedo = (1 - mix) * style.color + mix * style.secondary;
  // A faint grain on every surface, so that even plain parts carry something to match.
  const double grain = ValueNoise(style.seed + 17, p / 0.0015) - 0.5;
  albedo *= 1 + 0.08 * grain;
  return albedo.cwiseMax(0.0).cwiseMin(1.0);
}

}  // namespace p2a::sim
