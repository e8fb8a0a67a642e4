#include "server/field/tsdf/frame_pack.h"

#include <cstring>
#include <fstream>

#include "common/io/binary_stream.h"

namespace p2a::tsdf {
namespace {

using binary::Read;
using binary::ReadVector;
using binary::Write;
using binary::WriteVector;

constexpr char kMagic[8] = {'P', '2', 'A', 'F', 'R', 'M', 'S', '2'};

}  // namespace

std::string WriteFramePack(const FramePack& pack, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return "cannot write " + path;
  out.write(kMagic, sizeof(kMagic));
  Write(out, pack.spec);
  Write(out, static_cast<uint32_t>(pack.frames.size()));
  for (const PackedFrame& f : pack.frames) {
    Write(out, f.camera);
    Write(out, f.X_CW);
    WriteVector(out, f.depth_m);
    WriteVector(out, f.color_bgr);
    WriteVector(out, f.mask);
  }
  return out ? "" : "error writing " + path;
}

std::string ReadFramePack(const std::string& path, FramePack* pack) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return "cannot open " + path;
  char magic[sizeof(kMagic)];
  if (!in.read(magic, sizeof(magic)) || std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    return path + " is not a frame pack";
  }
  uint32_t count = 0;
  if (!Read(in, &pack->spec) || !Read(in, &count)) return path + ": truncated header";
  pack->frames.resize(count);
  for (PackedFrame& f : pack->frames) {
    if (!Read(in, &f.camera) || !Read(in, &f.X_CW)) return path + ": truncated frame";
    const size_t n = static_cast<size_t>(f.camera.width) * f.camera.height;
    if (!ReadVector(in, n, &f.depth_m) || !ReadVector(in, 3 * n, &f.color_bgr) ||
        !ReadVector(in, n, &f.mask)) {
      return path + ": truncated frame data";
    }
  }
  return "";
}

}  // namespace p2a::tsdf
