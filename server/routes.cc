#include "server/routes.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "frontend/json.h"
#include "frontend/params.h"

namespace shapedb::server {
namespace {

using nlohmann::json;

Response JsonResponse(const json& j, int status = 200) {
  Response r;
  r.status = status;
  r.body = frontend::Dump(j, -1);
  return r;
}

Response Error(const Status& status, int http = 0) { return ErrorResponse(status, http); }

std::string ReadWhole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The value of a parameter, or nullptr.
const std::string* Param(const Request& r, const std::string& name) {
  auto it = r.params.find(name);
  return it == r.params.end() ? nullptr : &it->second;
}

using frontend::ParseText;
using frontend::ToJson;


std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

const char* ContentTypeOf(const std::string& path) {
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".json") return "application/json";
  return "application/octet-stream";
}

// "meshes/12/geometry" -> {"meshes", "12", "geometry"}.
std::vector<std::string> SplitRoute(const std::string& rest) {
  std::vector<std::string> parts;
  std::stringstream in(rest);
  for (std::string p; std::getline(in, p, '/');) parts.push_back(p);
  return parts;
}

// A parameter a route takes besides an option struct's (OpenAPI).
json ExtraParam(const char* name, const char* type, const char* help, bool required = false) {
  return {{"name", name}, {"in", "query"}, {"required", required}, {"description", help}, {"schema", {{"type", type}}}};
}

template <class Options>
json OptionParams() {
  return frontend::ParamSchemas<Options>();
}
json NoParams() { return json::array(); }
json QueryParams() {
  json p = frontend::ParamSchemas<QueryOptions>();
  p.push_back(ExtraParam("id", "string", "The stored mesh to query by: its id or name (GET only)"));
  return p;
}
json SetClassParams() {
  json p = frontend::ParamSchemas<SetClassOptions>();
  p.push_back(ExtraParam("class", "string", "The new class, empty to unclassify (or a form field)", true));
  return p;
}
json GeometryParams() {
  json p = json::array({ExtraParam("format", "string", "off (default), obj, ply or stl")});
  return p;
}
json HeatmapParams() {
  return json::array({ExtraParam("scale", "number", "A scale of the database's (default 0.25, else the nearest)")});
}
json ThumbnailParams() {
  return json::array({ExtraParam("size", "integer", "Pixels on a side, 16 to 1024 (default 128)"),
                      ExtraParam("view", "string", "whole (default) or icon (the most distinctive region)"),
                      ExtraParam("heatmap", "string", "1: coloured by distinction"),
                      ExtraParam("scale", "number", "The icon's scale (default 0.25, else the nearest)")});
}

// One route of the API. The table below is its one description: what the dispatch's 404 and
// 405 (with Allow), OPTIONS, Admit's choice of writes and /api/openapi.json read.
struct RouteSpec {
  const char* method;
  const char* path;  // under /api/; {ref} is a stored mesh's id or name
  const char* summary;
  json (*parameters)();
  const char* body;  // what a request body carries; "" none
  bool write;        // needs the token
};

constexpr const char* kMeshUpload = "multipart/form-data: the file field 'mesh' (.off, .obj, .ply or .stl)";

const RouteSpec kRoutes[] = {
    {"GET", "status", "The database's state: counts, configuration, PCA, distinction, limits", NoParams, "", false},
    {"GET", "openapi.json", "This description of the API (OpenAPI 3.0)", NoParams, "", false},
    {"GET", "meshes", "The stored meshes, {id, name, class}, in id order", OptionParams<ListOptions>, "", false},
    {"POST", "meshes", "Insert a mesh: its MeshInfo (201)", OptionParams<InsertOptions>, kMeshUpload, true},
    {"GET", "meshes/{ref}", "Everything stored about a mesh (MeshInfo)", NoParams, "", false},
    {"DELETE", "meshes/{ref}", "Remove a mesh", NoParams, "", true},
    {"PUT", "meshes/{ref}/class", "Set a mesh's class: its MeshInfo", SetClassParams,
     "application/x-www-form-urlencoded (optional): class, create_class", true},
    {"POST", "meshes/{ref}/class", "Set a mesh's class (as PUT)", SetClassParams,
     "application/x-www-form-urlencoded (optional): class, create_class", true},
    {"GET", "meshes/{ref}/geometry", "The mesh as a file", GeometryParams, "", false},
    {"GET", "meshes/{ref}/heatmap", "A binary PLY coloured by distinction", HeatmapParams, "", false},
    {"GET", "meshes/{ref}/thumbnail", "A PNG of the mesh or of its most distinctive region", ThumbnailParams, "",
     false},
    {"GET", "meshes/{ref}/descriptors", "What is stored of its descriptors", NoParams, "", false},
    {"GET", "meshes/{ref}/distinction", "Its distinction per scale", NoParams, "", false},
    {"GET", "classes", "The classes, {name, parent, members}", NoParams, "", false},
    {"GET", "classification", "The classification as a .cla file", NoParams, "", false},
    {"POST", "classification", "Merge (or with replace, replace) a classification",
     OptionParams<ImportClassificationOptions>, "multipart/form-data: the file field 'cla'", true},
    {"GET", "query", "The stored meshes most like a stored one (id)", QueryParams, "", false},
    {"POST", "query", "The stored meshes most like an uploaded mesh, with its predicted class", QueryParams,
     kMeshUpload, false},
    {"GET", "classify", "The predicted class of a stored mesh (id)", QueryParams, "", false},
    {"POST", "classify", "The predicted class of an uploaded mesh", QueryParams, kMeshUpload, false},
    {"POST", "distinction", "The predicted distinction of an uploaded mesh at each vertex (SurfaceDistinction)",
     HeatmapParams, kMeshUpload, false},
};

bool Matches(const RouteSpec& route, const std::vector<std::string>& parts) {
  const std::vector<std::string> pattern = SplitRoute(route.path);
  if (pattern.size() != parts.size()) return false;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (pattern[i] == "{ref}" ? parts[i].empty() : pattern[i] != parts[i]) return false;
  }
  return true;
}

