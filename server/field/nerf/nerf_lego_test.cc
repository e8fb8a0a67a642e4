// The RGB field on data nobody here made: the NeRF Blender lego's 10 training views, downscaled to
// small sizes. Training-view PSNR over 25 dB shows that rendering and gradients are right.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <string>

#include "common/io/dataset.h"
#include "common/testing/test_data.h"
#include "server/field/nerf/nerf_trainer.h"

namespace p2a::nerf {
namespace {

struct SmallView {
  CameraIntrinsics camera;
  Pose34f X_WC;
  std::vector<uint8_t> rgb;
};

// split: "train" (the subset's 10 views) or "test" (its 2 held-out views).
std::vector<SmallView> LoadLego(const std::filesystem::path& dir, int size,
                                const std::string& split) {
  DatasetOpenOptions open;
  open.skip_missing_frames = true;  // the subset holds 10 of the 100 training frames, 2 of test
  open.split = split;
  absl::StatusOr<Dataset> data = Dataset::Open(dir, open);
  EXPECT_TRUE(data.ok()) << data.status();
  std::vector<SmallView> views;
  if (!data.ok()) return views;
  for (size_t i = 0; i < data->size(); ++i) {
    absl::StatusOr<PosedFrame> frame = data->Load(i);
    EXPECT_TRUE(frame.ok()) << frame.status();
    if (!frame.ok()) continue;
    cv::Mat small, rgb;
    cv::resize(frame->color, small, cv::Size(size, size), 0, 0, cv::INTER_AREA);
    cv::cvtColor(small, rgb, cv::COLOR_BGR2RGB);
    SmallView v;
    v.camera = frame->camera.Rescaled(size, size)->intrinsics();
    v.X_WC = frame->pose.X_WC().ToKernel();
    v.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
    views.push_back(std::move(v));
  }
  return views;
}

// The CI variant's settings (see TrainingViewPsnrPasses25Db).
constexpr int kCiSize = 50, kCiIterations = 120, kCiRays = 512, kCiSteps = 128;

double Psnr(const std::vector<float>& rgb, const std::vector<uint8_t>& truth) {
  double se = 0;
  for (size_t i = 0; i < rgb.size(); ++i) {
    const double e = std::clamp(rgb[i], 0.f, 1.f) - truth[i] / 255.0;
    se += e * e;
  }
  return -10 * std::log10(se / rgb.size());
}

struct LegoScores {
  double training_psnr = 0;  // mean over the 10 training views
  double held_out_psnr = 0;  // mean over the 2 test views
  double blank_psnr = 0;     // of the white background alone on the test views
};

struct LegoRun {
  int size;  // views downscaled to size x size
  int iterations, rays, steps_per_diagonal;
  int log2_table;  // Adam visits every table entry each step: at small sizes that dominates
};

// Trains on the 10 training views and scores them and the 2 held-out ones.
LegoScores TrainLego(const std::filesystem::path& dir, const LegoRun& run) {
  const std::vector<SmallView> views = LoadLego(dir, run.size, "train");
  const std::vector<SmallView> held_out = LoadLego(dir, run.size, "test");
  EXPECT_EQ(views.size(), 10u);
  EXPECT_EQ(held_out.size(), 2u);
  NerfConfig c;
  c.model = ModelSize::kSmall;
  c.box = {{-1.5f, -1.5f, -1.5f}, {1.5f, 1.5f, 1.5f}};
  c.log2_table = run.log2_table;
  c.finest_cell_m = 3.f / 256;
  c.rel_log2_table = 10;
  c.rel_finest_cell_m = 0.5f;
  c.steps_per_diagonal = run.steps_per_diagonal;
  c.near_m = 2.f;
  for (float& b : c.background) b = 1.f;
  c.occ_res = 32;
  c.occ_interval = 8;
  std::unique_ptr<NerfTrainer> t = MakeCpuNerfTrainer(c);
  EXPECT_NE(t, nullptr);
  if (t == nullptr || views.empty() || held_out.empty()) return {};
  for (const SmallView& v : views) EXPECT_GE(t->AddView(v.camera, v.X_WC, v.rgb.data()), 0);
  const auto start = std::chrono::steady_clock::now();
  StepOptions options;
  options.rays = run.rays;
  StepStats stats;
  for (int i = 0; i < run.iterations; ++i) EXPECT_TRUE(t->Step(options, &stats));
  const double train_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  auto mean_psnr = [&](const std::vector<SmallView>& set) {
    double psnr = 0;
    for (const SmallView& v : set) {
      RenderResult r;
      EXPECT_TRUE(t->Render({v.camera, v.X_WC, 1}, &r));
      psnr += Psnr(r.rgb, v.rgb) / set.size();
    }
    return psnr;
  };
  LegoScores scores;
  scores.training_psnr = mean_psnr(views);
  scores.held_out_psnr = mean_psnr(held_out);
  for (const SmallView& v : held_out) {
    scores.blank_psnr += Psnr(std::vector<float>(v.rgb.size(), 1.f), v.rgb) / held_out.size();
  }
  std::printf(
      "lego %dx%d: %d iterations x %d rays in %.1f s (last batch %lld samples, occupied %.1f%%), "
      "training-view PSNR %.2f dB, held-out PSNR %.2f dB (white background alone %.2f dB)\n",
      run.size, run.size, run.iterations, run.rays, train_s, static_cast<long long>(stats.samples),
      100 * t->OccupiedFraction(), scores.training_psnr, scores.held_out_psnr, scores.blank_psnr);
  ::testing::Test::RecordProperty("held_out_psnr_db", std::to_string(scores.held_out_psnr));
  return scores;
}

// The CI variant: small enough for a shared 2-core machine, still held to 25 dB. Ten views leave
// new viewpoints underdetermined: the held-out views are reported, and must at least beat the
// white background alone (the model put the lego where it is, not a fog).
TEST(NerfLegoTest, TrainingViewPsnrPasses25Db) {
  P2A_REQUIRE_DATA(dir, "nerf_synthetic_lego_subset");
  const LegoScores scores = TrainLego(dir, {kCiSize, kCiIterations, kCiRays, kCiSteps, 16});
  EXPECT_GT(scores.training_psnr, 25.0);
  EXPECT_GT(scores.held_out_psnr, scores.blank_psnr + 3.0);
}

// The larger variant (minutes on the CPU): 100x100, 300 iterations x 2048 rays.
TEST(NerfLegoTest, LargerTrainingViewPsnrPasses30Db) {
  if (std::getenv("P2A_SLOW_TESTS") == nullptr) {
    GTEST_SKIP() << "slow (minutes on a 2-core CPU): set P2A_SLOW_TESTS=1 to run it";
  }
  P2A_REQUIRE_DATA(dir, "nerf_synthetic_lego_subset");
  const LegoScores scores = TrainLego(dir, {100, 300, 2048, 256, 16});
  EXPECT_GT(scores.training_psnr, 30.0);
  EXPECT_GT(scores.held_out_psnr, scores.blank_psnr + 3.0);
}

}  // namespace
}  // namespace p2a::nerf
