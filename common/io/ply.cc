#include "common/io/ply.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "absl/strings/str_format.h"

namespace p2a {
namespace {

template <typename T>
void Put(std::string* out, T value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

absl::Status CheckSizes(const PointCloud& cloud) {
  auto bad = [&](size_t n) { return n != 0 && n != cloud.size(); };
  if (bad(cloud.normals.size()) || bad(cloud.colors_rgb.size())) {
    return absl::InvalidArgumentError(
        absl::StrFormat("point cloud has %d points but %d normals and %d colours", cloud.size(),
                        cloud.normals.size(), cloud.colors_rgb.size()));
  }
  for (const auto& [name, values] : cloud.channels) {
    if (bad(values.size())) {
      return absl::InvalidArgumentError(
          absl::StrFormat("point cloud channel '%s' has %d values for %d points", name,
                          values.size(), cloud.size()));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::string> EncodePly(const PointCloud& cloud) {
  if (absl::Status s = CheckSizes(cloud); !s.ok()) return s;
  const bool normals = !cloud.normals.empty() && !cloud.points.empty();
  const bool colors = !cloud.colors_rgb.empty() && !cloud.points.empty();
  std::string out = absl::StrFormat(
      "ply\nformat binary_little_endian 1.0\ncomment written by point2act\nelement vertex %d\n"
      "property float x\nproperty float y\nproperty float z\n",
      cloud.size());
  if (normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  std::vector<const std::vector<float>*> channels;
  for (const auto& [name, values] : cloud.channels) {
    if (values.empty() && !cloud.points.empty()) continue;
    out += absl::StrFormat("property float %s\n", name);
    channels.push_back(&values);
  }
  out += "end_header\n";
  for (size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) Put(&out, cloud.points[i][k]);
    if (normals) {
      for (int k = 0; k < 3; ++k) Put(&out, cloud.normals[i][k]);
    }
    if (colors) {
      for (int k = 0; k < 3; ++k) Put(&out, cloud.colors_rgb[i][k]);
    }
    for (const std::vector<float>* values : channels) Put(&out, (*values)[i]);
  }
  return out;
}

absl::Status WritePly(const PointCloud& cloud, const std::filesystem::path& path) {
  absl::StatusOr<std::string> out = EncodePly(cloud);
  if (!out.ok()) return out.status();
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file.write(out->data(), static_cast<std::streamsize>(out->size()));
  file.close();
  if (!file) return absl::InternalError(absl::StrFormat("cannot write %s", path.string()));
  return absl::OkStatus();
}

namespace {

// `name` says where the bytes came from, in errors.
absl::StatusOr<PointCloud> ReadPlyStream(std::istream& file, const std::string& name) {
  std::string line;
  std::getline(file, line);
  if (line != "ply") return absl::InvalidArgumentError(name + " is not a PLY file");
  struct Property {
    std::string type, name;
  };
  std::vector<Property> properties;
  size_t count = 0;
  bool in_vertex = false;
  while (std::getline(file, line) && line != "end_header") {
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "format" && line.find("binary_little_endian") == std::string::npos) {
      return absl::UnimplementedError(name + ": only binary_little_endian PLY is read");
    } else if (keyword == "element") {
      std::string element;
      words >> element;
      in_vertex = element == "vertex";
      if (in_vertex) words >> count;
    } else if (keyword == "property" && in_vertex) {
      Property p;
      words >> p.type >> p.name;
      if (p.type != "float" && p.type != "uchar") {
        return absl::UnimplementedError(
            absl::StrFormat("%s: vertex property type '%s' is not supported", name, p.type));
      }
      properties.push_back(p);
    }
  }
  PointCloud cloud;
  cloud.points.resize(count);
  for (const Property& p : properties) {
    if (p.name == "nx") cloud.normals.resize(count);
    if (p.name == "red") cloud.colors_rgb.resize(count);
  }
  for (size_t i = 0; i < count; ++i) {
    for (const Property& p : properties) {
      float f = 0;
      uint8_t c = 0;
      if (p.type == "float") {
        file.read(reinterpret_cast<char*>(&f), sizeof(f));
      } else {
        file.read(reinterpret_cast<char*>(&c), sizeof(c));
      }
      const std::string& n = p.name;
      if (n == "x" || n == "y" || n == "z") {
        cloud.points[i][n[0] - 'x'] = f;
      } else if (n == "nx" || n == "ny" || n == "nz") {
        cloud.normals[i][n[1] - 'x'] = f;
      } else if (n == "red" || n == "green" || n == "blue") {
        cloud.colors_rgb[i][n == "red" ? 0 : n == "green" ? 1 : 2] = c;
      } else {
        std::vector<float>& channel = cloud.channels[n];
        channel.resize(count);
        channel[i] = p.type == "float" ? f : c;
      }
    }
  }
  if (!file) {
    return absl::DataLossError(absl::StrFormat("%s: truncated vertex data", name));
  }
  return cloud;
}

}  // namespace

absl::StatusOr<PointCloud> ReadPly(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) return absl::NotFoundError(absl::StrFormat("cannot open %s", path.string()));
  return ReadPlyStream(file, path.string());
}

absl::StatusOr<PointCloud> DecodePly(std::string_view bytes, const std::string& name) {
  std::istringstream stream(std::string(bytes), std::ios::binary);
  return ReadPlyStream(stream, name);
}

}  // namespace p2a