// The route of a method on an API path (its parts after /api/), or null; HEAD is GET's.
const RouteSpec* FindRoute(const std::string& method, const std::vector<std::string>& parts) {
  const std::string m = method == "HEAD" ? "GET" : method;
  for (const RouteSpec& route : kRoutes) {
    if (route.method == m && Matches(route, parts)) return &route;
  }
  return nullptr;
}

// The methods the route of an API path answers, "" for no route: 405's Allow header, OPTIONS.
std::string AllowedMethods(const std::vector<std::string>& parts) {
  std::string out;
  for (const RouteSpec& route : kRoutes) {
    if (!Matches(route, parts)) continue;
    out += (out.empty() ? "" : ", ") + std::string(route.method);
    if (std::string_view(route.method) == "GET") out += ", HEAD";
  }
  return out;
}

// The API as an OpenAPI 3.0 document, from kRoutes and the option structs' descriptions.
json OpenApiDocument() {
  json paths = json::object();
  for (const RouteSpec& route : kRoutes) {
    json op = {{"summary", route.summary}, {"parameters", route.parameters()}};
    if (std::string_view(route.path).find("{ref}") != std::string_view::npos) {
      op["parameters"].push_back({{"name", "ref"},
                                  {"in", "path"},
                                  {"required", true},
                                  {"description", "A stored mesh: its id (all digits) or its name"},
                                  {"schema", {{"type", "string"}}}});
    }
    if (*route.body != '\0') {
      const std::string body = route.body;
      const std::string type = body.substr(0, body.find(':') == std::string::npos ? body.find(' ') : body.find(':'));
      op["requestBody"] = {{"description", body}, {"content", {{type.substr(0, type.find(' ')), json::object()}}}};
    }
    op["responses"] = {{"200", {{"description", "OK"}}},
                       {"default", {{"description", "An error: {\"error\": {\"code\", \"message\"}}"}}}};
    if (route.write) {
      op["security"] = json::array({{{"bearer", json::array()}}});
      op["responses"]["401"] = {{"description", "No or a wrong token"}};
    }
    std::string lower = route.method;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    paths[std::string("/api/") + route.path][lower] = std::move(op);
  }
  return {{"openapi", "3.0.3"},
          {"info", {{"title", "shapedb serve"}, {"version", Version()}}},
          {"paths", paths},
          {"components", {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}}}}};
}

}  // namespace

