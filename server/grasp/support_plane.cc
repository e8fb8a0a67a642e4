#include "server/grasp/support_plane.h"

#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_plane.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <unordered_map>

#include "absl/strings/str_format.h"

namespace p2a::grasp {
namespace {

using PclCloud = pcl::PointCloud<pcl::PointXYZ>;

constexpr int kKeyBits = 21;
constexpr int64_t kKeyCells = int64_t{1} << kKeyBits;

// One centroid per occupied voxel, in the order the voxels are first met (deterministic).
std::vector<Eigen::Vector3f> VoxelCentroids(const std::vector<Eigen::Vector3f>& points,
                                            const Eigen::Vector3f& origin, float voxel) {
  std::unordered_map<int64_t, int> slot;
  slot.reserve(points.size() / 4 + 16);
  std::vector<Eigen::Vector3d> sum;
  std::vector<int> count;
  for (const Eigen::Vector3f& p : points) {
    const Eigen::Vector3f c = ((p - origin) / voxel).array().floor();
    if ((c.array() < 0).any() || (c.array() >= static_cast<float>(kKeyCells)).any()) continue;
    const int64_t key = (static_cast<int64_t>(c.x()) << (2 * kKeyBits)) |
                        (static_cast<int64_t>(c.y()) << kKeyBits) | static_cast<int64_t>(c.z());
    auto [it, added] = slot.emplace(key, static_cast<int>(sum.size()));
    if (added) {
      sum.emplace_back(Eigen::Vector3d::Zero());
      count.push_back(0);
    }
    sum[it->second] += p.cast<double>();
    ++count[it->second];
  }
  std::vector<Eigen::Vector3f> centroids(sum.size());
  for (size_t i = 0; i < sum.size(); ++i) centroids[i] = (sum[i] / count[i]).cast<float>();
  return centroids;
}

// Least-squares refits: the plane through the points within `threshold` of the last one, its
// normal the scatter's smallest axis, kept on the side of the first. The inliers and their RMS
// distance to the final plane.
struct Fit {
  Plane plane;
  int64_t inliers = 0;
  double rms_m = 0;
};
Fit Refit(const std::vector<Eigen::Vector3f>& points, const std::vector<int>* subset, Plane plane,
          double threshold, int rounds) {
  auto for_each = [&](auto&& f) {
    if (subset == nullptr) {
      for (const Eigen::Vector3f& p : points) f(p);
    } else {
      for (int i : *subset) f(points[i]);
    }
  };
  for (int round = 0; round < rounds; ++round) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    int64_t n = 0;
    for_each([&](const Eigen::Vector3f& p) {
      if (std::abs(plane.Height(p)) > threshold) return;
      const Eigen::Vector3d q = p.cast<double>();
      sum += q;
      outer += q * q.transpose();
      ++n;
    });
    if (n < 3) break;
    const Eigen::Vector3d mean = sum / n;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(outer / n - mean * mean.transpose());
    Eigen::Vector3d normal = eigen.eigenvectors().col(0);
    if (normal.dot(plane.normal) < 0) normal = -normal;
    plane = Plane::Through(mean, normal);
  }
  Fit fit{plane, 0, 0};
  double squares = 0;
  for_each([&](const Eigen::Vector3f& p) {
    const double h = plane.Height(p);
    if (std::abs(h) > threshold) return;
    squares += h * h;
    ++fit.inliers;
  });
  fit.rms_m = fit.inliers > 0 ? std::sqrt(squares / fit.inliers) : 0;
  return fit;
}

struct Candidate {
  Plane plane;
  int64_t inliers = 0;  // voxels
  double below_fraction = 0;
  bool up = false;  // within up_cone_rad of request.up_W
};

// Each plane's side: the cameras', else the cloud's; then how much of the cloud lies below it.
void OrientAndScore(const std::vector<Eigen::Vector3f>& voxels, const SupportPlaneRequest& request,
                    const SupportPlaneOptions& options, Candidate* c) {
  int cameras = 0;
  for (const Eigen::Vector3d& v : request.viewpoints_W) {
    const double h = c->plane.Height(v);
    cameras += h > 0 ? 1 : (h < 0 ? -1 : 0);
  }
  int64_t above = 0, below = 0;
  for (const Eigen::Vector3f& p : voxels) {
    const double h = c->plane.Height(p);
    above += h > options.side_margin_m;
    below += h < -options.side_margin_m;
  }
  if (cameras < 0 || (cameras == 0 && below > above)) {
    c->plane = {-c->plane.normal, -c->plane.offset};
    std::swap(above, below);
  }
  c->below_fraction = above + below > 0 ? static_cast<double>(below) / (above + below) : 0.0;
  c->up = request.up_W && request.up_W->norm() > 0 &&
          c->plane.normal.dot(request.up_W->normalized()) >= std::cos(options.up_cone_rad);
}

// RANSAC's plane through `remaining` (voxel indices): its hypotheses are scored on an even share
// of them (its cost is iterations x points). None when it finds no plane.
std::optional<Plane> SamplePlane(const std::vector<Eigen::Vector3f>& voxels,
                                 const std::vector<int>& remaining,
                                 const SupportPlaneOptions& options) {
  const size_t stride =
      std::max<size_t>(1, (remaining.size() + options.ransac_points - 1) / options.ransac_points);
  PclCloud::Ptr cloud(new PclCloud);
  cloud->reserve(remaining.size() / stride + 1);
  for (size_t j = 0; j < remaining.size(); j += stride) {
    const Eigen::Vector3f& v = voxels[remaining[j]];
    cloud->push_back({v.x(), v.y(), v.z()});
  }
  pcl::SampleConsensusModelPlane<pcl::PointXYZ>::Ptr model(
      new pcl::SampleConsensusModelPlane<pcl::PointXYZ>(cloud));
  pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, options.ransac_threshold_m);
  ransac.setMaxIterations(options.ransac_iterations);
  ransac.setNumberOfThreads(-1);  // one thread: the sampler's sequence, and so the result, fixed
  if (!ransac.computeModel()) return std::nullopt;
  Eigen::VectorXf coefficients;
  ransac.getModelCoefficients(coefficients);
  if (coefficients.size() != 4) return std::nullopt;
  const Eigen::Vector3d n = coefficients.head<3>().cast<double>();
  if (!(n.norm() > 0)) return std::nullopt;
  return Plane{n.normalized(), coefficients[3] / n.norm()};
}

