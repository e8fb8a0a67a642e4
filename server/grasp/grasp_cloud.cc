#include "server/grasp/grasp_cloud.h"

#include <pcl/features/normal_3d_omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <thread>

#include "absl/strings/str_format.h"

namespace p2a::grasp {
namespace {

using PclPoint = pcl::PointXYZINormal;
using PclCloud = pcl::PointCloud<PclPoint>;

constexpr float kBucketSize = 0.02f;

int Threads(int requested) {
  return requested > 0 ? requested : std::max(1u, std::thread::hardware_concurrency());
}

// The request's relevancy channel; none without one.
absl::StatusOr<const std::vector<float>*> RelevancyChannel(const PointCloud& cloud_W,
                                                           const GraspRequest& request) {
  if (request.relevancy_channel.empty()) return nullptr;
  auto it = cloud_W.channels.find(request.relevancy_channel);
  if (it == cloud_W.channels.end()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "request.relevancy_channel: the cloud has no channel \"%s\"", request.relevancy_channel));
  }
  if (it->second.size() != cloud_W.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("cloud channel \"%s\" has %d values for %d points",
                        request.relevancy_channel, it->second.size(), cloud_W.size()));
  }
  return &it->second;
}

// The channel naming each point's camera, for a cloud without normals; none with normals.
absl::StatusOr<const std::vector<float>*> ViewChannel(const PointCloud& cloud_W,
                                                      const GraspRequest& request) {
  if (!cloud_W.normals.empty()) {
    if (cloud_W.normals.size() == cloud_W.size()) return nullptr;
    return absl::InvalidArgumentError(absl::StrFormat("cloud has %d normals for %d points",
                                                      cloud_W.normals.size(), cloud_W.size()));
  }
  auto it = cloud_W.channels.find(std::string(kViewChannel));
  if (it == cloud_W.channels.end() || it->second.size() != cloud_W.size()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "the cloud has neither normals nor a \"%s\" channel: cannot orient normals toward "
        "the cameras that saw the points",
        kViewChannel));
  }
  const std::vector<float>* views = &it->second;
  for (size_t i = 0; i < views->size(); ++i) {
    const float v = (*views)[i];
    if (!(v >= 0 && v < request.viewpoints_W.size())) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "cloud channel \"%s\"[%d] = %g is not an index into request.viewpoints_W (%d)",
          kViewChannel, i, v, request.viewpoints_W.size()));
    }
  }
  return views;
}

// Crop: inside the workspace and above the table band. The side each point was seen from rides
// along in its normal fields and is averaged per voxel: the input normal (a TSDF's gradient
// points toward the cameras that integrated it), else the direction to the point's camera
// (`views`).
PclCloud::Ptr Crop(const PointCloud& cloud_W, const std::vector<float>* relevancy,
                   const std::vector<float>* views, const GraspRequest& request,
                   const GraspOptions& options) {
  PclCloud::Ptr cropped(new PclCloud);
  const Eigen::AlignedBox3f box = request.workspace_W.cast<float>();
  for (size_t i = 0; i < cloud_W.size(); ++i) {
    const Eigen::Vector3f& p = cloud_W.points[i];
    if (request.support.Height(p) <= options.table_band_m || !box.contains(p)) continue;
    PclPoint q;
    q.x = p.x();
    q.y = p.y();
    q.z = p.z();
    q.intensity = relevancy ? (*relevancy)[i] : 0.f;
    const Eigen::Vector3f n =
        views == nullptr
            ? cloud_W.normals[i]
            : (request.viewpoints_W[static_cast<size_t>((*views)[i])].cast<float>() - p)
                  .normalized();
    q.normal_x = n.x();
    q.normal_y = n.y();
    q.normal_z = n.z();
    q.curvature = 0;
    cropped->push_back(q);
  }
  return cropped;
}

PclCloud::Ptr Downsample(const PclCloud::Ptr& cropped, double voxel_size_m) {
  PclCloud::Ptr voxels(new PclCloud);
  pcl::VoxelGrid<PclPoint> grid;
  grid.setInputCloud(cropped);
  const float leaf = static_cast<float>(voxel_size_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*voxels);
  return voxels;
}

pcl::PointCloud<pcl::Normal> EstimateNormals(const PclCloud::Ptr& voxels,
                                             const GraspOptions& options) {
  pcl::search::KdTree<PclPoint>::Ptr tree(new pcl::search::KdTree<PclPoint>(false));
  tree->setInputCloud(voxels);
  pcl::PointCloud<pcl::Normal> estimated;
  pcl::NormalEstimationOMP<PclPoint, pcl::Normal> estimation(Threads(options.threads));
  estimation.setInputCloud(voxels);
  estimation.setSearchMethod(tree);
  estimation.setRadiusSearch(options.normal_radius_m);
  estimation.compute(estimated);
  return estimated;
}

}  // namespace

struct GraspCloud::Index {
  PclCloud::Ptr cloud{new PclCloud};
  pcl::search::KdTree<PclPoint> tree{false};
  // Point buckets for box queries: bucket b holds order[begin[b]..begin[b + 1]).
  std::vector<Eigen::Vector3f> bucket_centers;
  std::vector<int> bucket_begin;
  std::vector<int> order;

  // Buckets of `points`: sorted by their coarse cell of a grid from `origin`.
  void BuildBuckets(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& origin);
};

