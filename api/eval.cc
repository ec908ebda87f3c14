// Image writers of the public evaluation API, on top of the engine's images and renderer.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include "engine/common/xml.h"
#include "engine/eval/image.h"
#include "engine/eval/render.h"

#include "shapedb/database.h"
#include "shapedb/eval.h"

namespace shapedb {

Status WriteTierImage(const std::string& path, const std::vector<float>& matrix, const Classification& cla) {
  SHAPEDB_ASSIGN_OR_RETURN(const engine::RgbImage img, engine::TierImage(matrix, cla));
  return engine::WritePng(path, img);
}

Status WriteDistanceImage(const std::string& path, const std::vector<float>& matrix, const Classification& cla) {
  SHAPEDB_ASSIGN_OR_RETURN(const engine::RgbImage img, engine::DistanceImage(matrix, cla));
  return engine::WritePng(path, img);
}

Status WriteThumbnail(const std::string& path, const Mesh& mesh, int size) {
  if (size < 8 || size > 4096) return Status::InvalidArgument("thumbnail size must be in [8, 4096]");
  return engine::WritePng(path, engine::RenderThumbnail(mesh, size));
}

Status WriteQueryPage(const std::string& dir, const Mesh& query, const std::string& title, const QueryResult& result,
                      const Database& db, const std::string& expected_class) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "thumbs", ec);
  if (ec) return Status::IOError(dir + ": cannot create: " + ec.message());
  SHAPEDB_RETURN_IF_ERROR(WriteThumbnail((fs::path(dir) / "thumbs" / "query.png").string(), query));
  const auto esc = [](const std::string& s) { return engine::XmlEscape(s); };
  std::string html = "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>" + esc(title) +
                     "</title><style>body{font-family:sans-serif;margin:20px} .cell{display:inline-block;margin:6px;"
                     "text-align:center;font-size:12px;vertical-align:top} .cell img{border:4px solid #999;width:128px;"
                     "height:128px} .query{border-color:#2ca02c!important} .hit{border-color:#1f77b4!important}"
                     " .miss{border-color:#d62728!important}</style></head><body><h1>" +
                     esc(title) + "</h1>\n";
  html += "<div class=\"cell\"><img class=\"query\" src=\"thumbs/query.png\"><br>query</div><br>\n";
  char buf[128];
  for (std::size_t r = 0; r < result.matches.size(); ++r) {
    const QueryMatch& m = result.matches[r];
    SHAPEDB_ASSIGN_OR_RETURN(const Mesh geometry, db.GetGeometry(m.id));
    const std::string thumb = "thumbs/" + m.name + ".png";
    SHAPEDB_RETURN_IF_ERROR(WriteThumbnail((fs::path(dir) / thumb).string(), geometry));
    const char* frame = expected_class.empty() ? "" : m.class_name == expected_class ? "hit" : "miss";
    std::snprintf(buf, sizeof buf, "%zu. cost %.4g", r + 1, m.cost);
    html += "<div class=\"cell\"><img class=\"" + std::string(frame) + "\" src=\"" + esc(thumb) + "\"><br>" + buf +
            "<br>" + esc(m.name) + " (" + esc(m.class_name.empty() ? "-" : m.class_name) + ")</div>\n";
  }
  html += "</body></html>\n";
  std::ofstream out(fs::path(dir) / "index.html", std::ios::binary | std::ios::trunc);
  out << html;
  return out ? Status::OK() : Status::IOError(dir + "/index.html: cannot write");
}

}  // namespace shapedb
