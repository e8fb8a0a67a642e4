// Raw little-endian reads and writes of trivially copyable values and vectors, for the binary
// packs that carry benchmark inputs to the GPU machine. Standard library only.
#pragma once

#include <fstream>
#include <vector>

namespace p2a::binary {

template <typename T>
void Write(std::ofstream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}
template <typename T>
void WriteVector(std::ofstream& out, const std::vector<T>& v) {
  out.write(reinterpret_cast<const char*>(v.data()),
            static_cast<std::streamsize>(v.size() * sizeof(T)));
}
template <typename T>
bool Read(std::ifstream& in, T* value) {
  return static_cast<bool>(in.read(reinterpret_cast<char*>(value), sizeof(T)));
}
// Reads n values; false when the stream ends first.
template <typename T>
bool ReadVector(std::ifstream& in, size_t n, std::vector<T>* v) {
  v->resize(n);
  return static_cast<bool>(
      in.read(reinterpret_cast<char*>(v->data()), static_cast<std::streamsize>(n * sizeof(T))));
}

}  // namespace p2a::binary
