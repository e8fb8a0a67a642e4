#include "server/grasp/place.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/str_format.h"

namespace p2a::grasp {
namespace {

using PclCloud = pcl::PointCloud<pcl::PointXYZI>;

absl::Status Validate(const PlaceOptions& o) {
  if (absl::Status s = o.gripper.Validate(); !s.ok()) return s;
  const std::pair<const char*, double> positive[] = {{"footprint_radius_m", o.footprint_radius_m},
                                                     {"object_height_m", o.object_height_m},
                                                     {"voxel_size_m", o.voxel_size_m},
                                                     {"max_tilt_rad", o.max_tilt_rad},
                                                     {"max_roughness_m", o.max_roughness_m},
                                                     {"relevant_fraction", o.relevant_fraction}};
  for (const auto& [field, value] : positive) {
    if (!(value > 0)) {
      return absl::InvalidArgumentError(
          absl::StrFormat("options.%s must be > 0, got %g", field, value));
    }
  }
  if (!(o.footprint_radius_m > 2 * o.voxel_size_m)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("options.footprint_radius_m must exceed 2 * voxel_size_m = %g, got %g",
                        2 * o.voxel_size_m, o.footprint_radius_m));
  }
  if (!(o.min_support > 0 && o.min_support <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrFormat("options.min_support must be in (0, 1], got %g", o.min_support));
  }
  if (o.max_poses < 1) {
    return absl::InvalidArgumentError(
        absl::StrFormat("options.max_poses must be >= 1, got %d", o.max_poses));
  }
  return absl::OkStatus();
}

// The table stays in: it is the surface most things are put down on.
PclCloud::Ptr CropToWorkspace(const PointCloud& cloud_W, const std::vector<float>& relevancy,
                              const PlaceRequest& request, const PlaceOptions& options) {
  PclCloud::Ptr cropped(new PclCloud);
  const Eigen::AlignedBox3f box = request.workspace_W.cast<float>();
  for (size_t i = 0; i < cloud_W.size(); ++i) {
    const Eigen::Vector3f& p = cloud_W.points[i];
    const Eigen::Vector3f q(p.x(), p.y(), std::max(p.z(), box.min().z()));
    if (request.support.Height(p) < -options.max_roughness_m || !box.contains(q)) continue;
    pcl::PointXYZI v;
    v.x = p.x();
    v.y = p.y();
    v.z = p.z();
    v.intensity = relevancy[i];
    cropped->push_back(v);
  }
  return cropped;
}

PclCloud::Ptr Downsample(const PclCloud::Ptr& cropped, double voxel_size_m) {
  PclCloud::Ptr cloud(new PclCloud);
  pcl::VoxelGrid<pcl::PointXYZI> grid;
  grid.setInputCloud(cropped);
  const float leaf = static_cast<float>(voxel_size_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*cloud);
  return cloud;
}

// The candidate spots: the points of at least relevant_fraction of the highest relevancy, most
// relevant first; none when the relevancy is zero everywhere.
std::vector<int> CandidateSpots(const PclCloud& cloud, const PlaceOptions& options) {
  float top = 0;
  for (const pcl::PointXYZI& p : cloud) top = std::max(top, p.intensity);
  std::vector<int> order;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (top > 0 && cloud[i].intensity >= options.relevant_fraction * top) {
      order.push_back(static_cast<int>(i));
    }
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return cloud[a].intensity > cloud[b].intensity; });
  return order;
}

// The plane through the points within footprint_radius_m of a spot.
struct Footprint {
  size_t points = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // on the support's side
  double tilt_rad = 0;                                // from the support's normal
  double roughness_m = 0;                             // rms distance of the points to the plane
};

Footprint FitFootprint(const PclCloud& cloud, const pcl::search::KdTree<pcl::PointXYZI>& tree,
                       int spot, const Plane& support, const PlaceOptions& options) {
  std::vector<int> near;
  std::vector<float> distances;
  tree.radiusSearch(cloud[spot], options.footprint_radius_m, near, distances);
  Footprint f;
  f.points = near.size();
  for (int i : near) f.mean += cloud[i].getVector3fMap().cast<double>();
  f.mean /= static_cast<double>(near.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i : near) {
    const Eigen::Vector3d d = cloud[i].getVector3fMap().cast<double>() - f.mean;
    scatter += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter / near.size());
  f.normal = eigen.eigenvectors().col(0);
  if (f.normal.dot(support.normal) < 0) f.normal = -f.normal;
  f.tilt_rad = std::acos(std::clamp(f.normal.dot(support.normal), -1.0, 1.0));
  f.roughness_m = std::sqrt(std::max(0.0, eigen.eigenvalues()(0)));
  return f;
}

