// Helpers shared by the test suites.
#pragma once

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "shapedb/shapedb.h"

namespace shapedb::testing {

// A fresh directory under the system temp folder, deleted with everything in it.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            ("shapedb-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  [[nodiscard]] std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A unit cube centred at the origin: 8 vertices, 12 triangles, area 6.
inline Mesh UnitCube() {
  Mesh m;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) {
    m.V.row(i) << ((i & 1) ? 0.5 : -0.5), ((i & 2) ? 0.5 : -0.5), ((i & 4) ? 0.5 : -0.5);
  }
  m.F.resize(12, 3);
  m.F << 0, 2, 3, 0, 3, 1, 4, 5, 7, 4, 7, 6, 0, 1, 5, 0, 5, 4, 2, 6, 7, 2, 7, 3, 0, 4, 6, 0, 6, 2, 1, 3, 7, 1, 7, 5;
  return m;
}

// Database options for tests: 16 sample points per mesh and no 0.25 scale (whose grid is 8
// times the next one's) keep descriptor work small.
inline Options FastOptions() {
  Options o;
  o.descriptors.emplace();
  o.descriptors->points = 16;
  o.descriptors->scales = {0.5, 1.0, 2.0};
  return o;
}

// The benchmark data folder ($SHAPEDB_PSB when configured, default ../shared/data/psb), or
// empty when it is absent (tests then skip).
inline std::string PsbDataDir() {
  const std::string dir = SHAPEDB_PSB_DIR;
  return std::filesystem::is_directory(dir) ? dir : std::string();
}

#define SHAPEDB_SKIP_WITHOUT_PSB(dir)                       \
  const std::string dir = ::shapedb::testing::PsbDataDir(); \
  if (dir.empty()) GTEST_SKIP() << SHAPEDB_PSB_DIR " is absent ($SHAPEDB_PSB): skipping a test on the PSB data"

#define ASSERT_OK(expr)                      \
  do {                                       \
    const ::shapedb::Status _st = (expr);    \
    ASSERT_TRUE(_st.ok()) << _st.ToString(); \
  } while (0)
#define EXPECT_OK(expr)                      \
  do {                                       \
    const ::shapedb::Status _st = (expr);    \
    EXPECT_TRUE(_st.ok()) << _st.ToString(); \
  } while (0)

}  // namespace shapedb::testing
