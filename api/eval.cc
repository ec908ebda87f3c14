// Image writers of the public evaluation API, on top of the engine's images and renderer.
#include <cctype>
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

namespace {

// A file: URL of a path, made absolute, percent-encoding what a URL may not hold.
std::string FileUrl(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path absolute = std::filesystem::absolute(path, ec);
  std::string out = "file://";
  for (unsigned char c : ec ? path : absolute.string()) {
    if (std::isalnum(c) || c == '/' || c == '.' || c == '-' || c == '_' || c == '~') {
      out += static_cast<char>(c);
    } else {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", c);
      out += buf;
    }
  }
  return out;
}

}  // namespace

Status WriteQueryPages(const std::string& dir, const std::string& title, const std::vector<QueryPageEntry>& entries,
                       const Database& db) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "thumbs", ec);
  if (ec) return Status::IOError(dir + ": cannot create: " + ec.message());
  const auto esc = [](const std::string& s) { return engine::XmlEscape(s); };
  // A picture, linked to the file its mesh came from when there is one.
  const auto picture = [&](const std::string& src, const char* frame, const std::string& file) {
    const std::string img = "<img class=\"" + std::string(frame) + "\" src=\"" + esc(src) + "\">";
    return file.empty() ? img : "<a href=\"" + esc(FileUrl(file)) + "\">" + img + "</a>";
  };
  std::string html = "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>" + esc(title) +
                     "</title><style>body{font-family:sans-serif;margin:20px} .cell{display:inline-block;margin:6px;"
                     "text-align:center;font-size:12px;vertical-align:top} .cell img{border:4px solid #999;width:128px;"
                     "height:128px} .query{border-color:#2ca02c!important} .hit{border-color:#1f77b4!important}"
                     " .miss{border-color:#d62728!important} .legend{background:#f4f4f4;padding:.6em 1em;"
                     "max-width:60em} .err{color:#b00}</style></head><body><h1>" +
                     esc(title) + "</h1>\n";
  html +=
      "<div class=\"legend\"><b>Legend.</b> The query is framed green. Its matches follow in rank order: most "
      "feature correspondences matched first (<i>matched</i>: k at each scale of a complete match), then lowest "
      "<i>cost</i>, the summed cost of the best match at each scale (below about 1: close geometric matches; large "
      "values come from the rank term of weak ones). Matches of the expected class, or where none is given of the "
      "predicted class (the rank-weighted vote of the matches), are framed blue, the others red. Each picture links "
      "to the file its mesh came from.</div>\n";
  char buf[160];
  for (std::size_t e = 0; e < entries.size(); ++e) {
    const QueryPageEntry& entry = entries[e];
    if (entries.size() > 1) html += "<h2>" + esc(entry.title) + "</h2>\n";
    if (!entry.result.ok()) {
      html += "<p class=\"err\">" + esc(entry.result.status().ToString()) + "</p>\n";
      continue;
    }
    const QueryResult& result = *entry.result;
    const std::string query_thumb = "thumbs/query" + std::to_string(e + 1) + ".png";
    SHAPEDB_RETURN_IF_ERROR(WriteThumbnail((fs::path(dir) / query_thumb).string(), entry.query));
    const Result<ClassifyResult> predicted = ClassifyMatches(result);
    html += "<div class=\"cell\">" + picture(query_thumb, "query", entry.query_file) + "<br>query";
    if (predicted.ok()) {
      std::snprintf(buf, sizeof buf, "%.0f%%", predicted->score * 100);
      html += "<br>predicted class: <b>" + esc(predicted->class_name) + "</b> (" + buf + " of the votes)";
    } else {
      html += "<br>predicted class: none (no classified match)";
    }
    html += "</div><br>\n";
    const std::string reference =
        !entry.expected_class.empty() ? entry.expected_class : predicted.ok() ? predicted->class_name : "";
    for (std::size_t r = 0; r < result.matches.size(); ++r) {
      const QueryMatch& m = result.matches[r];
      // By id: names may hold '/' (import-folder names meshes by relative path).
      const std::string thumb = "thumbs/" + std::to_string(m.id) + ".png";
      if (!fs::exists(fs::path(dir) / thumb, ec)) {
        SHAPEDB_ASSIGN_OR_RETURN(const Mesh geometry, db.GetGeometry(m.id));
        SHAPEDB_RETURN_IF_ERROR(WriteThumbnail((fs::path(dir) / thumb).string(), geometry));
      }
      SHAPEDB_ASSIGN_OR_RETURN(const MeshInfo info, db.Get(m.id));
      const char* frame = reference.empty() ? "" : m.class_name == reference ? "hit" : "miss";
      std::snprintf(buf, sizeof buf, "%zu. matched %d, cost %.4g", r + 1, m.matched, m.cost);
      html += "<div class=\"cell\">" + picture(thumb, frame, info.source_path) + "<br>" + buf + "<br>" + esc(m.name) +
              " (" + esc(m.class_name.empty() ? "-" : m.class_name) + ")</div>\n";
    }
  }
  html += "</body></html>\n";
  std::ofstream out(fs::path(dir) / "index.html", std::ios::binary | std::ios::trunc);
  out << html;
  out.close();
  return out ? Status::OK() : Status::IOError(dir + "/index.html: cannot write");
}

Status WriteQueryPage(const std::string& dir, const Mesh& query, const std::string& title, const QueryResult& result,
                      const Database& db, const std::string& expected_class) {
  std::vector<QueryPageEntry> one(1);
  one[0].title = title;
  one[0].query = query;
  one[0].result = result;
  one[0].expected_class = expected_class;
  return WriteQueryPages(dir, title, one, db);
}

}  // namespace shapedb
