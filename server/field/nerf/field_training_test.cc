// The RGB field's schedule, surface cloud and the packs that carry its benchmark inputs and
// outputs between machines: what each phase trains, what the surface keeps, round trips.
#include "server/field/nerf/field_training.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "server/field/nerf/view_pack.h"

namespace p2a::nerf {
namespace {

// A 6x6 camera at (0.5, 0.5, -1.5) looking along +z into the unit box.
SurfaceView BoxView() {
  SurfaceView v;
  v.camera.width = v.camera.height = 6;
  v.camera.fx = v.camera.fy = 15.f;
  v.camera.cx = v.camera.cy = 2.5f;
  v.X_WC.t[0] = v.X_WC.t[1] = 0.5f;
  v.X_WC.t[2] = -1.5f;
  return v;
}

std::unique_ptr<NerfTrainer> TinyTrainer() {
  NerfConfig c;
  c.model = ModelSize::kTiny;
  c.box = {{0.f, 0.f, 0.f}, {1.f, 1.f, 1.f}};
  c.log2_table = 6;
  c.base_res = 2.f;
  c.finest_cell_m = 0.25f;
  c.rel_log2_table = 6;
  c.rel_finest_cell_m = 0.25f;
  c.steps_per_diagonal = 24;
  c.threads = 1;
  std::unique_ptr<NerfTrainer> t = MakeCpuNerfTrainer(c);
  if (!t) return nullptr;
  const SurfaceView v = BoxView();
  const std::vector<uint8_t> rgb(36 * 3, 200), mask(36, 255);
  EXPECT_EQ(t->AddView(v.camera, v.X_WC, rgb.data()), 0);
  EXPECT_TRUE(t->SetMask(0, 0, mask.data()));
  return t;
}

std::vector<float> RelevancyParams(NerfTrainer& t) {
  std::vector<float> p;
  EXPECT_TRUE(t.GetParams(&p));
  return std::vector<float>(p.begin() + t.param_sizes().geometry(), p.end());
}

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / (name + std::to_string(::getpid()))).string();
}

// A failed call leaves its reason for the field's status; a CUDA trainer that cannot start says
// which CUDA call failed (without a device, cudaGetDeviceCount's error text).
TEST(FieldTrainingTest, FailedCallsSayWhy) {
  NerfConfig c = DefaultRgbModel({{0.f, 0.f, 0.f}, {1.f, 1.f, 1.f}});
  c.model = ModelSize::kTiny;
  c.log2_table = c.rel_log2_table = 6;
  std::unique_ptr<NerfTrainer> t = MakeCpuNerfTrainer(c);
  ASSERT_NE(t, nullptr);
  EXPECT_FALSE(t->Step({}, nullptr));
  EXPECT_EQ(t->last_error(), "no views to train on");
  const std::vector<uint8_t> mask(36, 255);
  EXPECT_FALSE(t->SetMask(0, 0, mask.data()));
  EXPECT_EQ(t->last_error(), "mask of view 0, channel 0 is out of range or missing");
  std::string why;
  if (MakeCudaNerfTrainer(c, &why) != nullptr) GTEST_SKIP() << "this machine has a CUDA device";
  EXPECT_FALSE(why.empty());
}

TEST(FieldTrainingTest, ScheduleOfTotalSplitsTwoThirdsGeometry) {
  const Schedule paper = Schedule::OfTotal(300, 4096);
  EXPECT_EQ(paper.geometry_iterations, 200);
  EXPECT_EQ(paper.joint_iterations, 100);
  EXPECT_EQ(paper.rays, 4096);
  const Schedule short_run = Schedule::OfTotal(50, 512);
  EXPECT_EQ(short_run.geometry_iterations, 33);
  EXPECT_EQ(short_run.total(), 50);
}

TEST(FieldTrainingTest, RelevancyTrainsInTheJointPhaseOnlyAndTheScheduleEnds) {
  std::unique_ptr<NerfTrainer> t = TinyTrainer();
  ASSERT_NE(t, nullptr);
  Schedule schedule;
  schedule.geometry_iterations = 3;
  schedule.joint_iterations = 2;
  schedule.rays = 16;
  const std::vector<float> initial = RelevancyParams(*t);
  ASSERT_TRUE(TrainOnSchedule(t.get(), schedule, 3, true, nullptr));
  EXPECT_EQ(t->iteration(), 3);
  EXPECT_EQ(RelevancyParams(*t), initial) << "the geometry phase moved the relevancy head";
  StepStats stats;
  ASSERT_TRUE(TrainOnSchedule(t.get(), schedule, 100, true, &stats));
  EXPECT_EQ(t->iteration(), 5) << "training ran past the schedule's end";
  EXPECT_NE(RelevancyParams(*t), initial) << "the joint phase left the relevancy head";
  EXPECT_GT(stats.loss_rel, 0.0);
}

