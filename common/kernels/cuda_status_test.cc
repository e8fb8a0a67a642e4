// A failed CUDA call's text, the one that reaches a session's status. Needs the CUDA runtime
// library but no device: the error strings are the runtime's own.
#include "common/kernels/cuda_status.h"

#include <gtest/gtest.h>

#include <string>

namespace p2a::kernels {
namespace {

cudaError_t ReturnError(cudaError_t code) { return code; }

TEST(CudaStatusTest, TextNamesTheCallAndTheRuntimesError) {
  EXPECT_EQ(CudaErrorText(cudaErrorMemoryAllocation, "cudaMalloc"),
            "cudaMalloc: out of memory (cudaErrorMemoryAllocation)");
}

TEST(CudaStatusTest, OkKeepsTheTextOfAFailureOnly) {
  std::string error = "earlier";
  EXPECT_TRUE(CudaOk(cudaSuccess, "cudaMemcpy", &error));
  EXPECT_EQ(error, "earlier");
  EXPECT_FALSE(CudaOk(cudaErrorInvalidValue, "AdamKernel launch", &error));
  EXPECT_EQ(error, "AdamKernel launch: invalid argument (cudaErrorInvalidValue)");
}

TEST(CudaStatusTest, MacroNamesTheCallByItsFunction) {
  EXPECT_EQ(CudaCallName("cudaMemcpy(dst, src, n * sizeof(float), kind)"), "cudaMemcpy");
  std::string error;
  EXPECT_FALSE(P2A_CUDA_OK(&error, ReturnError(cudaErrorIllegalAddress)));
  EXPECT_EQ(error,
            "ReturnError: an illegal memory access was encountered (cudaErrorIllegalAddress)");
}

TEST(CudaStatusTest, NoDeviceSaysWhy) {
  std::string why;
  if (HasCudaDevice(&why)) GTEST_SKIP() << "this machine has a CUDA device";
  EXPECT_FALSE(why.empty());
}

}  // namespace
}  // namespace p2a::kernels