// Nothing in the cylinder the object will fill above the footprint.
bool IsFree(const PclCloud& cloud, const pcl::search::KdTree<pcl::PointXYZI>& tree, int spot,
            const Footprint& footprint, const PlaceOptions& options) {
  const double r = options.footprint_radius_m, h = options.object_height_m;
  const Eigen::Vector3d& n = footprint.normal;
  std::vector<int> near;
  std::vector<float> distances;
  tree.radiusSearch(cloud[spot], std::sqrt(r * r + h * h), near, distances);
  for (int i : near) {
    const Eigen::Vector3d d = cloud[i].getVector3fMap().cast<double>() - footprint.mean;
    const double up = d.dot(n);
    if (up > 3 * options.max_roughness_m && up < h && (d - up * n).norm() < r) return false;
  }
  return true;
}

// The release on a flat, free footprint: approach down the normal; close across the direction
// from the base, as a Panda reaching forward holds things.
PlacePose ReleaseOn(const Footprint& footprint, double relevancy, const PlaceRequest& request,
                    const PlaceOptions& options) {
  const Eigen::Vector3d& spot = footprint.mean;
  const Eigen::Vector3d& n = footprint.normal;
  PlacePose pose;
  pose.spot_W = spot;
  pose.normal_W = n;
  pose.relevancy = relevancy;
  pose.tilt_rad = footprint.tilt_rad;
  pose.roughness_m = footprint.roughness_m;
  Eigen::Vector3d radial = spot - request.base_W;
  radial -= radial.dot(n) * n;
  if (radial.norm() < 1e-6) radial = n.unitOrthogonal();
  Eigen::Matrix3d R_WG;
  R_WG.col(0) = -n;
  R_WG.col(1) = n.cross(radial.normalized());
  R_WG.col(2) = R_WG.col(0).cross(R_WG.col(1));
  pose.X_WG = RigidTransform(R_WG, spot + (options.grasp_height_m + options.release_gap_m) * n);
  pose.robot =
      RobotPosesFor(options.gripper, pose.X_WG, options.grasp_depth_m, options.preplace_distance_m);
  return pose;
}

}  // namespace

absl::StatusOr<PlaceResult> FindPlacePoses(const PointCloud& cloud_W, const PlaceRequest& request,
                                           const PlaceOptions& options) {
  if (absl::Status s = Validate(options); !s.ok()) return s;
  if (request.workspace_W.isEmpty()) {
    return absl::InvalidArgumentError("request.workspace_W is empty");
  }
  auto channel = cloud_W.channels.find(request.relevancy_channel);
  if (channel == cloud_W.channels.end() || channel->second.size() != cloud_W.size()) {
    return absl::InvalidArgumentError(
        absl::StrFormat("request.relevancy_channel: the cloud has no channel \"%s\" with one "
                        "value per point",
                        request.relevancy_channel));
  }
  PlaceResult result;
  const PclCloud::Ptr cropped = CropToWorkspace(cloud_W, channel->second, request, options);
  if (cropped->empty()) {
    result.empty_reason = "no cloud points inside the workspace";
    return result;
  }
  const PclCloud::Ptr cloud = Downsample(cropped, options.voxel_size_m);
  pcl::search::KdTree<pcl::PointXYZI> tree(false);
  tree.setInputCloud(cloud);
  const std::vector<int> order = CandidateSpots(*cloud, options);
  if (order.empty()) {
    result.empty_reason = absl::StrFormat("channel \"%s\" is zero everywhere in the workspace",
                                          request.relevancy_channel);
    return result;
  }

  const double r = options.footprint_radius_m;
  const double expected = M_PI * r * r / (options.voxel_size_m * options.voxel_size_m);
  int not_flat = 0, occupied = 0, unreachable = 0;
  for (int candidate : order) {
    if (static_cast<int>(result.poses.size()) >= options.max_poses) break;
    const Eigen::Vector3d c = (*cloud)[candidate].getVector3fMap().cast<double>();
    bool spaced = true;
    for (const PlacePose& p : result.poses) spaced &= (p.spot_W - c).norm() >= options.spacing_m;
    if (!spaced) continue;
    if ((c - request.base_W).norm() > request.reach_m) {
      ++unreachable;
      continue;
    }
    // Flat: the footprint's points fit a plane near the table's tilt closely and cover most of it.
    const Footprint footprint = FitFootprint(*cloud, tree, candidate, request.support, options);
    if (footprint.points < options.min_support * expected ||
        footprint.tilt_rad > options.max_tilt_rad ||
        footprint.roughness_m > options.max_roughness_m) {
      ++not_flat;
      continue;
    }
    if (!IsFree(*cloud, tree, candidate, footprint, options)) {
      ++occupied;
      continue;
    }
    const PlacePose pose = ReleaseOn(footprint, (*cloud)[candidate].intensity, request, options);
    if ((pose.robot.X_WF.translation() - request.base_W).norm() > request.reach_m) {
      ++unreachable;
      continue;
    }
    result.poses.push_back(pose);
  }
  if (result.poses.empty()) {
    result.empty_reason = absl::StrFormat(
        "no free, flat, reachable spot among %d relevant points: %d not flat, %d occupied, %d "
        "out of reach",
        order.size(), not_flat, occupied, unreachable);
  }
  return result;
}

}  // namespace p2a::grasp
