#include "sim/ground_truth.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_format.h"
#include "sim/parallel.h"
#include "sim/random.h"
#include "sim/ray_caster.h"
#include "sim/renderer.h"

namespace p2a::sim {
namespace {

using Eigen::Vector3d;

Vector3d PixelRay_W(const PinholeCamera& camera, const CameraPose& pose, double u, double v) {
  const kernels::Vec3f r = kernels::UnprojectPixel(camera.intrinsics(), static_cast<float>(u),
                                                   static_cast<float>(v), 1.f);
  return pose.X_WC().rotation() * Vector3d(r.x, r.y, r.z);
}

absl::Status CheckLabel(const SceneModel& scene, int label) {
  if (label < 1 || label >= scene.num_labels()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("part label must lie in [1, %d) for scene \"%s\", got %d",
                        scene.num_labels(), scene.name(), label));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<ViewGroundTruth> ViewGroundTruth::Compute(const SceneModel& scene,
                                                         const PinholeCamera& camera,
                                                         const CameraPose& pose, int threads) {
  if (camera.width() <= 0 || camera.height() <= 0) {
    return absl::InvalidArgumentError("camera size must be positive");
  }
  ViewGroundTruth gt;
  gt.camera_ = camera;
  gt.pose_ = pose;
  const int w = camera.width(), h = camera.height(), n = scene.num_labels();
  gt.labels_ = cv::Mat(h, w, CV_16UC1);
  // Counts per row, summed afterwards, so that threads never share a counter.
  std::vector<int> visible_rows(static_cast<size_t>(h) * n, 0);
  std::vector<int> unoccluded_rows(static_cast<size_t>(h) * n, 0);
  const RayCaster caster(scene);
  const Vector3d o_W = pose.position_W();
  ParallelRows(h, threads, [&](int v) {
    uint16_t* labels = gt.labels_.ptr<uint16_t>(v);
    int* visible = &visible_rows[static_cast<size_t>(v) * n];
    int* unoccluded = &unoccluded_rows[static_cast<size_t>(v) * n];
    std::vector<int> all;
    for (int u = 0; u < w; ++u) {
      const Vector3d d_W = PixelRay_W(camera, pose, u, v);
      RayCaster::Hit hit;
      int label = 0;
      if (caster.Closest(o_W, d_W, 0, std::numeric_limits<double>::infinity(), &hit)) {
        label = scene.parts()[scene.primitives()[hit.primitive].part_index].label;
      }
      labels[u] = static_cast<uint16_t>(label);
      ++visible[label];
      all.clear();
      caster.AllLabels(o_W, d_W, 0, &all);
      for (int l : all) ++unoccluded[l];
    }
  });
  gt.visible_.assign(n, 0);
  gt.unoccluded_.assign(n, 0);
  for (int v = 0; v < h; ++v) {
    for (int l = 0; l < n; ++l) {
      gt.visible_[l] += visible_rows[static_cast<size_t>(v) * n + l];
      gt.unoccluded_[l] += unoccluded_rows[static_cast<size_t>(v) * n + l];
    }
  }
  return gt;
}

double ViewGroundTruth::VisibleFraction(int label) const {
  if (label < 1 || label >= static_cast<int>(visible_.size()) || unoccluded_[label] == 0) return 0;
  return static_cast<double>(visible_[label]) / unoccluded_[label];
}

absl::StatusOr<cv::Mat> PartMask(const SceneModel& scene, int label, const PinholeCamera& camera,
                                 const CameraPose& pose, int threads) {
  if (absl::Status s = CheckLabel(scene, label); !s.ok()) return s;
  RenderOptions options;
  options.color = false;
  options.only_label = label;
  options.threads = threads;
  absl::StatusOr<RenderedView> view = Render(scene, camera, pose, options);
  if (!view.ok()) return view.status();
  cv::Mat mask(camera.height(), camera.width(), CV_8UC1);
  for (int v = 0; v < mask.rows; ++v) {
    const uint16_t* in = view->labels.ptr<uint16_t>(v);
    uint8_t* out = mask.ptr<uint8_t>(v);
    for (int u = 0; u < mask.cols; ++u) out[u] = in[u] == label ? 255 : 0;
  }
  return mask;
}

bool PixelOnPart(const SceneModel& scene, int label, const PinholeCamera& camera,
                 const CameraPose& pose, const Eigen::Vector2d& pixel) {
  if (!CheckLabel(scene, label).ok() || !camera.Contains(pixel)) return false;
  const double u = std::round(pixel.x()), v = std::round(pixel.y());
  RayCaster::Hit hit;
  return RayCaster(scene, label)
      .Closest(pose.position_W(), PixelRay_W(camera, pose, u, v), 0,
               std::numeric_limits<double>::infinity(), &hit);
}

std::vector<Vector3d> SamplePartSurface(const SceneModel& scene, int label, int n, uint64_t seed) {
  std::vector<Vector3d> points;
  if (!CheckLabel(scene, label).ok() || n <= 0) return points;
  const PartInfo& part = scene.PartOfLabel(label);
  const ObjectInfo& object = scene.objects()[part.object_index];
  std::vector<double> cumulative;
  double total = 0;
  for (int index : part.primitive_indices) {
    total += SurfaceArea(scene.primitives()[index].shape);
    cumulative.push_back(total);
  }
  Rng rng(HashCombine(seed, static_cast<uint64_t>(label)));
  // Rejection keeps the distribution uniform over the outer surface; the cap on tries stops a
  // part buried entirely inside its object from looping forever.
  for (int tries = 0; static_cast<int>(points.size()) < n && tries < 100 * n; ++tries) {
    const double pick = rng.Uniform() * total;
    size_t k = 0;
    while (k + 1 < cumulative.size() && pick >= cumulative[k]) ++k;
    const PlacedPrimitive& prim = scene.primitives()[part.primitive_indices[k]];
    const double u0 = rng.Uniform(), u1 = rng.Uniform(), u2 = rng.Uniform();
    const Vector3d p_W = prim.X_WP * SampleSurface(prim.shape, u0, u1, u2);
    bool buried = false;
    for (int other : object.primitive_indices) {
      if (other == part.primitive_indices[k]) continue;
      const PlacedPrimitive& q = scene.primitives()[other];
      if (SignedDistance(q.shape, q.X_PW * p_W) < -1e-6) {
        buried = true;
        break;
      }
    }
    if (!buried) points.push_back(p_W);
  }
  return points;
}

double DistanceToPart(const SceneModel& scene, int label, const Vector3d& p_W) {
  if (!CheckLabel(scene, label).ok()) return std::numeric_limits<double>::infinity();
  double best = std::numeric_limits<double>::infinity();
  for (int index : scene.PartOfLabel(label).primitive_indices) {
    const PlacedPrimitive& prim = scene.primitives()[index];
    best = std::min(best, std::abs(SignedDistance(prim.shape, prim.X_PW * p_W)));
  }
  return best;
}

}  // namespace p2a::sim
