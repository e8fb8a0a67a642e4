// The calling thread's CUDA device, for workers pinned to one device (server/scheduler). Defined
// beside CudaDeviceCount in depth_unprojection{.cu,_cpu.cc}.
#pragma once

namespace p2a::kernels {

// Makes CUDA device `device` the calling thread's current one (where its allocations and kernels
// go); false where there is none, as in a CPU-only build.
bool UseCudaDevice(int device);

}  // namespace p2a::kernels
