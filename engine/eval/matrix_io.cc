#include "engine/eval/matrix_io.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace shapedb {

Status WriteDistanceMatrix(const std::string& path, const std::vector<float>& matrix) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Status::IOError(path + ": cannot create: " + std::strerror(errno));
  out.write(reinterpret_cast<const char*>(matrix.data()), static_cast<std::streamsize>(matrix.size() * sizeof(float)));
  if (!out) return Status::IOError(path + ": write failed");
  return Status::OK();
}

Result<std::vector<float>> ReadDistanceMatrix(const std::string& path, std::size_t n) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Status::NotFound(path + ": " + ec.message());
  if (size != n * n * sizeof(float)) {
    return Status::InvalidArgument(path + ": " + std::to_string(size) + " bytes, but a " + std::to_string(n) + " x " +
                                   std::to_string(n) + " matrix has " + std::to_string(n * n * sizeof(float)));
  }
  std::vector<float> m(n * n);
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(m.data()), static_cast<std::streamsize>(size));
  if (!in) return Status::IOError(path + ": read failed");
  return m;
}

}  // namespace shapedb
