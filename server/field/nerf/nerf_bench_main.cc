// p2a-nerf-bench: times RGB-field training (the paper's 300 iterations at 4096 rays per batch)
// on a view pack written by `p2a-bench nerf --pack FILE`, on the CPU and, where present, CUDA,
// with the default model (nerf::DefaultRgbModel), and scores the held-out views. Standard library
// (and CUDA) only, so that it runs on the GPU machine as built here.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "server/field/nerf/field_training.h"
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
    "`p2a-bench nerf --pack PACK` or `p2a-bench localization --rgb-export DIR`), through the\n"
    "schedule of two thirds geometry and one third joint iterations (relevancy joins where the\n"
    "views have masks), and scores its held-out views: training time, held-out PSNR and median\n"
    "depth error.\n"
    "\n"
    "options:\n"
    "  --device V       cpu, cuda or both (default: both)\n"
    "  --iterations V   training iterations, or a comma-separated list of them, each trained\n"
    "                   from scratch (default: 300)\n"
    "  --rays V         rays per batch (default: 4096)\n"
    "  --clouds DIR     write each run's surface cloud (with relevancy) as\n"
    "                   DIR/<PACK's stem>_<iterations>.cloud, for p2a-bench localization\n"
    "                   --rgb-clouds; needs one --device\n"
    "  --cloud-stride V every V-th pixel of each view becomes a cloud point (default: 4)\n"
    "  --floater-views V\n"
    "                   drop cloud points that V other views see through (0: keep all;\n"
    "                   default: 2)\n"
    "  --rel-finest-cell V\n"
    "                   the relevancy grid's finest cell in metres\n"
    "  --rel-lr V       the relevancy head's Adam learning rate (default: the model's)\n"
    "  --rel-log2-table V\n"
    "                   log2 of the relevancy hash table's entries per level\n"
    "  --rel-positive-fraction V\n"
    "                   share of joint-phase rays drawn from mask-positive pixels\n"
    "  --rel-prior V    the relevancy head's initial value, in (0, 1)\n"
    "  --json V         also write the results as JSON to this file\n";

// "50,100,300" -> {50, 100, 300}; false on anything but positive integers.
bool ParseIterations(const std::string& text, std::vector<int>* out) {
  out->clear();
  size_t begin = 0;
  while (begin <= text.size()) {
    const size_t end = std::min(text.find(',', begin), text.size());
    const std::string item = text.substr(begin, end - begin);
    char* rest = nullptr;
    const long v = std::strtol(item.c_str(), &rest, 10);
    if (item.empty() || *rest != '\0' || v < 1 || v > 1000000) return false;
    out->push_back(static_cast<int>(v));
    begin = end + 1;
  }
  return !out->empty();
}

std::string Stem(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = name.rfind('.');
  return dot == std::string::npos || dot == 0 ? name : name.substr(0, dot);
}