TEST(FieldTrainingTest, SurfaceKeepsOpaquePixelsInsideTheCrop) {
  std::unique_ptr<NerfTrainer> t = TinyTrainer();
  ASSERT_NE(t, nullptr);
  std::vector<float> params;
  ASSERT_TRUE(t->GetParams(&params));
  std::fill(params.begin(), params.end(), 0.5f);  // a dense, opaque box
  ASSERT_TRUE(t->SetParams(params));
  ASSERT_TRUE(t->FillOccupancy());
  SurfaceOptions options;
  options.stride = 1;
  options.min_opacity = 0.5f;
  SurfaceCloud all, half;
  ASSERT_TRUE(RenderSurface(t.get(), {BoxView()}, options, {{0, 0, 0}, {1, 1, 1}}, &all));
  ASSERT_TRUE(RenderSurface(t.get(), {BoxView()}, options, {{0, 0, 0}, {0.5f, 1, 1}}, &half));
  ASSERT_GT(all.size(), 10u);
  EXPECT_LT(half.size(), all.size());
  EXPECT_GT(half.size(), 0u);
  for (size_t i = 0; i < half.size(); ++i) EXPECT_LE(half.points_W[i].x, 0.5f);
  EXPECT_EQ(all.relevancy.size(), all.size() * kRelChannels);
  EXPECT_EQ(all.view.size(), all.size());
  options.min_opacity = 1.01f;  // nothing reaches it
  ASSERT_TRUE(RenderSurface(t.get(), {BoxView()}, options, {{0, 0, 0}, {1, 1, 1}}, &all));
  EXPECT_EQ(all.size(), 0u);
}

TEST(FieldTrainingTest, SurfaceCloudRoundTripKeepsSmallRelevancy) {
  SurfaceCloud cloud;
  cloud.points_W = {{0.1f, 0.2f, 0.3f}, {-1.f, 2.f, 0.5f}};
  cloud.rgb = {1, 2, 3, 4, 5, 6};
  cloud.view = {0, 7};
  cloud.relevancy.assign(2 * kRelChannels, 0.f);
  cloud.relevancy[0] = 0.5f;
  cloud.relevancy[1] = 0.004f;  // a channel's peak far below 1 keeps its precision
  cloud.relevancy[kRelChannels + 1] = 0.001f;
  cloud.relevancy[kRelChannels + 2] = 0.9f;  // past the kept channels
  const std::string path = TempPath("p2a_surface_");
  ASSERT_EQ(WriteSurfaceCloud(cloud, 2, path), "");
  SurfaceCloud back;
  ASSERT_EQ(ReadSurfaceCloud(path, &back), "");
  std::filesystem::remove(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back.points_W[1].y, 2.f);
  EXPECT_EQ(back.rgb, cloud.rgb);
  EXPECT_EQ(back.view, cloud.view);
  EXPECT_EQ(back.relevancy[0], 0.5f);
  EXPECT_EQ(back.relevancy[1], 0.004f);
  EXPECT_NEAR(back.relevancy[kRelChannels + 1], 0.001f, 0.51f * 0.004f / 255);
  EXPECT_EQ(back.relevancy[kRelChannels + 2], 0.f);
  EXPECT_NE(ReadSurfaceCloud(path, &back), "");  // gone
}

TEST(FieldTrainingTest, ViewPackRoundTripKeepsMasksAndCrop) {
  ViewPack pack;
  pack.box = {{-1, -1, 0}, {1, 1, 1}};
  pack.crop = {{-0.5f, -0.5f, 0.1f}, {0.5f, 0.5f, 0.9f}};
  PackedView v;
  v.camera = BoxView().camera;
  v.rgb.assign(36 * 3, 9);
  v.masks.assign(36 * 2, 0);
  v.masks[36 + 5] = 255;
  pack.train.push_back(v);
  const std::string path = TempPath("p2a_pack_");
  ASSERT_EQ(WriteViewPack(pack, path), "");
  ViewPack back;
  ASSERT_EQ(ReadViewPack(path, &back), "");
  std::filesystem::remove(path);
  ASSERT_EQ(back.train.size(), 1u);
  EXPECT_EQ(back.train[0].mask_channels(), 2);
  EXPECT_EQ(back.train[0].masks, v.masks);
  EXPECT_EQ(back.crop.lo.z, 0.1f);
  EXPECT_EQ(back.crop.hi.x, 0.5f);
  EXPECT_TRUE(back.held_out.empty());
}

