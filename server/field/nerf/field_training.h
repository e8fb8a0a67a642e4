// The RGB field's training schedule and the surface cloud it renders from its training views,
// written once for the server's RgbField and for p2a-nerf-bench on the GPU machine (which trains
// benchmark packs without the image libraries). Standard library only.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "server/field/nerf/nerf_trainer.h"

namespace p2a::nerf {

// geometry_iterations on L_rgb only, then joint_iterations with L_rel too (the paper: 200 + 100).
struct Schedule {
  int geometry_iterations = 200;
  int joint_iterations = 100;
  int rays = 4096;
  int total() const { return geometry_iterations + joint_iterations; }
  // `iterations` split as the paper's 200 of 300: two thirds geometry only, then joint.
  static Schedule OfTotal(int iterations, int rays);
};

// Steps the trainer through up to `iterations` more iterations of `schedule` (fewer where it
// ends); relevancy trains in the joint phase when `relevancy` (some view has a mask). `stats`
// (may be null) gets the last step's. False when a step fails.
bool TrainOnSchedule(NerfTrainer* trainer, const Schedule& schedule, int iterations, bool relevancy,
                     StepStats* stats);
// `iterations` relevancy-only steps (a prompt added after the scan): the geometry stays.
bool TrainRelevancyOnly(NerfTrainer* trainer, int rays, int iterations, StepStats* stats);

struct SurfaceView {
  CameraIntrinsics camera;
  Pose34f X_WC;
};

// Points of the rendered surface, with colour, the view each came from, and kRelChannels
// relevancy values per point.
struct SurfaceCloud {
  std::vector<Vec3f> points_W;
  std::vector<uint8_t> rgb;      // 3 per point
  std::vector<int32_t> view;     // index into the views it was rendered from
  std::vector<float> relevancy;  // kRelChannels per point
  size_t size() const { return points_W.size(); }
};

// Every stride-th pixel of each training view where the rendered opacity reaches min_opacity.
// Stride 4 at 640x360 keeps ~4 mm between a view's points at half a metre, what the grasp
// generator down-samples to anyway; ten overlapping views fill in between.
struct SurfaceOptions {
  int stride = 4;
  float min_opacity = 0.9f;
  // A point that floater_views other views see through (it lies more than floater_margin_m in
  // front of the surface they render around its projection) is a floater and dropped: free
  // space near one camera is constrained by few views. 0 keeps every point.
  int floater_views = 2;
  float floater_margin_m = 0.01f;
};

// The surface's pixels unprojected at their median depth and kept inside `crop`; relevancy
// queried at the points. False when the backend fails.
bool RenderSurface(NerfTrainer* trainer, const std::vector<SurfaceView>& views,
                   const SurfaceOptions& options, const Box& crop, SurfaceCloud* out);

// The floater test of SurfaceOptions on a cloud rendered from `views` with options.stride (each
// view's depth read back from its own points); relevancy, where present, is kept in step.
// Returns the number of points dropped.
size_t DropFloaters(const std::vector<SurfaceView>& views, const SurfaceOptions& options,
                    SurfaceCloud* cloud);

// Both return an error message, empty on success. The file keeps the first `channels` relevancy
// channels (the reader leaves the others 0), each in steps of 1/255 of its peak, to travel
// back from the GPU machine compactly.
std::string WriteSurfaceCloud(const SurfaceCloud& cloud, int channels, const std::string& path);
std::string ReadSurfaceCloud(const std::string& path, SurfaceCloud* cloud);

}  // namespace p2a::nerf