Response ErrorResponse(const Status& status, int http) {
  Response r = JsonResponse(frontend::ErrorJson(status), http ? http : HttpStatusOf(status));
  if (status.IsUnauthenticated()) r.headers["WWW-Authenticate"] = "Bearer realm=\"shapedb\"";
  return r;
}

int HttpStatusOf(const Status& status) {
  switch (status.code()) {
    case Status::Code::kOk: return 200;
    case Status::Code::kNotFound: return 404;
    case Status::Code::kInvalidArgument: return 400;
    case Status::Code::kAlreadyExists: return 409;
    case Status::Code::kFailedPrecondition: return 409;
    case Status::Code::kNotSupported: return 403;
    case Status::Code::kCancelled: return 503;
    case Status::Code::kCorruption:
    case Status::Code::kIOError:
    case Status::Code::kInternal: return 500;
    case Status::Code::kUnauthenticated: return 401;
  }
  return 500;
}

namespace {

constexpr const char* kScratchPrefix = "shapedb-serve-";
constexpr const char* kScratchLock = ".lock";

// Removes the scratch folders of servers that died without removing theirs (SIGKILL, a crash):
// a live server holds an flock on its folder's lock file, so a folder whose lock can be taken
// has no server. A folder still without a lock file (made by a server before this rule, or
// one that is creating it this instant) is removed only when an hour old.
void RemoveDeadScratchFolders(const std::filesystem::path& tmp) {
  std::error_code ec;
  std::filesystem::directory_iterator it(tmp, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::filesystem::path dir = it->path();
    if (dir.filename().string().rfind(kScratchPrefix, 0) != 0 || !it->is_directory(ec)) continue;
    const int fd = ::open((dir / kScratchLock).c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) {
      const auto age = std::filesystem::file_time_type::clock::now() - std::filesystem::last_write_time(dir, ec);
      if (!ec && age > std::chrono::hours(1)) std::filesystem::remove_all(dir, ec);
      ec.clear();
      continue;
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) std::filesystem::remove_all(dir, ec);
    ::close(fd);
    ec.clear();
  }
}

}  // namespace

Routes::Routes(Database* db, ServerOptions options) : db_(db), options_(std::move(options)) {
  std::error_code ec;
  const std::filesystem::path tmp = std::filesystem::temp_directory_path(ec);
  if (!ec) {
    RemoveDeadScratchFolders(tmp);
    std::string dir = (tmp / (std::string(kScratchPrefix) + "XXXXXX")).string();
    if (::mkdtemp(dir.data()) != nullptr) {
      // Locked under another name, then renamed into place (the lock stays with the open file):
      // another server starting this instant never sees the lock file unlocked, so it cannot
      // take this folder for a dead server's.
      const std::filesystem::path lock = std::filesystem::path(dir) / kScratchLock;
      const std::filesystem::path unplaced = lock.string() + ".new";
      scratch_lock_ = ::open(unplaced.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0600);
      if (scratch_lock_ >= 0 && ::flock(scratch_lock_, LOCK_EX | LOCK_NB) == 0 &&
          ::rename(unplaced.c_str(), lock.c_str()) == 0) {
        temp_dir_ = dir;
      } else {
        std::filesystem::remove_all(dir, ec);
      }
    }
  }
  last_refresh_ = std::chrono::steady_clock::now();
}

Routes::~Routes() {
  std::error_code ec;
  if (!temp_dir_.empty()) std::filesystem::remove_all(temp_dir_, ec);
  if (scratch_lock_ >= 0) ::close(scratch_lock_);
}

Response Routes::Handle(const Request& request) noexcept {
  try {
    return Dispatch(request);
  } catch (const std::bad_alloc&) {
    return Error(Status::Internal("out of memory"), 503);
  } catch (const std::exception& e) {
    return Error(Status::Internal(std::string("internal error: ") + e.what()));
  } catch (...) {
    return Error(Status::Internal("internal error"));
  }
}

void Routes::MaybeRefresh() {
  if (!db_->read_only()) return;
  std::unique_lock<std::mutex> lock(refresh_mu_, std::try_to_lock);
  if (!lock.owns_lock()) return;  // another request is catching up right now
  const auto now = std::chrono::steady_clock::now();
  if (now - last_refresh_ < std::chrono::duration<double>(options_.refresh_seconds)) return;
  last_refresh_ = now;
  (void)db_->Refresh();  // a failed catch-up keeps the last state; the next request retries
}