// Planes one after the other, each on the voxels the earlier ones left, of at least `needed`
// voxels each; RANSAC samples each, the refit uses all its voxels.
std::vector<Candidate> ExtractPlanes(const std::vector<Eigen::Vector3f>& voxels, int64_t needed,
                                     const SupportPlaneRequest& request,
                                     const SupportPlaneOptions& options) {
  std::vector<Candidate> candidates;
  std::vector<int> remaining(voxels.size());
  for (size_t i = 0; i < voxels.size(); ++i) remaining[i] = static_cast<int>(i);
  for (int k = 0; k < options.max_planes && static_cast<int64_t>(remaining.size()) >= needed; ++k) {
    const std::optional<Plane> sampled = SamplePlane(voxels, remaining, options);
    if (!sampled) break;
    const Fit fit = Refit(voxels, &remaining, *sampled, options.ransac_threshold_m, 2);
    if (fit.inliers < needed) break;
    Candidate c{fit.plane, fit.inliers};
    std::vector<int> rest;
    for (int i : remaining) {
      if (std::abs(c.plane.Height(voxels[i])) > options.ransac_threshold_m) rest.push_back(i);
    }
    remaining.swap(rest);
    OrientAndScore(voxels, request, options, &c);
    candidates.push_back(c);
    // A later plane is smaller: none can beat a support that is also near up_W (or without one).
    if (c.below_fraction <= options.max_below_fraction && (c.up || !request.up_W)) break;
  }
  return candidates;
}

