// p2a-nerf-bench: times RGB-field training (the paper's 300 iterations at 4096 rays per batch)
// on a view pack written by `p2a-bench nerf --pack FILE`, on the CPU and, where present, CUDA,
// with the default model (nerf::DefaultRgbModel), and scores the held-out views. Standard library
// (and CUDA) only, so that it runs on the GPU machine as built here.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "server/field/nerf/nerf_eval.h"

#if defined(P2A_WITH_CUDA)
#include <cuda_runtime.h>
#endif

namespace p2a::nerf {
namespace {

constexpr char kUsage[] =
    "usage: p2a-nerf-bench PACK [options]\n"
    "\n"
    "Trains the RGB field (default model) on the training views of PACK (written by\n"
    "`p2a-bench nerf --pack PACK`) and scores its held-out views: training time, held-out\n"
    "PSNR and median depth error.\n"
    "\n"
    "options:\n"
    "  --device V       cpu, cuda or both (default: both)\n"
    "  --iterations V   training iterations (default: 300)\n"
    "  --rays V         rays per batch (default: 4096)\n"
    "  --json V         also write the results as JSON to this file\n";

int Main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string pack_path = argv[1];
  std::string device = "both", json_path;
  int iterations = 300, rays = 4096;
  for (int i = 2; i < argc; i += 2) {
    const std::string a = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "option %s needs a value\n%s", a.c_str(), kUsage);
      return 2;
    }
    const char* v = argv[i + 1];
    if (a == "--device") {
      device = v;
    } else if (a == "--iterations") {
      iterations = std::atoi(v);
    } else if (a == "--rays") {
      rays = std::atoi(v);
    } else if (a == "--json") {
      json_path = v;
    } else {
      std::fprintf(stderr, "unknown option %s\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  if (device != "cpu" && device != "cuda" && device != "both") {
    std::fprintf(stderr, "--device must be cpu, cuda or both, got '%s'\n", device.c_str());
    return 2;
  }
  if (iterations < 1 || rays < 1) {
    std::fprintf(stderr, "--iterations %d and --rays %d must be at least 1\n", iterations, rays);
    return 2;
  }
  ViewPack pack;
  if (std::string error = ReadViewPack(pack_path, &pack); !error.empty()) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  const NerfConfig config = DefaultRgbModel(pack.box);
  std::string json = "{";
  int rc = 0;
  for (const char* name : {"cpu", "cuda"}) {
    if (device != "both" && device != name) continue;
    const bool cuda = std::strcmp(name, "cuda") == 0;
    std::unique_ptr<NerfTrainer> trainer =
        cuda ? MakeCudaNerfTrainer(config) : MakeCpuNerfTrainer(config);
    if (!trainer) {
      std::printf("%s: not available (no device, or built without CUDA)\n", name);
      rc = 1;
      continue;
    }
    std::function<void()> sync;
#if defined(P2A_WITH_CUDA)
    if (cuda) sync = [] { cudaDeviceSynchronize(); };
#endif
    NerfEvaluation e;
    if (std::string error = TrainAndEvaluate(trainer.get(), pack, iterations, rays, sync, &e);
        !error.empty()) {
      std::printf("%s: %s\n", name, error.c_str());
      rc = 1;
      continue;
    }
    std::printf(
        "%s_s %.3f (%d views, %d iterations x %d rays, last batch %lld samples, occupied %.1f%%); "
        "held-out: PSNR %.2f dB, median depth error %.2f mm over %lld pixels (%.1f%% opaque)\n",
        name, e.train_s, static_cast<int>(pack.train.size()), iterations, rays,
        static_cast<long long>(e.last_batch_samples), 100 * e.occupied_fraction, e.held_out_psnr_db,
        1e3 * e.median_depth_error_m, static_cast<long long>(e.scored_pixels),
        100 * e.opaque_share);
    std::fflush(stdout);
    if (json.size() > 1) json += ", ";
    json += "\"" + std::string(name) + "\": " + EvaluationJson(e);
  }
  json += "}\n";
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << json;
    if (!out) {
      std::fprintf(stderr, "cannot write %s\n", json_path.c_str());
      return 1;
    }
  }
  return rc;
}

}  // namespace
}  // namespace p2a::nerf

int main(int argc, char** argv) { return p2a::nerf::Main(argc, argv); }
