// The one path from a failed CUDA call to the text a user reads: every CUDA backend checks its
// calls with CudaOk (or P2A_CUDA_OK), keeps the text as its last_error(), and the field above puts
// it into the absl::Status a session reports. Needs cuda_runtime.h: for .cu files and CUDA tests.
#pragma once

#include <cuda_runtime.h>

#include <string>
#include <string_view>

namespace p2a::kernels {

// "<call>: <cudaGetErrorString> (<cudaGetErrorName>)", e.g.
// "cudaMalloc: out of memory (cudaErrorMemoryAllocation)".
inline std::string CudaErrorText(cudaError_t code, std::string_view call) {
  std::string text(call);
  text += ": ";
  text += cudaGetErrorString(code);
  text += " (";
  text += cudaGetErrorName(code);
  text += ")";
  return text;
}

// True for cudaSuccess; otherwise sets *error to CudaErrorText(code, call) and returns false.
inline bool CudaOk(cudaError_t code, std::string_view call, std::string* error) {
  if (code == cudaSuccess) return true;
  *error = CudaErrorText(code, call);
  return false;
}

// "cudaMemcpy" of "cudaMemcpy(dst, src, n, kind)": what P2A_CUDA_OK names a call by.
constexpr std::string_view CudaCallName(std::string_view call_text) {
  return call_text.substr(0, call_text.find('('));
}

// True where a CUDA device can be used; otherwise sets *why (the failed call, or that there is
// none) and clears the runtime's error, which would otherwise fail the next check.
inline bool HasCudaDevice(std::string* why) {
  int devices = 0;
  const cudaError_t code = cudaGetDeviceCount(&devices);
  if (code != cudaSuccess) {
    *why = CudaErrorText(code, "cudaGetDeviceCount");
    cudaGetLastError();
    return false;
  }
  if (devices == 0) *why = "no CUDA device";
  return devices > 0;
}

}  // namespace p2a::kernels

// CudaOk for a CUDA runtime call, named by its function: P2A_CUDA_OK(&error_, cudaMalloc(&p, n)).
#define P2A_CUDA_OK(error, call) \
  ::p2a::kernels::CudaOk((call), ::p2a::kernels::CudaCallName(#call), (error))
