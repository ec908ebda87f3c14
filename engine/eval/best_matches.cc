#include "engine/eval/best_matches.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "engine/common/xml.h"
#include "engine/eval/benchmark.h"

namespace shapedb {

using engine::RankByDistance;
namespace {

Status WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) return Status::IOError(path.string() + ": cannot write");
  return Status::OK();
}

constexpr const char* kStyle =
    "<style>body{font-family:sans-serif;margin:20px} .cell{display:inline-block;margin:6px;text-align:center;"
    "font-size:12px;vertical-align:top} .cell img{border:4px solid;width:128px;height:128px} "
    ".query{border-color:#2ca02c}"
    " .hit{border-color:#1f77b4} .miss{border-color:#d62728} table{border-collapse:collapse} td,th{padding:2px 8px}"
    " .no{color:#d62728}</style>";

}  // namespace

Status WriteBestMatchPages(const std::string& dir, const std::string& method, const std::vector<float>& matrix,
                           const Classification& cla, const std::vector<std::string>& thumbnails, int top) {
  namespace fs = std::filesystem;
  const std::vector<std::string> models = cla.ModelOrder();
  const auto n = static_cast<int>(models.size());
  if (matrix.size() != static_cast<std::size_t>(n) * static_cast<std::size_t>(n) ||
      thumbnails.size() != models.size()) {
    return Status::InvalidArgument(
        "best-match pages need an N x N matrix and N thumbnails for the classification's N models");
  }
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "matches", ec);
  if (ec) return Status::IOError(dir + ": cannot create: " + ec.message());
  std::vector<std::string> cls;
  for (const ClassNode& c : cla.classes) {
    for (std::size_t k = 0; k < c.models.size(); ++k) cls.push_back(c.name);
  }
  std::string index =
      "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>shapedb best matches: " + engine::XmlEscape(method) +
      "</title>" + kStyle + "</head><body><h1>Best matches: " + engine::XmlEscape(method) +
      "</h1><table><tr><th>query</th><th>class</th><th>nearest neighbour</th></tr>\n";
  char buf[256];
  for (int q = 0; q < n; ++q) {
    const std::vector<int> order =
        RankByDistance(matrix.data() + static_cast<std::size_t>(q) * static_cast<std::size_t>(n), n, q);
    const std::string& name = models[static_cast<std::size_t>(q)];
    std::string page = "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>" + engine::XmlEscape(name) +
                       "</title>" + kStyle + "</head><body><p><a href=\"../index.html\">all queries</a></p><h1>Query " +
                       engine::XmlEscape(name) + " (" + engine::XmlEscape(cls[static_cast<std::size_t>(q)]) + "), " +
                       engine::XmlEscape(method) + "</h1>\n";
    page += "<div class=\"cell\"><img class=\"query\" src=\"../" +
            engine::XmlEscape(thumbnails[static_cast<std::size_t>(q)]) + "\"><br>query<br>" + engine::XmlEscape(name) +
            "</div><br>\n";
    for (int r = 0; r < top && r < static_cast<int>(order.size()); ++r) {
      const int m = order[static_cast<std::size_t>(r)];
      const bool hit = cls[static_cast<std::size_t>(m)] == cls[static_cast<std::size_t>(q)];
      std::snprintf(buf, sizeof buf, "%d. %.4g", r + 1, matrix[static_cast<std::size_t>(q) * n + m]);
      page += "<div class=\"cell\"><a href=\"" + engine::XmlEscape(models[static_cast<std::size_t>(m)]) +
              ".html\"><img class=\"" + (hit ? "hit" : "miss") + "\" src=\"../" +
              engine::XmlEscape(thumbnails[static_cast<std::size_t>(m)]) + "\"></a><br>" + buf + "<br>" +
              engine::XmlEscape(models[static_cast<std::size_t>(m)]) + " (" +
              engine::XmlEscape(cls[static_cast<std::size_t>(m)]) + ")</div>\n";
    }
    page += "</body></html>\n";
    SHAPEDB_RETURN_IF_ERROR(WriteText(fs::path(dir) / "matches" / (name + ".html"), page));
    const bool nn = !order.empty() && cls[static_cast<std::size_t>(order[0])] == cls[static_cast<std::size_t>(q)];
    index += "<tr><td><a href=\"matches/" + engine::XmlEscape(name) + ".html\">" + engine::XmlEscape(name) +
             "</a></td><td>" + engine::XmlEscape(cls[static_cast<std::size_t>(q)]) + "</td><td" +
             (nn ? "" : " class=\"no\"") + ">" +
             (order.empty() ? std::string("-") : engine::XmlEscape(models[static_cast<std::size_t>(order[0])])) +
             "</td></tr>\n";
  }
  index += "</table></body></html>\n";
  return WriteText(fs::path(dir) / "index.html", index);
}

}  // namespace shapedb
