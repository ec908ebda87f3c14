#include "engine/eval/image.h"

#include <png.h>

#include <algorithm>
#include <cstring>

#include "engine/eval/benchmark.h"

namespace shapedb::engine {
namespace {

// Pixel coordinate of model index i when a separator line precedes every class but the first.
struct Layout {
  std::vector<int> class_of;    // per model
  std::vector<int> position;    // per model, pixel coordinate
  std::vector<int> separators;  // pixel coordinates of the grey lines
  int size = 0;
};

Layout MakeLayout(const Classification& cla) {
  Layout l;
  int pos = 0;
  bool first = true;
  for (std::size_t c = 0; c < cla.classes.size(); ++c) {
    if (cla.classes[c].models.empty()) continue;
    if (!first) l.separators.push_back(pos++);
    first = false;
    for (std::size_t k = 0; k < cla.classes[c].models.size(); ++k) {
      l.class_of.push_back(static_cast<int>(c));
      l.position.push_back(pos++);
    }
  }
  l.size = pos;
  return l;
}

void DrawSeparators(const Layout& l, RgbImage* img) {
  for (int s : l.separators) {
    for (int t = 0; t < l.size; ++t) {
      img->Set(s, t, 160, 160, 160);
      img->Set(t, s, 160, 160, 160);
    }
  }
}

Status CheckSize(const std::vector<float>& matrix, std::size_t n) {
  if (matrix.size() != n * n) {
    return Status::InvalidArgument("distance matrix of " + std::to_string(matrix.size()) + " entries does not match " +
                                   std::to_string(n) + " models");
  }
  return Status::OK();
}

}  // namespace

Status WritePng(const std::string& path, const RgbImage& image) {
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&png, path.c_str(), 0, image.rgb.data(), 0, nullptr)) {
    const std::string why = png.message;
    png_image_free(&png);
    return Status::IOError(path + ": cannot write PNG: " + why);
  }
  return Status::OK();
}

Result<RgbImage> ReadPng(const std::string& path) {
  png_image png;
  std::memset(&png, 0, sizeof png);
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&png, path.c_str()))
    return Status::InvalidArgument(path + ": not a PNG: " + png.message);
  png.format = PNG_FORMAT_RGB;
  RgbImage img(static_cast<int>(png.width), static_cast<int>(png.height));
  if (!png_image_finish_read(&png, nullptr, img.rgb.data(), 0, nullptr)) {
    const std::string why = png.message;
    png_image_free(&png);
    return Status::InvalidArgument(path + ": cannot decode PNG: " + why);
  }
  return img;
}

Result<RgbImage> TierImage(const std::vector<float>& matrix, const Classification& cla) {
  const Layout l = MakeLayout(cla);
  const auto n = static_cast<int>(l.class_of.size());
  SHAPEDB_RETURN_IF_ERROR(CheckSize(matrix, static_cast<std::size_t>(n)));
  RgbImage img(l.size, l.size);
  for (int q = 0; q < n; ++q) {
    const int c = l.class_of[static_cast<std::size_t>(q)];
    const int tier = static_cast<int>(cla.classes[static_cast<std::size_t>(c)].models.size()) - 1;
    const std::vector<int> order =
        RankByDistance(matrix.data() + static_cast<std::size_t>(q) * static_cast<std::size_t>(n), n, q);
    const int y = l.position[static_cast<std::size_t>(q)];
    img.Set(l.position[static_cast<std::size_t>(q)], y, 0, 0, 0);
    for (std::size_t i = 0; i < order.size() && static_cast<int>(i) < 2 * tier; ++i) {
      const int x = l.position[static_cast<std::size_t>(order[i])];
      if (i == 0)
        img.Set(x, y, 0, 0, 0);
      else if (static_cast<int>(i) < tier)
        img.Set(x, y, 220, 0, 0);
      else
        img.Set(x, y, 0, 0, 220);
    }
  }
  DrawSeparators(l, &img);
  return img;
}

Result<RgbImage> DistanceImage(const std::vector<float>& matrix, const Classification& cla) {
  const Layout l = MakeLayout(cla);
  const auto n = static_cast<int>(l.class_of.size());
  SHAPEDB_RETURN_IF_ERROR(CheckSize(matrix, static_cast<std::size_t>(n)));
  const float top = matrix.empty() ? 1.0f : std::max(1e-30f, *std::max_element(matrix.begin(), matrix.end()));
  RgbImage img(l.size, l.size);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const auto v = static_cast<std::uint8_t>(
          std::clamp(255.0f * matrix[static_cast<std::size_t>(i) * n + j] / top, 0.0f, 255.0f));
      img.Set(l.position[static_cast<std::size_t>(j)], l.position[static_cast<std::size_t>(i)], v, v, v);
    }
  }
  DrawSeparators(l, &img);
  return img;
}

}  // namespace shapedb::engine
