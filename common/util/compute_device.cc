#include "common/util/compute_device.h"

#include "absl/strings/str_format.h"

namespace p2a {

absl::StatusOr<ComputeDevice> ParseComputeDevice(std::string_view name) {
  if (name == "cpu") return ComputeDevice::kCpu;
  if (name == "cuda") return ComputeDevice::kCuda;
  return absl::InvalidArgumentError(absl::StrFormat("device '%s' is not one of cpu, cuda", name));
}

std::string_view ComputeDeviceName(ComputeDevice device) {
  return device == ComputeDevice::kCuda ? "cuda" : "cpu";
}

absl::StatusOr<std::unique_ptr<kernels::DepthUnprojector>> MakeDepthUnprojector(
    ComputeDevice device) {
  if (device == ComputeDevice::kCpu) return kernels::MakeCpuDepthUnprojector();
  std::unique_ptr<kernels::DepthUnprojector> cuda = kernels::MakeCudaDepthUnprojector();
  if (!cuda) {
    return absl::FailedPreconditionError(
        "device cuda requested, but this build has no CUDA or the machine has no CUDA device");
  }
  return cuda;
}

}  // namespace p2a