Status Routes::Admit(const Request& head) const {
  if (auto host = head.headers.find("host"); host != head.headers.end() && !HostAllowed(host->second)) {
    return Status::NotSupported("Host '" + host->second +
                                "' does not name this server (start it with --allow-host NAME to serve a name)");
  }
  const std::string api = "/api/";
  if (head.path.rfind(api, 0) != 0 || head.method == "GET" || head.method == "HEAD") return Status::OK();
  const RouteSpec* route = FindRoute(head.method, SplitRoute(head.path.substr(api.size())));
  if (route == nullptr || !route->write) return Status::OK();  // a read, or Handle's 404 or 405
  return Authorize(head);
}

bool Routes::HostAllowed(const std::string& host) const {
  std::string name = Lower(host);
  if (!name.empty() && name.front() == '[') {  // an IPv6 literal, with or without a port
    const std::size_t close = name.find(']');
    if (close == std::string::npos) return false;
    in6_addr v6{};
    return ::inet_pton(AF_INET6, name.substr(1, close - 1).c_str(), &v6) == 1;
  }
  if (const std::size_t colon = name.rfind(':'); colon != std::string::npos) name.resize(colon);
  in_addr v4{};
  if (name == "localhost" || ::inet_pton(AF_INET, name.c_str(), &v4) == 1) return true;
  return std::any_of(options_.allow_hosts.begin(), options_.allow_hosts.end(),
                     [&name](const std::string& allowed) { return Lower(allowed) == name; });
}

Status Routes::Authorize(const Request& r) const {
  if (options_.read_only || db_->read_only()) {
    return Status::NotSupported("this server is read-only (started with --read-only)");
  }
  if (options_.token.empty()) return Status::NotSupported("writes are off: start the server with --token-file");
  auto it = r.headers.find("authorization");
  if (it == r.headers.end() || !frontend::BearerTokenMatches(it->second, options_.token)) {
    return Status::Unauthenticated("writes need the header 'Authorization: Bearer <token>' with the server's token");
  }
  return Status::OK();
}

Result<ImportedMesh> Routes::ReadUpload(const Request& r) const {
  auto it = r.uploads.find("mesh");
  if (it == r.uploads.end()) return Status::InvalidArgument("upload the mesh as the multipart/form-data field 'mesh'");
  const Request::Upload& up = it->second;
  if (up.content.size() > options_.max_upload_bytes) {
    return Status::InvalidArgument("upload of " + std::to_string(up.content.size()) + " bytes exceeds the limit");
  }
  // Self-contained formats only, by the file name's extension; the name is never opened.
  const std::string ext = Lower(std::filesystem::path(up.filename).extension().string());
  ReadMeshOptions o;
  o.max_file_bytes = options_.max_upload_bytes;
  o.max_elements = options_.max_upload_elements;
  if (ext == ".off") {
    o.format = MeshFormat::kOff;
  } else if (ext == ".obj") {
    o.format = MeshFormat::kObj;
  } else if (ext == ".ply" || ext == ".stl") {
    o.format = MeshFormat::kUnknown;  // ASCII or binary, from the content
  } else {
    return Status::InvalidArgument("upload '" + up.filename + "': unsupported format '" + ext +
                                   "' (upload .off, .obj, .ply or .stl)");
  }
  const std::string source = "upload " + std::filesystem::path(up.filename).filename().string();
  return ParseMesh(up.content, source, o.format, o);
}

Result<std::string> Routes::TempBytes(const std::function<Status(const std::string&)>& write, const char* ext) {
  if (temp_dir_.empty()) return Status::IOError("the server has no scratch folder");
  const std::string path = temp_dir_ + "/t" + std::to_string(temp_counter_++) + ext;
  Status s = write(path);
  std::string bytes = s.ok() ? ReadWhole(path) : std::string();
  std::error_code ec;
  std::filesystem::remove(path, ec);
  SHAPEDB_RETURN_IF_ERROR(s);
  return bytes;
}

Response Routes::Dispatch(const Request& r) {
  const std::string api = "/api/";
  if (r.path.compare(0, api.size(), api) == 0) {
    MaybeRefresh();
    return Api(r, r.path.substr(api.size()));
  }
  if (r.method == "GET" || r.method == "HEAD") return Static(r);
  return Error(Status::NotFound("no route " + r.method + " " + r.path), 404);
}