// The joint phase fits eight prompts' masks that each cover 3% of the view, as an MLLM's points
// do, and keeps the rest of the view low: what the sigmoid head without a prior failed at (it fell
// to 0.001 everywhere, the targets too).
TEST(FieldTrainingTest, JointPhaseFitsSmallMasksOfEveryChannel) {
  NerfConfig c;
  c.model = ModelSize::kSmall;
  c.box = {{0.f, 0.f, 0.f}, {1.f, 1.f, 1.f}};
  c.log2_table = 12;
  c.finest_cell_m = 0.05f;
  c.rel_log2_table = 12;
  c.rel_finest_cell_m = 0.05f;
  c.steps_per_diagonal = 64;
  c.lr = 0.04f;
  c.rel_prior = DefaultRgbModel(c.box).rel_prior;
  c.threads = 2;
  std::unique_ptr<NerfTrainer> t = MakeCpuNerfTrainer(c);
  ASSERT_NE(t, nullptr);
  SurfaceView v = BoxView();
  constexpr int kSide = 24, kBlob = 4;
  v.camera.width = v.camera.height = kSide;
  v.camera.fx = v.camera.fy = 30.f;
  v.camera.cx = v.camera.cy = 11.5f;
  const std::vector<uint8_t> rgb(kSide * kSide * 3, 200);
  ASSERT_EQ(t->AddView(v.camera, v.X_WC, rgb.data()), 0);
  auto in_blob = [&](int channel, int pixel) {
    const int x0 = 1 + 6 * (channel % 4), y0 = channel < 4 ? 3 : 15;
    const int x = pixel % kSide, y = pixel / kSide;
    return x >= x0 && x < x0 + kBlob && y >= y0 && y < y0 + kBlob;
  };
  for (int channel = 0; channel < kRelChannels; ++channel) {
    std::vector<uint8_t> mask(kSide * kSide, 0);
    for (int i = 0; i < kSide * kSide; ++i) mask[i] = in_blob(channel, i) ? 255 : 0;
    ASSERT_TRUE(t->SetMask(0, channel, mask.data()));
  }
  ASSERT_TRUE(TrainOnSchedule(t.get(), Schedule::OfTotal(150, 256), 150, true, nullptr));
  RenderResult r;
  ASSERT_TRUE(t->Render({v.camera, v.X_WC, 1}, &r));
  for (int channel = 0; channel < kRelChannels; ++channel) {
    double on = 0, off = 0;
    int n_on = 0, n_off = 0;
    for (int i = 0; i < kSide * kSide; ++i) {
      const float rel = r.relevancy[i * kRelChannels + channel];
      bool any = false;
      for (int other = 0; other < kRelChannels; ++other) any |= in_blob(other, i);
      if (in_blob(channel, i)) {
        on += rel;
        ++n_on;
      } else if (!any) {
        off += rel;
        ++n_off;
      }
    }
    EXPECT_GT(on / n_on, 0.5) << "channel " << channel;
    EXPECT_LT(off / n_off, 0.05) << "channel " << channel;
  }
}

// Three views of a plane at z = 1 and, in the first view's cloud, one point half way to the
// plane: the other two see through it, so it goes; every point of the plane stays, with its
// relevancy and view.
TEST(FieldTrainingTest, DropFloatersRemovesWhatOtherViewsSeeThrough) {
  std::vector<SurfaceView> views(3);
  for (int v = 0; v < 3; ++v) {
    views[v].camera.width = views[v].camera.height = 40;
    views[v].camera.fx = views[v].camera.fy = 40.f;
    views[v].camera.cx = views[v].camera.cy = 19.5f;
    views[v].X_WC.t[0] = 0.1f * (v - 1);
  }
  SurfaceCloud cloud;
  auto add = [&](int v, int x, int y, float depth) {
    const Vec3f p_C = kernels::UnprojectPixel(views[v].camera, x, y, depth);
    cloud.points_W.push_back(kernels::Apply(views[v].X_WC, p_C));
    cloud.rgb.insert(cloud.rgb.end(), {0, 0, 0});
    cloud.view.push_back(v);
    for (int c = 0; c < kRelChannels; ++c) cloud.relevancy.push_back(depth + 0.01f * c);
  };
  for (int v = 0; v < 3; ++v) {
    for (int y = 0; y < 40; ++y) {
      for (int x = 0; x < 40; ++x) add(v, x, y, 1.f);
    }
  }
  const size_t plane = cloud.size();
  add(0, 20, 20, 0.5f);
  SurfaceOptions options;
  options.stride = 1;
  EXPECT_EQ(DropFloaters(views, options, &cloud), 1u);
  ASSERT_EQ(cloud.size(), plane);
  EXPECT_EQ(cloud.relevancy.size(), plane * kRelChannels);
  for (size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_NEAR(cloud.points_W[i].z, 1.f, 1e-5f);
    EXPECT_FLOAT_EQ(cloud.relevancy[i * kRelChannels + 3], 1.03f);
  }
  // One view that sees through it is not enough at floater_views 2.
  add(0, 20, 20, 0.5f);
  std::vector<SurfaceView> two(views.begin(), views.begin() + 2);
  EXPECT_EQ(DropFloaters(two, options, &cloud), 0u);
  options.floater_views = 0;
  EXPECT_EQ(DropFloaters(views, options, &cloud), 0u);
}

}  // namespace
}  // namespace p2a::nerf