void GraspCloud::Index::BuildBuckets(const std::vector<Eigen::Vector3f>& points,
                                     const Eigen::Vector3f& origin) {
  auto cell = [&](const Eigen::Vector3f& p) {
    const Eigen::Vector3i c = ((p - origin) / kBucketSize).array().floor().cast<int>();
    return (static_cast<int64_t>(c.z()) * 4096 + c.y()) * 4096 + c.x();
  };
  std::vector<int64_t> keys(points.size());
  for (size_t i = 0; i < keys.size(); ++i) keys[i] = cell(points[i]);
  order.resize(keys.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return keys[a] != keys[b] ? keys[a] < keys[b] : a < b; });
  for (size_t i = 0; i < order.size(); ++i) {
    if (i == 0 || keys[order[i]] != keys[order[i - 1]]) {
      const Eigen::Vector3f p = points[order[i]];
      const Eigen::Vector3f corner =
          origin + kBucketSize * ((p - origin) / kBucketSize).array().floor().matrix();
      bucket_centers.push_back(corner + Eigen::Vector3f::Constant(kBucketSize / 2));
      bucket_begin.push_back(static_cast<int>(i));
    }
  }
  bucket_begin.push_back(static_cast<int>(order.size()));
}

GraspCloud::GraspCloud() : index_(std::make_unique<Index>()) {}
GraspCloud::GraspCloud(GraspCloud&&) noexcept = default;
GraspCloud& GraspCloud::operator=(GraspCloud&&) noexcept = default;
GraspCloud::~GraspCloud() = default;

absl::StatusOr<GraspCloud> GraspCloud::Build(const PointCloud& cloud_W, const GraspRequest& request,
                                             const GraspOptions& options) {
  const absl::StatusOr<const std::vector<float>*> relevancy = RelevancyChannel(cloud_W, request);
  if (!relevancy.ok()) return relevancy.status();
  const absl::StatusOr<const std::vector<float>*> views = ViewChannel(cloud_W, request);
  if (!views.ok()) return views.status();
  const PclCloud::Ptr cropped = Crop(cloud_W, *relevancy, *views, request, options);
  GraspCloud out;
  if (cropped->empty()) return out;
  const PclCloud::Ptr voxels = Downsample(cropped, options.voxel_size_m);
  const pcl::PointCloud<pcl::Normal> estimated = EstimateNormals(voxels, options);

  Index& index = *out.index_;
  for (size_t i = 0; i < voxels->size(); ++i) {
    const PclPoint& v = (*voxels)[i];
    const pcl::Normal& e = estimated[i];
    if (!std::isfinite(e.normal_x)) continue;  // too few neighbours for a plane
    const Eigen::Vector3f p(v.x, v.y, v.z);
    Eigen::Vector3f n(e.normal_x, e.normal_y, e.normal_z);
    const Eigen::Vector3f reference(v.normal_x, v.normal_y, v.normal_z);
    if (n.dot(reference) < 0) n = -n;
    PclPoint q = v;
    q.normal_x = n.x();
    q.normal_y = n.y();
    q.normal_z = n.z();
    q.curvature = e.curvature;
    index.cloud->push_back(q);
    out.points_.push_back(p);
    out.normals_.push_back(n.normalized());
    out.relevancy_.push_back(v.intensity);
    out.max_relevancy_ = std::max(out.max_relevancy_, v.intensity);
  }
  if (out.points_.empty()) return out;
  index.tree.setInputCloud(index.cloud);
  index.BuildBuckets(out.points_, request.workspace_W.cast<float>().min());
  return out;
}

void GraspCloud::RadiusSearch(const Eigen::Vector3f& p_W, float radius_m,
                              std::vector<int>* indices) const {
  indices->clear();
  if (points_.empty()) return;
  PclPoint q;
  q.x = p_W.x();
  q.y = p_W.y();
  q.z = p_W.z();
  std::vector<float> distances;
  index_->tree.radiusSearch(q, radius_m, *indices, distances);
}

void GraspCloud::NearestK(const Eigen::Vector3f& p_W, int k, std::vector<int>* indices) const {
  indices->clear();
  if (points_.empty()) return;
  PclPoint q;
  q.x = p_W.x();
  q.y = p_W.y();
  q.z = p_W.z();
  std::vector<float> distances;
  index_->tree.nearestKSearch(q, std::min<int>(k, static_cast<int>(points_.size())), *indices,
                              distances);
}

bool GraspCloud::AnyPointInBox(const Eigen::Matrix3f& R_WB, const Eigen::Vector3f& center_W,
                               const Eigen::Vector3f& half) const {
  const float bucket_radius = 0.5f * std::sqrt(3.f) * kBucketSize;
  const Eigen::Matrix3f R_BW = R_WB.transpose();
  for (size_t b = 0; b < index_->bucket_centers.size(); ++b) {
    const Eigen::Vector3f c_B = R_BW * (index_->bucket_centers[b] - center_W);
    if ((c_B.cwiseAbs() - half).maxCoeff() > bucket_radius) continue;
    for (int i = index_->bucket_begin[b]; i < index_->bucket_begin[b + 1]; ++i) {
      const Eigen::Vector3f p_B = R_BW * (points_[index_->order[i]] - center_W);
      if ((p_B.cwiseAbs() - half).maxCoeff() < 0) return true;
    }
  }
  return false;
}

}  // namespace p2a::grasp