// The largest plane with the cloud on its side, one near up_W first; else the largest of all,
// with a warning in *warning.
const Candidate& ChooseSupport(const std::vector<Candidate>& candidates,
                               const SupportPlaneOptions& options, std::string* warning) {
  const Candidate* chosen = nullptr;
  for (const Candidate& c : candidates) {
    if (c.below_fraction > options.max_below_fraction) continue;
    if (chosen == nullptr || (c.up && !chosen->up) ||
        (c.up == chosen->up && c.inliers > chosen->inliers)) {
      chosen = &c;
    }
  }
  if (chosen != nullptr) return *chosen;
  chosen = &*std::max_element(
      candidates.begin(), candidates.end(),
      [](const Candidate& a, const Candidate& b) { return a.inliers < b.inliers; });
  *warning = absl::StrFormat(
      ": warning: each of the %d planes found has more than %.0f%% of the cloud below it; took "
      "the largest (%.0f%% below)",
      candidates.size(), 100 * options.max_below_fraction, 100 * chosen->below_fraction);
  return *chosen;
}

}  // namespace

SupportPlane EstimateSupportPlane(const PointCloud& cloud_W, const SupportPlaneRequest& request,
                                  const SupportPlaneOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  SupportPlane out;
  const bool bounded = !request.workspace_W.isEmpty();
  auto finish = [&]() {
    out.runtime_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return out;
  };
  auto fall_back = [&](const std::string& why) {
    out.plane = Plane::Horizontal(bounded ? request.workspace_W.min().z() : 0.0);
    out.inliers = 0;
    out.rms_m = 0;
    out.fallback = true;
    out.source = absl::StrFormat("workspace-floor: warning: %s; the table is taken as z = %.3f m",
                                 why, -out.plane.offset);
    return finish();
  };

  Eigen::AlignedBox3f box;
  if (bounded) {
    const Eigen::Vector3d grow = Eigen::Vector3d::Constant(options.workspace_margin_m);
    box = Eigen::AlignedBox3d(request.workspace_W.min() - grow, request.workspace_W.max() + grow)
              .cast<float>();
  }
  std::vector<Eigen::Vector3f> points;
  points.reserve(cloud_W.size());
  Eigen::AlignedBox3f extent;
  for (const Eigen::Vector3f& p : cloud_W.points) {
    if (!p.allFinite() || (bounded && !box.contains(p))) continue;
    points.push_back(p);
    extent.extend(p);
  }
  if (points.size() < 3) {
    return fall_back(absl::StrFormat("%d cloud points in the workspace", points.size()));
  }
  const std::vector<Eigen::Vector3f> voxels =
      VoxelCentroids(points, extent.min(), static_cast<float>(options.voxel_size_m));
  const int64_t needed = std::max<int64_t>(
      {options.min_inliers, 3,
       static_cast<int64_t>(std::ceil(options.min_inlier_fraction * voxels.size()))});
  const std::vector<Candidate> candidates = ExtractPlanes(voxels, needed, request, options);
  if (candidates.empty()) {
    return fall_back(absl::StrFormat("no plane of at least %d voxels of %g m among %d", needed,
                                     options.voxel_size_m, voxels.size()));
  }
  std::string warning;
  const Candidate& chosen = ChooseSupport(candidates, options, &warning);
  const Fit fit =
      Refit(points, nullptr, chosen.plane, options.refit_threshold_m, options.refit_rounds);
  if (fit.inliers < 3) return fall_back("the chosen plane lost its points in the refit");
  out.plane = fit.plane;
  out.inliers = fit.inliers;
  out.rms_m = fit.rms_m;
  out.fallback = false;
  out.source = "ransac" + warning;
  return finish();
}

}  // namespace p2a::grasp
