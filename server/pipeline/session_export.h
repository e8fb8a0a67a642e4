// A session exported as a data set (grounding.proto's ExportSession): transforms.json, images/
// and depth/ from the project's nerfstudio writer, masks/<frame>_prompt<p>.png from the MLLM's
// points, and point_cloud.ply from the field's cloud, as the request asks.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "common/geometry/point_cloud.h"
#include "common/io/posed_frame.h"
#include "point2act/v1/grounding.pb.h"
#include "server/pipeline/pointing_client.h"
#include "server/pipeline/session_settings.h"

namespace p2a::server {

// A file of an exported session: its path in the data set folder and its bytes.
struct ExportedFile {
  std::string path;
  std::string bytes;
};

// The MLLM's answers of a session, [prompt][position]: unset until the answer (or the failure)
// arrives.
using SessionAnswers = std::vector<std::vector<std::optional<absl::StatusOr<PointingAnswer>>>>;

// A running or done session's export from what it holds: its accepted frames in order, their
// answers and the field's cloud (null: none). `session_id` names the scratch folder; the masks
// are drawn with `settings`' mask_sigma_px. Files in path order, then masks, then the cloud.
absl::StatusOr<std::vector<ExportedFile>> BuildExport(
    std::string_view session_id, const std::vector<PosedFrame>& frames,
    const SessionAnswers& answers, const PointCloud* cloud, const SessionSettings& settings,
    const point2act::v1::ExportSessionRequest& request);

// A session's export from its folder in the session directory (session_dir.h): its frames,
// checked again against `settings` and `limits`, and its stored answers; no point_cloud.ply.
absl::StatusOr<std::vector<ExportedFile>> BuildStoredExport(
    std::string_view session_id, const std::filesystem::path& dir, const SessionSettings& settings,
    const ServerLimits& limits, const point2act::v1::ExportSessionRequest& request);

}  // namespace p2a::server
