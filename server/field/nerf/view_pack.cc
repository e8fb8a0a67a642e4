#include "server/field/nerf/view_pack.h"

#include <cstring>
#include <fstream>

#include "common/io/binary_stream.h"

namespace p2a::nerf {
namespace {

constexpr char kMagic[8] = {'P', '2', 'A', 'V', 'I', 'E', 'W', '2'};

void WriteViews(std::ofstream& out, const std::vector<PackedView>& views) {
  binary::Write(out, static_cast<uint32_t>(views.size()));
  for (const PackedView& v : views) {
    binary::Write(out, v.camera);
    binary::Write(out, v.X_WC);
    binary::Write(out, static_cast<uint8_t>(!v.depth_z.empty()));
    binary::WriteVector(out, v.rgb);
    binary::WriteVector(out, v.depth_z);
    binary::Write(out, static_cast<uint8_t>(v.mask_channels()));
    binary::WriteVector(out, v.masks);
  }
}

bool ReadViews(std::ifstream& in, std::vector<PackedView>* views) {
  uint32_t count = 0;
  if (!binary::Read(in, &count) || count > 100000) return false;
  views->resize(count);
  for (PackedView& v : *views) {
    uint8_t has_depth = 0;
    if (!binary::Read(in, &v.camera) || !binary::Read(in, &v.X_WC) ||
        !binary::Read(in, &has_depth)) {
      return false;
    }
    if (v.camera.width <= 0 || v.camera.height <= 0 || v.camera.width > 16384 ||
        v.camera.height > 16384) {
      return false;
    }
    const size_t n = static_cast<size_t>(v.camera.width) * v.camera.height;
    uint8_t channels = 0;
    if (!binary::ReadVector(in, 3 * n, &v.rgb) ||
        !binary::ReadVector(in, has_depth ? n : 0, &v.depth_z) || !binary::Read(in, &channels) ||
        channels > kRelChannels || !binary::ReadVector(in, channels * n, &v.masks)) {
      return false;
    }
  }
  return true;
}

}  // namespace

int PackedView::mask_channels() const {
  const size_t n = static_cast<size_t>(camera.width) * camera.height;
  return n > 0 ? static_cast<int>(masks.size() / n) : 0;
}

std::string WriteViewPack(const ViewPack& pack, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return "cannot write " + path;
  out.write(kMagic, sizeof(kMagic));
  binary::Write(out, pack.box);
  binary::Write(out, pack.crop);
  WriteViews(out, pack.train);
  WriteViews(out, pack.held_out);
  return out ? "" : "error writing " + path;
}

std::string ReadViewPack(const std::string& path, ViewPack* pack) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "cannot open " + path;
  char magic[sizeof(kMagic)];
  if (!in.read(magic, sizeof(magic)) || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    return path + " is not a view pack of this version (p2a-bench nerf --pack writes one)";
  }
  if (!binary::Read(in, &pack->box) || !binary::Read(in, &pack->crop) ||
      !ReadViews(in, &pack->train) || !ReadViews(in, &pack->held_out)) {
    return path + ": truncated or corrupt view pack";
  }
  if (pack->train.empty()) return path + ": no training views";
  return "";
}

}  // namespace p2a::nerf