int Main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string pack_path = argv[1];
  std::string device = "both", json_path, clouds_dir, iterations_text = "300";
  int rays = 4096;
  float rel_lr = -1.f, rel_positive_fraction = -1.f, rel_prior = -1.f, rel_finest_cell = -1.f;
  int rel_log2_table = 0;
  SurfaceOptions surface;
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
      iterations_text = v;
    } else if (a == "--rays") {
      rays = std::atoi(v);
    } else if (a == "--clouds") {
      clouds_dir = v;
    } else if (a == "--cloud-stride") {
      surface.stride = std::atoi(v);
    } else if (a == "--floater-views") {
      surface.floater_views = std::atoi(v);
    } else if (a == "--rel-finest-cell") {
      rel_finest_cell = static_cast<float>(std::atof(v));
    } else if (a == "--json") {
      json_path = v;
    } else if (a == "--rel-lr") {
      rel_lr = static_cast<float>(std::atof(v));
    } else if (a == "--rel-log2-table") {
      rel_log2_table = std::atoi(v);
    } else if (a == "--rel-prior") {
      rel_prior = static_cast<float>(std::atof(v));
    } else if (a == "--rel-positive-fraction") {
      rel_positive_fraction = static_cast<float>(std::atof(v));
    } else {
      std::fprintf(stderr, "unknown option %s\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  if (device != "cpu" && device != "cuda" && device != "both") {
    std::fprintf(stderr, "--device must be cpu, cuda or both, got '%s'\n", device.c_str());
    return 2;
  }
  std::vector<int> iteration_list;
  if (surface.stride < 1 || surface.floater_views < 0) {
    std::fprintf(stderr, "--cloud-stride %d must be at least 1, --floater-views %d at least 0\n",
                 surface.stride, surface.floater_views);
    return 2;
  }
  if (!ParseIterations(iterations_text, &iteration_list) || rays < 1) {
    std::fprintf(stderr,
                 "--iterations '%s' must be positive integers separated by commas, and "
                 "--rays %d at least 1\n",
                 iterations_text.c_str(), rays);
    return 2;
  }
  if (rel_prior != -1.f && !(rel_prior > 0.f && rel_prior < 1.f)) {
    std::fprintf(stderr, "--rel-prior %g is not in (0, 1)\n", rel_prior);
    return 2;
  }
  if (rel_positive_fraction > 1.f) {
    std::fprintf(stderr, "--rel-positive-fraction %g is not in [0, 1]\n", rel_positive_fraction);
    return 2;
  }
  if (!clouds_dir.empty() && device == "both") {
    std::fprintf(stderr, "--clouds needs --device cpu or --device cuda\n");
    return 2;
  }
  ViewPack pack;
  if (std::string error = ReadViewPack(pack_path, &pack); !error.empty()) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  NerfConfig config = DefaultRgbModel(pack.box);
  if (rel_lr > 0.f) config.rel_lr = rel_lr;
  if (rel_log2_table > 0) config.rel_log2_table = rel_log2_table;
  if (rel_prior > 0.f) config.rel_prior = rel_prior;
  if (rel_finest_cell > 0.f) config.rel_finest_cell_m = rel_finest_cell;
  if (rel_positive_fraction >= 0.f) config.rel_positive_fraction = rel_positive_fraction;
  std::vector<SurfaceView> surface_views;
  for (const PackedView& v : pack.train) surface_views.push_back({v.camera, v.X_WC});
  std::string json = "{", runs;
  int rc = 0;
  for (const char* name : {"cpu", "cuda"}) {
    if (device != "both" && device != name) continue;
    const bool cuda = std::strcmp(name, "cuda") == 0;
    for (const int iterations : iteration_list) {
      std::string why = "the model's options are out of range";
      std::unique_ptr<NerfTrainer> trainer =
          cuda ? MakeCudaNerfTrainer(config, &why) : MakeCpuNerfTrainer(config);
      if (!trainer) {
        std::printf("%s: not available (%s)\n", name, why.c_str());
        rc = 1;
        break;
      }
      std::function<void()> sync;
#if defined(P2A_WITH_CUDA)
      if (cuda) sync = [] { cudaDeviceSynchronize(); };
#endif
      NerfEvaluation e;
      if (std::string error =
              TrainAndEvaluate(trainer.get(), pack, Schedule::OfTotal(iterations, rays), sync, &e);
          !error.empty()) {
        std::printf("%s: %s\n", name, error.c_str());
        rc = 1;
        continue;
      }
      std::printf(
          "%s_s %.3f (%d views, %d iterations x %d rays, last batch %lld samples, occupied "
          "%.1f%%); ",
          name, e.train_s, static_cast<int>(pack.train.size()), iterations, rays,
          static_cast<long long>(e.last_batch_samples), 100 * e.occupied_fraction);
      if (pack.held_out.empty()) {
        std::printf("no held-out views\n");
      } else {
        std::printf(
            "held-out: PSNR %.2f dB, median depth error %.2f mm over %lld pixels (%.1f%% "
            "opaque)\n",
            e.held_out_psnr_db, 1e3 * e.median_depth_error_m,
            static_cast<long long>(e.scored_pixels), 100 * e.opaque_share);
      }
      for (size_t c = 0; c < e.relevancy_fit.size(); ++c) {
        const NerfEvaluation::ChannelFit& f = e.relevancy_fit[c];
        std::printf(
            "  relevancy %zu: rendered %.3f on its %lld positive pixels (mask %.3f), %.4f "
            "elsewhere\n",
            c, f.positive, static_cast<long long>(f.positive_pixels), f.mask_positive, f.negative);
      }
      if (!clouds_dir.empty()) {
        SurfaceCloud cloud;
        const std::string path =
            clouds_dir + "/" + Stem(pack_path) + "_" + std::to_string(iterations) + ".cloud";
        std::string error;
        if (!RenderSurface(trainer.get(), surface_views, surface, pack.crop, &cloud)) {
          error = "rendering the surface failed";
        } else {
          error = WriteSurfaceCloud(cloud, pack.train.front().mask_channels(), path);
        }
        if (!error.empty()) {
          std::printf("%s: %s\n", name, error.c_str());
          rc = 1;
        } else {
          std::printf("  wrote %s (%zu points)\n", path.c_str(), cloud.size());
        }
      }
      std::fflush(stdout);
      const std::string result = EvaluationJson(e);
      if (!runs.empty()) runs += ", ";
      runs += "{\"device\": \"" + std::string(name) + "\", \"result\": " + result + "}";
      // The headline per device: its last run.
      if (iterations == iteration_list.back()) {
        if (json.size() > 1) json += ", ";
        json += "\"" + std::string(name) + "\": " + result;
      }
    }
  }
  json += (json.size() > 1 ? ", " : "") + std::string("\"runs\": [") + runs + "]}\n";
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