Response Routes::Static(const Request& r) const {
  if (options_.web_root.empty()) {
    return Error(Status::NotFound("no web page here (the server was started without one); the API is under /api/"));
  }
  // Only files named by a plain relative path under the web root; no '..', no hidden files.
  std::string rel = r.path == "/" ? "index.html" : r.path.substr(1);
  std::stringstream parts(rel);
  for (std::string part; std::getline(parts, part, '/');) {
    if (part.empty() || part[0] == '.' || part.find('\\') != std::string::npos) {
      return Error(Status::NotFound("no file " + r.path), 404);
    }
  }
  const std::filesystem::path file = std::filesystem::path(options_.web_root) / rel;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return Error(Status::NotFound("no file " + r.path), 404);
  Response out;
  out.content_type = ContentTypeOf(file.string());
  out.body = ReadWhole(file.string());
  return out;
}

Response Routes::Thumbnail(MeshId id, const Request& r) {
  int size = 128;
  if (const std::string* s = Param(r, "size")) {
    const Status st = ParseText("size", *s, &size);
    if (!st.ok()) return Error(st);
    if (size < 16 || size > 1024) return Error(Status::InvalidArgument("parameter size: must be 16 to 1024"));
  }
  Result<MeshInfo> info = db_->Get(id);
  if (!info.ok()) return Error(info.status());
  // view=icon: the most distinctive region (shapedb/applications.h) instead of the whole mesh;
  // heatmap=1 colours either by distinction. These depend on distinction, which every write
  // to a maintained database may change, so they are rendered afresh, never cached.
  const std::string* view = Param(r, "view");
  if (view != nullptr && *view != "icon" && *view != "whole") {
    return Error(Status::InvalidArgument("parameter view: must be icon or whole"));
  }
  const std::string* heat = Param(r, "heatmap");
  const bool heatmap = heat != nullptr && *heat == "1";
  if ((view != nullptr && *view == "icon") || heatmap) {
    IconOptions icon;
    icon.size = size;
    // The icon's scale: `scale`, else the default of every front end, so that the page shows
    // icons on any database.
    icon.scale = DefaultDisplayScale(db_->descriptor_config().scales);
    if (const std::string* s = Param(r, "scale")) {
      const Status st = ParseText("scale", *s, &icon.scale);
      if (!st.ok()) return Error(st);
    }
    icon.heatmap = heatmap;
    icon.whole = view == nullptr || *view == "whole";
    Result<std::string> png =
        TempBytes([&](const std::string& path) { return WriteIcon(*db_, id, path, icon); }, ".png");
    if (!png.ok()) return Error(png.status());
    Response out;
    out.content_type = "image/png";
    out.body = std::move(*png);
    return out;
  }
  const std::string key =
      std::to_string(id) + "/" + std::to_string(size) + "/" + std::to_string(info->inserted_unix_ms);
  {
    std::lock_guard<std::mutex> lock(thumbnails_mu_);
    auto it = thumbnails_.find(key);
    if (it != thumbnails_.end()) {
      Response out;
      out.content_type = "image/png";
      out.body = it->second;
      return out;
    }
  }
  Result<Mesh> mesh = db_->GetGeometry(id);
  if (!mesh.ok()) return Error(mesh.status());
  Result<std::string> png =
      TempBytes([&](const std::string& path) { return WriteThumbnail(path, *mesh, size); }, ".png");
  if (!png.ok()) return Error(png.status());
  {
    std::lock_guard<std::mutex> lock(thumbnails_mu_);
    if (thumbnails_.size() >= 4096) thumbnails_.clear();  // a bound, not a policy: renders are cheap
    thumbnails_[key] = *png;
  }
  Response out;
  out.content_type = "image/png";
  out.body = std::move(*png);
  return out;
}

