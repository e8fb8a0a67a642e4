// p2a-fusion-bench: times TSDF + relevancy fusion of a frame pack on the CPU and, where present,
// CUDA. Needs only the standard library (and CUDA), so it runs on the GPU machine as built here.
// Usage: p2a-fusion-bench PACK [--repeats N] [--json FILE]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "server/field/tsdf/frame_pack.h"
#include "server/field/tsdf/tsdf_fusion.h"

#if defined(P2A_WITH_CUDA)
#include <cuda_runtime.h>
#endif

namespace p2a::tsdf {
namespace {

// Fuses every frame (geometry, then relevancy channel 0 unless geometry_only); returns
// milliseconds, or -1 on failure.
double FuseAll(TsdfFusion* fusion, const FramePack& pack, bool synchronize, bool geometry_only) {
  const auto start = std::chrono::steady_clock::now();
  for (const PackedFrame& f : pack.frames) {
    const FusionFrame frame{f.depth_m.data(), f.color_bgr.data(), f.camera, f.X_CW};
    const int index = fusion->IntegrateGeometry(frame);
    if (index < 0) return -1;
    if (!geometry_only && !fusion->IntegrateRelevancy(index, f.mask.data(), 0)) return -1;
  }
#if defined(P2A_WITH_CUDA)
  if (synchronize) cudaDeviceSynchronize();
#endif
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Fresh volume per repeat: each measures a whole scan from an empty field.
double Measure(std::unique_ptr<TsdfFusion> (*make)(const VolumeSpec&), const FramePack& pack,
               int repeats, bool synchronize, bool geometry_only = false) {
  std::vector<double> times;
  for (int r = 0; r < repeats + 1; ++r) {
    std::unique_ptr<TsdfFusion> fusion = make(pack.spec);
    if (!fusion) return -1;
    const double ms = FuseAll(fusion.get(), pack, synchronize, geometry_only);
    if (ms < 0) return -1;
    if (r > 0) times.push_back(ms);  // the first run warms caches and the CUDA context
  }
  return Median(times);
}

}  // namespace
}  // namespace p2a::tsdf

int main(int argc, char** argv) {
  using namespace p2a::tsdf;
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0) {
    std::printf(
        "usage: p2a-fusion-bench PACK [--repeats N] [--json FILE]\n\n"
        "Times fusion (geometry + one relevancy channel) of all frames of PACK, a frame pack\n"
        "written by `p2a-bench fusion --pack FILE`, on the CPU and on CUDA where present.\n"
        "Prints the median over N repeats (default 5) of the whole scan, in milliseconds.\n");
    return argc < 2 ? 2 : 0;
  }
  int repeats = 5;
  std::string json;
  for (int i = 2; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repeats") == 0 && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (std::strcmp(argv[i], "--json") == 0 && i + 1 < argc) {
      json = argv[++i];
    } else {
      std::fprintf(stderr, "error: unknown argument '%s'\n", argv[i]);
      return 2;
    }
  }
  FramePack pack;
  if (std::string error = ReadFramePack(argv[1], &pack); !error.empty()) {
    std::fprintf(stderr, "error: %s\n", error.c_str());
    return 1;
  }
  const VolumeSpec& s = pack.spec;
  std::printf("%zu frames %dx%d, volume %dx%dx%d voxels of %.1f mm\n", pack.frames.size(),
              pack.frames[0].camera.width, pack.frames[0].camera.height, s.voxels(0), s.voxels(1),
              s.voxels(2), s.voxel_size_m * 1e3);
  const double cpu_ms = Measure(MakeCpuTsdfFusion, pack, repeats, false);
  const double cpu_geometry_ms = Measure(MakeCpuTsdfFusion, pack, repeats, false, true);
  const double cuda_ms =
      Measure([](const VolumeSpec& spec) { return MakeCudaTsdfFusion(spec); }, pack, repeats, true);
  std::printf("cpu  %.2f ms for the scan (%.2f ms per frame; geometry alone %.2f ms)\n", cpu_ms,
              cpu_ms / pack.frames.size(), cpu_geometry_ms);
  if (cuda_ms >= 0) {
    std::printf("cuda %.3f ms for the scan (%.3f ms per frame)\n", cuda_ms,
                cuda_ms / pack.frames.size());
  } else {
    std::printf("cuda not available\n");
  }
  if (!json.empty()) {
    FILE* f = std::fopen(json.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "error: cannot write %s\n", json.c_str());
      return 1;
    }
    std::fprintf(f, "{\"frames\": %zu, \"cpu_ms\": %.3f, \"cpu_geometry_ms\": %.3f",
                 pack.frames.size(), cpu_ms, cpu_geometry_ms);
    if (cuda_ms >= 0) std::fprintf(f, ", \"cuda_ms\": %.4f", cuda_ms);
    std::fprintf(f, "}\n");
    std::fclose(f);
  }
  return 0;
}
