// How a session chooses each prompt's answer on the field and ranks its grasps: this server's
// method (GroundingMethod::Point2Act, the default) or the paper's (GroundingMethod::Paper: the
// field's raw argmax, grasps by the raw relevancy of their nearest cloud points), and between the
// two each of the server's departures from the paper switched on or off alone, so that a
// benchmark can measure what each brings. The field, the grasp search and the grasps' quality
// are the same whatever the switches; only the selection differs.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"
#include "point2act/v1/grounding.pb.h"
#include "server/field/answer.h"
#include "server/pipeline/grasp_planner.h"

namespace p2a::server {

struct GroundingMethod {
  // The answer (FindAnswer's AnswerOptions and views):
  bool answer_smoothing = true;  // relevancy averaged over 2 cm before the argmax and the modes
  bool answer_centroid = true;   // the answer at its mode's centroid, not at the peak point
  bool view_vote = true;         // the views' own answers vote among the modes' points
  bool sparse_fill = true;       // GROUNDING_MODE_RGB: sparse clusters (a NeRF's fog) weigh less
  // The grasps (GraspQuery, the generator's ranking):
  bool smoothed_ranking = true;  // by the relevancy smoothed over 1 cm, not the raw one
  bool closing_region = true;    // by the relevancy of what the fingers hold, not near their centre
  bool relevancy_tiers = true;   // in tiers of 20% of the best by quality, not by relevancy alone
  bool answer_first = true;      // grasps holding the answer rank first

  static GroundingMethod Point2Act() { return {}; }
  static GroundingMethod Paper();
  // "point2act", "paper", or the nearer of the two with the switches that differ from it, e.g.
  // "paper+view_vote" or "point2act-sparse_fill": a benchmark's label for the method.
  std::string Describe() const;
  // The inverse of Describe: "paper", "point2act", then "+name" or "-name" per switch to turn on
  // or off ("paper+view_vote+answer_first"). INVALID_ARGUMENT naming `field`, the value and the
  // switch names for anything else.
  static absl::StatusOr<GroundingMethod> FromName(std::string_view name,
                                                  std::string_view field = "method");
  bool operator==(const GroundingMethod&) const = default;
};

// The method a config's options.method names (UNSPECIFIED: Point2Act). INVALID_ARGUMENT naming
// config.options.method and the value for one it does not know.
absl::StatusOr<GroundingMethod> MethodFromProto(point2act::v1::GroundingMethod method);

// AnswerOptions' defaults with the method's switches, for a session in `mode`: the sparse fill
// in GROUNDING_MODE_RGB only (a fused TSDF surface has no fog, and its thin parts are sparse).
AnswerOptions MethodAnswerOptions(const GroundingMethod& method, point2act::v1::GroundingMode mode,
                                  int max_modes);

// A prompt's answer on the field's cloud as the method chooses it: FindAnswer with
// MethodAnswerOptions, voted by `views` only with view_vote.
absl::StatusOr<FieldAnswer> FindMethodAnswer(const PointCloud& cloud, const std::string& channel,
                                             const GroundingMethod& method,
                                             point2act::v1::GroundingMode mode, int max_modes,
                                             const std::vector<ViewAnswer>& views);

// The query's ranking switches, and with answer_first its answer_W: the prompt's answer
// (modes[0]'s surface point), where it has one.
void SetGraspSelection(const GroundingMethod& method, const point2act::v1::PromptResult& prompt,
                       GraspQuery* query);
// The same for an answer point of the caller's (none: nothing ranks first).
void SetGraspSelection(const GroundingMethod& method,
                       const std::optional<Eigen::Vector3d>& answer_W, GraspQuery* query);

}  // namespace p2a::server