Response Routes::Api(const Request& r, const std::string& rest) {
  const bool get = r.method == "GET" || r.method == "HEAD";
  const std::vector<std::string> parts = SplitRoute(rest);
  const std::string allowed = AllowedMethods(parts);
  if (allowed.empty()) return Error(Status::NotFound("no route " + r.path), 404);
  if (r.method == "OPTIONS") {
    Response out;
    out.status = 204;
    out.content_type.clear();
    out.headers["Allow"] = allowed + ", OPTIONS";
    return out;
  }
  if (FindRoute(r.method, parts) == nullptr) {
    Response out = Error(Status::NotSupported("method " + r.method + " is not allowed on " + r.path + " (allowed: " +
                                              allowed + ")"),
                         405);
    out.headers["Allow"] = allowed + ", OPTIONS";
    return out;
  }
  const std::string& what = parts[0];

  if (what == "status" && parts.size() == 1 && get) return StatusRoute();
  if (what == "openapi.json" && parts.size() == 1 && get) return JsonResponse(OpenApiDocument());

  if (what == "classes" && parts.size() == 1 && get) {
    Result<std::vector<ClassInfo>> classes = db_->Classes();
    if (!classes.ok()) return Error(classes.status());
    return JsonResponse(ToJson(*classes));
  }

  if (what == "classification" && parts.size() == 1 && (get || r.method == "POST")) {
    return get ? GetClassification() : ImportClassification(r);
  }

  if ((what == "query" || what == "classify") && parts.size() == 1 && (get || r.method == "POST")) {
    return QueryRoute(r, what == "classify");
  }

  if (what == "distinction" && parts.size() == 1 && r.method == "POST") return PredictedDistinction(r);

  if (what != "meshes") return Error(Status::NotFound("no route " + r.method + " " + r.path), 404);

  if (parts.size() == 1) {
    if (get) return ListMeshes(r);
    if (r.method == "POST") return InsertMesh(r);
    return Error(Status::NotFound("no route " + r.method + " " + r.path), 405);
  }

  Result<MeshId> id = frontend::ResolveMesh(*db_, parts[1]);
  if (!id.ok()) return Error(id.status());
  if (parts.size() == 2) {
    if (get) {
      Result<MeshInfo> info = db_->Get(*id);
      if (!info.ok()) return Error(info.status());
      return JsonResponse(ToJson(*info));
    }
    if (r.method == "DELETE") {
      const Status auth = Authorize(r);
      if (!auth.ok()) return Error(auth);
      WriteOptions w;
      w.sync = true;
      const Status s = db_->Remove(*id, w);
      if (!s.ok()) return Error(s);
      return JsonResponse({{"removed", *id}});
    }
    return Error(Status::NotFound("no route " + r.method + " " + r.path), 405);
  }
  if (parts.size() != 3) return Error(Status::NotFound("no route " + r.path), 404);
  const std::string& sub = parts[2];

  if (sub == "class" && (r.method == "PUT" || r.method == "POST")) return SetMeshClass(*id, r);
  if (!get) return Error(Status::NotFound("no route " + r.method + " " + r.path), 405);

  if (sub == "geometry") return Geometry(*id, r);
  if (sub == "heatmap") return Heatmap(*id, r);
  if (sub == "thumbnail") return Thumbnail(*id, r);
  if (sub == "descriptors") return Descriptors(*id);
  if (sub == "distinction") return Distinction(*id);
  return Error(Status::NotFound("no route " + r.path), 404);
}

Response Routes::StatusRoute() {
  Result<nlohmann::json> info = frontend::DatabaseInfoJson(*db_);
  if (!info.ok()) return Error(info.status());
  nlohmann::json j = std::move(info).value();
  j.erase("path");  // the server's folders are none of its clients' business
  j["read_only"] = db_->read_only() || options_.read_only;
  j["writes"] = !(db_->read_only() || options_.read_only) && !options_.token.empty();
  j["limits"] = {{"max_upload_bytes", options_.max_upload_bytes}, {"max_upload_elements", options_.max_upload_elements}};
  return JsonResponse(j);
}

