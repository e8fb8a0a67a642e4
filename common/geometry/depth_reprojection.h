// Depth consistency between two posed views: unproject one view's depth, move it with the poses
// into the other view and compare with that view's depth. The check that proves a pose convention
// (and later, that a reconstruction agrees with its input).
#pragma once

#include "absl/status/statusor.h"
#include "common/io/posed_frame.h"

namespace p2a {

struct ReprojectionOptions {
  int stride = 2;                  // sample every stride-th source pixel
  double near_threshold_m = 0.02;  // for fraction_within
};

struct ReprojectionStats {
  size_t compared = 0;         // source pixels that landed on valid target depth
  double median_abs_dz_m = 0;  // median |z_projected - z_target|
  double fraction_within = 0;  // share of compared pixels with |dz| < near_threshold_m
};

// Both frames need depth. Fails when no pixel of `source` lands on valid depth of `target`.
absl::StatusOr<ReprojectionStats> ReprojectDepth(const PosedFrame& source, const PosedFrame& target,
                                                 const ReprojectionOptions& options = {});

}  // namespace p2a
