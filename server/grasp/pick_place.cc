#include "server/grasp/pick_place.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "absl/strings/str_format.h"
#include "server/grasp/clusters.h"

namespace p2a::grasp {
namespace {

constexpr double kHeldSearchM = 0.02;

}  // namespace

absl::StatusOr<HeldObject> FindHeldObject(const PointCloud& cloud_W,
                                          const Eigen::AlignedBox3d& workspace_W,
                                          const Plane& support, const Eigen::Vector3d& held_W,
                                          const HeldObjectOptions& options) {
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector3f& p : cloud_W.points) {
    const Eigen::Vector3d q = p.cast<double>();
    if (support.Height(q) > options.table_band_m && workspace_W.contains(q)) points.push_back(q);
  }
  int seed = -1;
  double nearest = kHeldSearchM;
  for (size_t i = 0; i < points.size(); ++i) {
    const double d = (points[i] - held_W).norm();
    if (d < nearest) std::tie(nearest, seed) = std::tuple(d, static_cast<int>(i));
  }
  if (seed < 0) {
    return absl::NotFoundError(absl::StrFormat(
        "no cloud point above the table within %g m of the grasp at (%.3f, %.3f, %.3f)",
        kHeldSearchM, held_W.x(), held_W.y(), held_W.z()));
  }
  const std::vector<int> component = ConnectedComponents(points, options.link_m);
  // Its extent in the table's frame: along two in-plane axes and the normal.
  const Eigen::Vector3d& n = support.normal;
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  Eigen::AlignedBox2d footprint;
  HeldObject held;
  for (size_t i = 0; i < points.size(); ++i) {
    if (component[i] != component[seed]) continue;
    footprint.extend(Eigen::Vector2d(u.dot(points[i]), v.dot(points[i])));
    held.height_m = std::max(held.height_m, support.Height(points[i]));
  }
  const Eigen::Vector2d centre = footprint.center();
  held.bottom_W = support.Project(centre.x() * u + centre.y() * v);
  for (size_t i = 0; i < points.size(); ++i) {
    if (component[i] != component[seed]) continue;
    ++held.points;
    const Eigen::Vector3d d = points[i] - held.bottom_W;
    held.footprint_radius_m = std::max(held.footprint_radius_m, (d - d.dot(n) * n).norm());
  }
  return held;
}

absl::StatusOr<PickPlacePlan> PlanPickPlace(const PointCloud& cloud_W,
                                            const PickPlaceRequest& request,
                                            const PickPlaceOptions& options) {
  PickPlacePlan plan;
  const Eigen::Vector3d held_W = request.X_WG.translation();
  absl::StatusOr<HeldObject> held = FindHeldObject(cloud_W, request.place.workspace_W,
                                                   request.place.support, held_W, options.held);
  if (!held.ok()) return held.status();
  plan.held = *held;
  PlaceOptions place = options.place;
  // A footprint of a few points (a flat object) still needs a disk the place check can sample.
  place.footprint_radius_m = std::max(held->footprint_radius_m, 2.5 * place.voxel_size_m);
  place.object_height_m = held->height_m;
  place.grasp_height_m = request.place.support.Height(held_W);
  place.grasp_depth_m = request.grasp_depth_m;
  // Spots anywhere in that region, the most relevant first: its peak may lie at its edge (a
  // plate's rim, beside the bread on it), where the footprint is not flat.
  place.relevant_fraction = options.region_fraction;
  // Only the place prompt's heaviest connected region: views that confused the target with
  // something else leave relevancy there too, in a region of its own.
  auto channel = cloud_W.channels.find(request.place.relevancy_channel);
  if (channel == cloud_W.channels.end() || channel->second.size() != cloud_W.size()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "place.relevancy_channel: the cloud has no channel \"%s\" with one value per point",
        request.place.relevancy_channel));
  }
  const RelevantRegions regions =
      FindRelevantRegions(cloud_W, channel->second, request.place.workspace_W,
                          options.region_fraction, options.region_link_m);
  // The regions by the relevancy they hold; spots from the first with room for the object.
  std::vector<double> mass(regions.count, 0.0);
  for (size_t i = 0; i < regions.indices.size(); ++i) {
    mass[regions.component[i]] += channel->second[regions.indices[i]];
  }
  std::vector<int> order(regions.count);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return mass[a] > mass[b]; });
  if (static_cast<int>(order.size()) > options.max_regions) order.resize(options.max_regions);
  PointCloud region = cloud_W;
  std::vector<float>& values = region.channels[request.place.relevancy_channel];
  absl::StatusOr<PlaceResult> spots = PlaceResult{{}, "the place channel is zero everywhere"};
  for (int r : order) {
    std::fill(values.begin(), values.end(), 0.f);
    for (size_t i = 0; i < regions.indices.size(); ++i) {
      if (regions.component[i] == r)
        values[regions.indices[i]] = channel->second[regions.indices[i]];
    }
    spots = FindPlacePoses(region, request.place, place);
    if (!spots.ok()) return spots.status();
    if (!spots->poses.empty()) break;
  }
  int unreachable = 0;
  for (const PlacePose& spot : spots->poses) {
    PlaceMotion m;
    m.spot = spot;
    const Eigen::Vector3d& up = request.place.support.normal;
    m.X_WG = RigidTransform(request.X_WG.rotation(),
                            held_W + (spot.spot_W - held->bottom_W) + place.release_gap_m * up);
    m.robot = RobotPosesFor(place.gripper, m.X_WG, request.grasp_depth_m, 0);
    m.robot.X_WT_pregrasp = RigidTransform(
        m.robot.X_WT.rotation(), m.robot.X_WT.translation() + place.preplace_distance_m * up);
    if ((m.robot.X_WF.translation() - request.place.base_W).norm() > request.place.reach_m) {
      ++unreachable;
      continue;
    }
    plan.places.push_back(std::move(m));
  }
  if (plan.places.empty()) {
    plan.empty_reason =
        spots->poses.empty()
            ? spots->empty_reason
            : absl::StrFormat("all %d spots put the flange out of reach", unreachable);
  }
  return plan;
}

}  // namespace p2a::grasp
