// The RGB relevancy field of one session (the paper's RGB mode): a hash-grid NeRF for geometry and
// colour plus a light relevancy head, trained on colour frames alone. Frames join as they are
// captured and training can run between them (geometry needs no MLLM answer); a view's masks join
// when the MLLM answers. The schedule (nerf::Schedule): geometry iterations on L_rgb only, then
// joint iterations with L_rel too. The cloud for grasping is rendered from the training views at
// any iteration (the paper: at 200) and its relevancy queried again at the end.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"
#include "common/io/posed_frame.h"
#include "common/util/compute_device.h"
#include "server/field/nerf/field_training.h"
#include "server/field/nerf/nerf_trainer.h"
#include "server/field/relevancy_field.h"

namespace p2a {

struct RgbFieldOptions {
  nerf::Schedule schedule;  // 200 geometry + 100 joint iterations of 4096 rays
  // The field's box: the workspace grown by xy_margin_m sideways (what the cameras see of the
  // table around it) and floor_margin_m below (the table top inside).
  double xy_margin_m = 0.15;
  double floor_margin_m = 0.03;
  // The cloud: the training views' rendered surface, cropped to the workspace (the table top
  // kept).
  nerf::SurfaceOptions surface;
  // In a session (Refine): iterations trained after each frame joins, while the scan goes on.
  int iterations_per_frame = 10;
  // nerf::DefaultRgbModel: the box's floor, floor_margin_m under the table top, is opaque and
  // what rays that leave through the sides see (the room) is learned. Its box is set here.
  nerf::NerfConfig model = nerf::DefaultRgbModel({});
  ComputeDevice device = ComputeDevice::kCpu;
};

class RgbField final : public RelevancyField {
 public:
  static constexpr int kMaxPrompts = nerf::kRelChannels;
  // AnswerOptions::sparse_fill for this field's clouds: fog that a few views render as surface
  // leaves sparse clusters whose mean relevancy is high (bench/RESULTS.md, Point2Act RGB).
  static constexpr float kAnswerSparseFill = 1.0f;

  // The field's box for a workspace: grown by options.xy_margin_m sideways, floor_margin_m below.
  static nerf::Box FieldBox(const Eigen::AlignedBox3d& workspace_W, const RgbFieldOptions& options);

  // INVALID_ARGUMENT for an empty workspace or prompts out of [1, 8]; FAILED_PRECONDITION for
  // cuda without a device.
  static absl::StatusOr<std::unique_ptr<RgbField>> Create(const Eigen::AlignedBox3d& workspace_W,
                                                          int prompts,
                                                          const RgbFieldOptions& options = {});

  // A colour frame (depth, if any, is ignored); returns its index for AddMask.
  absl::StatusOr<int> AddFrame(const PosedFrame& frame) override;
  // mask: the frame's width * height relevancy in [0, 1] for prompt `prompt`.
  absl::Status AddMask(int frame_index, int prompt, const std::vector<float>& mask) override;
  // A prompt added after the scan; RESOURCE_EXHAUSTED past kMaxPrompts.
  absl::StatusOr<int> AddPrompt() override;

  // Runs up to `iterations` more iterations of the schedule (fewer where it ends); relevancy
  // trains in the joint phase only on views whose masks have arrived.
  absl::Status Train(int iterations);
  // A relevancy-only refit (a prompt added after the scan): the geometry stays as it is.
  absl::Status TrainRelevancy(int iterations);
  bool done() const { return iteration() >= total_iterations(); }
  int iteration() const { return trainer_->iteration(); }
  int total_iterations() const { return options_.schedule.total(); }

  // Trains iterations_per_frame more iterations of the schedule.
  absl::Status Refine() override { return Train(options_.iterations_per_frame); }
  // The surface seen by the training views, with colours, a "view" channel (which view each
  // point came from) and relevancy_<prompt> channels, once the schedule has run to its end (and
  // the relevancy has been refitted to masks that came after it).
  absl::StatusOr<PointCloud> ExtractCloud() override;
  int max_prompts() const override { return kMaxPrompts; }
  cv::Mat ViewDepth(const PointCloud& cloud, int frame_index) const override;
  // The cloud of a rendered surface: colours, a "view" channel and relevancy_<p> channels for
  // the first `prompts` channels (zero where `has_relevancy` is false: no mask has arrived).
  static PointCloud ToPointCloud(const nerf::SurfaceCloud& surface, int prompts,
                                 bool has_relevancy);
  // The depth (camera z, CV_32FC1 at the camera's size, 0 where unknown) that the RGB field's
  // cloud shows in training view `view`: its points from that view, each filling the
  // stride x stride block it was rendered for. An RGB session's views have no sensor depth;
  // this gives the answer's vote its occlusion test back.
  static cv::Mat RenderedDepth(const PointCloud& cloud, int view, const PinholeCamera& camera,
                               const CameraPose& pose, int stride);
  // The box the cloud is cropped to: the workspace and the table top under it.
  static nerf::Box CloudCrop(const Eigen::AlignedBox3d& workspace_W);
  // Renders a view: depth (camera z, 0 where empty) and opacity, at full resolution.
  absl::StatusOr<nerf::RenderResult> Render(const PinholeCamera& camera, const CameraPose& pose,
                                            int stride = 1);

  int frames() const { return static_cast<int>(frames_.size()); }
  int prompts() const { return prompts_; }
  const std::vector<CameraPose>& poses() const { return frames_; }
  nerf::NerfTrainer& trainer() { return *trainer_; }
  const nerf::StepStats& last_stats() const { return last_stats_; }

 private:
  RgbField(std::unique_ptr<nerf::NerfTrainer> trainer, const Eigen::AlignedBox3d& workspace_W,
           int prompts, const RgbFieldOptions& options)
      : trainer_(std::move(trainer)),
        workspace_W_(workspace_W),
        prompts_(prompts),
        options_(options) {}
  std::unique_ptr<nerf::NerfTrainer> trainer_;
  Eigen::AlignedBox3d workspace_W_;
  int prompts_;
  RgbFieldOptions options_;
  std::vector<CameraPose> frames_;
  std::vector<PinholeCamera> cameras_;
  bool any_mask_ = false;
  bool masks_after_schedule_ = false;  // masks that joined once the schedule had ended
  nerf::StepStats last_stats_;
};

}  // namespace p2a
