// RGB images, PNG files (libpng), and the benchmark's tier and distance images (§9.6).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "shapedb/classification.h"
#include "shapedb/status.h"

namespace shapedb::engine {

struct RgbImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, 3 bytes per pixel

  RgbImage() = default;
  RgbImage(int w, int h, std::uint8_t fill = 255)
      : width(w), height(h), rgb(static_cast<std::size_t>(w) * h * 3, fill) {}
  void Set(int x, int y, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    std::uint8_t* p = &rgb[(static_cast<std::size_t>(y) * width + x) * 3];
    p[0] = r;
    p[1] = g;
    p[2] = b;
  }
  bool operator==(const RgbImage&) const = default;
};

[[nodiscard]] Status WritePng(const std::string& path, const RgbImage& image);
[[nodiscard]] Result<RgbImage> ReadPng(const std::string& path);

// Tier image: row i is query model i; pixel j is black for the model itself and its nearest
// neighbour, red within its first tier, blue within its second, white otherwise. Models are in
// classification order, classes separated by one-pixel grey lines.
[[nodiscard]] Result<RgbImage> TierImage(const std::vector<float>& matrix, const Classification& cla);

// Distance image: the lightness of pixel (i, j) grows with the distance from model i to j
// (0 black, the largest distance white), with the same class separators.
[[nodiscard]] Result<RgbImage> DistanceImage(const std::vector<float>& matrix, const Classification& cla);

}  // namespace shapedb::engine
