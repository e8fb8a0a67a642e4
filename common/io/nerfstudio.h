// The nerfstudio / instant-ngp `transforms.json` layout: read (also the original NeRF "Blender"
// files with camera_angle_x) and written, so every session can be opened in other tools.
//
// Conventions handled here: transform_matrix is OpenGL camera-to-world; nerfstudio puts pixel
// centres at +0.5 (its cx = ours + 0.5); depth is 16-bit PNG in millimetres.
#pragma once

#include <filesystem>
#include <vector>

#include "absl/status/status.h"
#include "common/io/image_codec.h"
#include "common/io/posed_frame.h"

namespace p2a {

struct NerfstudioWriteOptions {
  ImageFormat color_format = ImageFormat::kPng;
  bool write_depth = true;  // frames without depth are written without depth_file_path
};

// Writes dir/transforms.json, dir/images/<id>.png|jpg and dir/depth/<id>.png. Creates dir.
absl::Status WriteNerfstudioDataset(const std::vector<PosedFrame>& frames,
                                    const std::filesystem::path& dir,
                                    const NerfstudioWriteOptions& options = {});

}  // namespace p2a