Response Routes::QueryRoute(const Request& r, bool classify) {
  QueryOptions o;
  const Status parsed = frontend::ParseParams(r.params, {"id"}, &o);
  if (!parsed.ok()) return Error(parsed);
  const std::string* id_text = Param(r, "id");
  if (id_text != nullptr) {
    Result<MeshId> id = frontend::ResolveMesh(*db_, *id_text);
    if (!id.ok()) return Error(id.status());
    Result<MeshInfo> info = db_->Get(*id);
    if (!info.ok()) return Error(info.status());
    json j;
    if (classify) {
      // The stored mesh's own query (it does not vote for itself), as shapedb classify --id.
      Result<ClassifyResult> c = db_->ClassifyById(*id, o);
      if (!c.ok()) return Error(c.status());
      j = ToJson(*c);
    } else {
      Result<QueryResult> q = db_->QueryById(*id, o);
      if (!q.ok()) return Error(q.status());
      j = ToJson(*q);
    }
    j["input"] = frontend::MeshSummaryJson(*info);
    return JsonResponse(j);
  }
  if (r.method != "POST") {
    return Error(Status::InvalidArgument("give ?id=ID or NAME, or POST a mesh file as the multipart field 'mesh'"));
  }
  Result<ImportedMesh> mesh = ReadUpload(r);
  if (!mesh.ok()) return Error(mesh.status());
  // An uploaded query gets its predicted class on both routes (the page shows it).
  Result<ClassifyResult> c = db_->Classify(mesh->mesh, o);
  if (!c.ok()) return Error(c.status());
  json j = ToJson(*c);
  j["input"] = {{"vertices", mesh->mesh.V.rows()}, {"triangles", mesh->mesh.F.rows()}};
  return JsonResponse(j);
}

Response Routes::PredictedDistinction(const Request& r) {
  double scale = DefaultDisplayScale(db_->descriptor_config().scales);
  if (const std::string* s = Param(r, "scale")) {
    const Status st = ParseText("scale", *s, &scale);
    if (!st.ok()) return Error(st);
  }
  Result<ImportedMesh> mesh = ReadUpload(r);
  if (!mesh.ok()) return Error(mesh.status());
  Result<SurfaceDistinction> d = db_->PredictSurfaceDistinction(mesh->mesh, scale);
  if (!d.ok()) return Error(d.status());
  return JsonResponse(ToJson(*d));
}

Response Routes::ListMeshes(const Request& r) {
  // ListOptions by their own names: class (its subtree; an unknown one NotFound), after, limit
  // (at least 1).
  ListOptions o;
  const Status parsed = frontend::ParseParams(r.params, {}, &o);
  if (!parsed.ok()) return Error(parsed);
  Result<std::vector<MeshInfo>> meshes = db_->List(o);
  if (!meshes.ok()) return Error(meshes.status());
  json out = json::array();
  for (const MeshInfo& m : *meshes) out.push_back(frontend::MeshSummaryJson(m));
  return JsonResponse(out);
}

Response Routes::InsertMesh(const Request& r) {
  const Status auth = Authorize(r);
  if (!auth.ok()) return Error(auth);
  Result<ImportedMesh> mesh = ReadUpload(r);
  if (!mesh.ok()) return Error(mesh.status());
  InsertOptions o;
  const Status parsed = frontend::ParseParams(r.params, {}, &o);
  if (!parsed.ok()) return Error(parsed);
  const std::string& filename = r.uploads.find("mesh")->second.filename;
  if (o.name.empty()) o.name = std::filesystem::path(filename).stem().string();
  o.source_path = "upload:" + std::filesystem::path(filename).filename().string();
  o.write.sync = true;
  Result<MeshId> id = db_->Insert(mesh->mesh, o);
  if (!id.ok()) return Error(id.status());
  Result<MeshInfo> info = db_->Get(*id);
  if (!info.ok()) return Error(info.status());
  return JsonResponse(ToJson(*info), 201);
}

Response Routes::GetClassification() {
  Result<Classification> cla = db_->GetClassification();
  if (!cla.ok()) return Error(cla.status());
  Response out;
  out.content_type = "text/plain; charset=utf-8";
  out.body = FormatClassification(*cla);
  out.download_name = "classification.cla";
  return out;
}

Response Routes::ImportClassification(const Request& r) {
  const Status auth = Authorize(r);
  if (!auth.ok()) return Error(auth);
  const auto upload = r.uploads.find("cla");
  if (upload == r.uploads.end()) return Error(Status::InvalidArgument("give the .cla as the multipart file field 'cla'"));
  ImportClassificationOptions o;
  const Status parsed = frontend::ParseParams(r.params, {}, &o);
  if (!parsed.ok()) return Error(parsed);
  Result<Classification> cla = ParseClassification(upload->second.content, upload->second.filename);
  if (!cla.ok()) return Error(cla.status());
  o.write.sync = true;
  Result<ClassificationReport> report = db_->ImportClassification(*cla, o);
  if (!report.ok()) return Error(report.status());
  return JsonResponse(ToJson(*report));
}

