// Run-time choice between the CPU and CUDA backends (`--device cpu|cuda`).
#pragma once

#include <memory>
#include <string_view>

#include "absl/status/statusor.h"
#include "common/kernels/depth_unprojection.h"

namespace p2a {

enum class ComputeDevice { kCpu, kCuda };

absl::StatusOr<ComputeDevice> ParseComputeDevice(std::string_view name);
std::string_view ComputeDeviceName(ComputeDevice device);

// The CUDA backend fails with FAILED_PRECONDITION where the build or the machine has no CUDA.
absl::StatusOr<std::unique_ptr<kernels::DepthUnprojector>> MakeDepthUnprojector(
    ComputeDevice device);

}  // namespace p2a
