// What the server reports for a prompt, from any field's point cloud (RGB-D or RGB): the most
// relevant 3D point after light smoothing, the separate modes of the relevancy with their mass (a
// single answer hides ambiguity), and the multi-view agreement of the answer.
#pragma once

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/camera_pose.h"
#include "common/geometry/pinhole_camera.h"
#include "common/geometry/point_cloud.h"

namespace p2a {

// One view and what the MLLM answered in it.
struct ViewAnswer {
  PinholeCamera camera;
  CameraPose pose;
  cv::Mat depth;  // CV_32FC1 metres for the visibility test; empty: visibility by frustum only
  std::vector<Eigen::Vector2d> points_normalized;  // empty: "not in image"
};

struct AnswerOptions {
  float smoothing_radius_m = 0.02f;  // relevancy averaged over this ball before the argmax
  // false: each point's own relevancy, unaveraged, for the argmax and the modes (the paper's
  // argmax); a sparse_fill still weighs it by its ball's population.
  bool smoothing = true;
  // The answer is its mode's relevancy-weighted centroid and, with views, the candidates are the
  // mode points' local centroids (inside a thin part, off a spike at its rim). false: the peak
  // point itself and, with views, the mode points themselves.
  bool centroid = true;
  int max_modes = 3;
  float mode_threshold = 0.5f;  // a mode's points have smoothed relevancy >= this * the peak
  float mode_link_m = 0.012f;   // points closer than this belong to the same mode
  // With views: candidates are scored by the views' answers at their projections, with masks of
  // this sigma, ignoring views where something lies this much in front of the candidate.
  double vote_sigma_px_at_640 = 4.0;
  double occlusion_tolerance_m = 0.01;
  float candidate_radius_m = 0.01f;  // a candidate is the centroid of the mode points this near
  // A ball holding fewer points than this share of the cloud's median ball population is filled
  // up to it with zero relevancy before the mean: a sparse cluster (an RGB field's fog rendered
  // as surface) then counts less than a well-supported surface. 0: the plain mean (a fused TSDF
  // surface has no fog, and its thin parts are sparse). Without smoothing, a point's own
  // relevancy is weighed by its ball's population over that minimum instead.
  float sparse_fill = 0.f;
};

struct RelevancyMode {
  Eigen::Vector3f peak_W = Eigen::Vector3f::Zero();
  float peak_relevancy = 0;
  float mass = 0;  // share of the relevancy mass above threshold, in [0, 1]; modes sum to 1
  size_t points = 0;
};

struct FieldAnswer {
  // Without views: the relevancy-weighted centroid of the mode that holds the peak (for a thin
  // part it lies inside it), and the cloud point nearest to it; without AnswerOptions::centroid
  // the peak point, both fields equal. With views: the point of the modes that the views' answers
  // agree on most.
  Eigen::Vector3f best_W = Eigen::Vector3f::Zero();
  Eigen::Vector3f surface_W = Eigen::Vector3f::Zero();
  float best_relevancy = 0;          // smoothed (as the options say), at surface_W
  double vote = 0;                   // with views: the mean mask value of the views at best_W
  std::vector<RelevancyMode> modes;  // by decreasing mass; one of them holds best_W
};

// Fails when the cloud is empty or has no channel named `channel`. `views`, when given, are the
// views that supervised the field and their answers: the answer is then the mode point they agree
// on most, always on the surface, where a centroid can fall into a handle's loop.
absl::StatusOr<FieldAnswer> FindAnswer(const PointCloud& cloud, const std::string& channel,
                                       const AnswerOptions& options = {},
                                       const std::vector<ViewAnswer>& views = {});

struct AgreementOptions {
  double tolerance_px_at_640 = 8.0;  // an answer within this of the projection agrees
  double depth_tolerance_m = 0.015;  // the point is seen when the view's depth is within this
};

// Share of the views that see p_W whose own answer lies near its projection; 0 if none sees it.
struct Agreement {
  double score = 0;
  int views_seeing = 0;
  int views_agreeing = 0;
};
Agreement AgreementScore(const Eigen::Vector3f& p_W, const std::vector<ViewAnswer>& views,
                         const AgreementOptions& options = {});

}  // namespace p2a