Response Routes::SetMeshClass(MeshId id, const Request& r) {
  const Status auth = Authorize(r);
  if (!auth.ok()) return Error(auth);
  const std::string* cls = Param(r, "class");
  if (cls == nullptr) return Error(Status::InvalidArgument("give the field 'class' (empty to unclassify)"));
  SetClassOptions o;
  const Status parsed = frontend::ParseParams(r.params, {"class"}, &o);
  if (!parsed.ok()) return Error(parsed);
  o.write.sync = true;
  const Status s = db_->SetClass(id, *cls, o);
  if (!s.ok()) return Error(s);
  Result<MeshInfo> info = db_->Get(id);
  if (!info.ok()) return Error(info.status());
  return JsonResponse(ToJson(*info));
}

Response Routes::Geometry(MeshId id, const Request& r) {
  const std::string format = Param(r, "format") ? Lower(*Param(r, "format")) : "off";
  if (format != "off" && format != "obj" && format != "ply" && format != "stl") {
    return Error(Status::InvalidArgument("parameter format: '" + format + "' is not off, obj, ply or stl"));
  }
  Result<MeshInfo> info = db_->Get(id);
  if (!info.ok()) return Error(info.status());
  Result<Mesh> mesh = db_->GetGeometry(id);
  if (!mesh.ok()) return Error(mesh.status());
  Result<std::string> bytes =
      TempBytes([&](const std::string& path) { return WriteMeshFile(path, *mesh); }, ("." + format).c_str());
  if (!bytes.ok()) return Error(bytes.status());
  Response out;
  out.content_type = format == "off" || format == "obj" ? "text/plain; charset=utf-8" : "application/octet-stream";
  out.body = std::move(*bytes);
  out.download_name = info->name + "." + format;
  return out;
}

Response Routes::Heatmap(MeshId id, const Request& r) {
  double scale = DefaultDisplayScale(db_->descriptor_config().scales);
  if (const std::string* s = Param(r, "scale")) {
    const Status st = ParseText("scale", *s, &scale);
    if (!st.ok()) return Error(st);
  }
  Result<std::string> bytes =
      TempBytes([&](const std::string& path) { return db_->ExportHeatmap(id, scale, path); }, ".ply");
  if (!bytes.ok()) return Error(bytes.status());
  Response out;
  out.content_type = "application/octet-stream";
  out.body = std::move(*bytes);
  return out;
}

Response Routes::Descriptors(MeshId id) {
  Result<StoredDescriptors> d = db_->GetDescriptors(id);
  if (!d.ok()) return Error(d.status());
  // What is stored, by shape: the numbers themselves are tens of megabytes.
  json compressed = json::object();
  for (int t = 0; t < kDescriptorTypeCount; ++t) {
    json dims = json::array();
    for (const DescriptorMatrix& m : d->compressed[static_cast<std::size_t>(t)]) dims.push_back(m.cols());
    compressed[DescriptorTypeName(static_cast<DescriptorType>(t))] = dims;
  }
  json hsd = json::array();
  for (const DescriptorMatrix& m : d->hsd) hsd.push_back(m.cols());
  return JsonResponse(
      {{"points", d->positions.rows()},
       {"scales", d->scales},
       {"mean_distance", d->mean_distance},
       {"radius", d->radius},
       {"hsd_dimensions", hsd},
       {"compressed_dimensions", compressed},
       {"pca_generation", d->pca_generation},
       {"global_dimensions", {{"ghsd", d->ghsd.size()}, {"d2", d->d2.size()}, {"shells", d->shells.size()}}}});
}

Response Routes::Distinction(MeshId id) {
  Result<MeshDistinction> d = db_->GetDistinction(id);
  if (!d.ok()) return Error(d.status());
  Result<StoredDescriptors> desc = db_->GetDescriptors(id);
  if (!desc.ok()) return Error(desc.status());
  json j = ToJson(*d);
  j["points"] = ToJson(desc->positions);
  return JsonResponse(j);
}

}  // namespace shapedb::server
