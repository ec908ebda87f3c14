#include "mpi/sharded_server.h"

// After Eigen: httplib includes <resolv.h>, whose _res macro breaks Eigen's headers.
#include <httplib.h>

#include <algorithm>
#include <charconv>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <future>
#include <iostream>
#include <mutex>
#include <thread>

#include "frontend/json.h"
#include "frontend/params.h"
#include "mpi/sharded_maintenance.h"
#include "mpi/sharded_query.h"

namespace shapedb::mpi {
namespace {

using nlohmann::json;

// A request for the ranks, from an HTTP worker to rank 0's main thread.
struct Job {
  enum Kind : std::uint8_t { kInfo = 1, kQueryId = 2, kQueryFile = 3, kStop = 4, kInsert = 5, kRemove = 6, kSetClass = 7 };
  Kind kind = kInfo;
  MeshId id = 0;
  // The query string, parsed on every rank by the single server's rule (ParseQueryParams).
  std::vector<std::pair<std::string, std::string>> params;
  std::string path;  // kQueryFile, kInsert: the uploaded mesh, written by rank 0 (read there only)
  std::string class_name, name, source;  // kInsert (class_name: kSetClass too)
  std::promise<std::pair<int, json>> answer;
};

class JobQueue {
 public:
  std::future<std::pair<int, json>> Push(std::unique_ptr<Job> job) {
    std::future<std::pair<int, json>> f = job->answer.get_future();
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (closed_) {
        job->answer.set_value({503, frontend::ErrorJson(Status::Cancelled("the server is stopping"))});
        return f;
      }
      jobs_.push_back(std::move(job));
    }
    cv_.notify_one();
    return f;
  }
  // Refuses every later job, and every one still waiting.
  void Close() {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
    for (auto& job : jobs_) job->answer.set_value({503, frontend::ErrorJson(Status::Cancelled("the server is stopping"))});
    jobs_.clear();
  }
  std::unique_ptr<Job> Pop() {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return !jobs_.empty(); });
    std::unique_ptr<Job> job = std::move(jobs_.front());
    jobs_.pop_front();
    return job;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::unique_ptr<Job>> jobs_;
  bool closed_ = false;
};

int HttpStatusOf(const Status& s) {
  if (s.IsNotFound()) return 404;
  if (s.IsInvalidArgument()) return 400;
  if (s.IsFailedPrecondition()) return 409;
  return 500;
}

// One request on every rank (rank 0's job, broadcast): the answer on rank 0.
std::pair<int, json> RunJob(const Comm& comm, const std::string& dir, OpenShard* shard, const Job& job,
                            ShardCandidateIndex* candidates) {
  if (job.kind == Job::kInsert || job.kind == Job::kRemove || job.kind == Job::kSetClass) {
    ShardedWriteReport r;
    const Status s = job.kind == Job::kInsert
                         ? ShardedInsert(comm, dir, shard, {job.path, job.class_name, job.name, job.source}, &r)
                     : job.kind == Job::kRemove ? ShardedRemove(comm, dir, shard, job.id, &r)
                                                : ShardedSetClass(comm, dir, shard, job.id, job.class_name, &r);
    if (!s.ok()) return {HttpStatusOf(s), frontend::ErrorJson(s)};
    const char* done = job.kind == Job::kInsert ? "inserted" : job.kind == Job::kRemove ? "removed" : "set_class";
    return {job.kind == Job::kInsert ? 201 : 200, json{{done, r.id},
                                                       {"lists_changed", r.lists_changed},
                                                       {"records_written", r.records_written},
                                                       {"seconds", r.seconds}}};
  }
  if (job.kind == Job::kInfo) {
    Result<std::vector<MeshInfo>> meshes = shard->db->List();
    const Status s = comm.Agree(meshes.status());
    if (!s.ok()) return {HttpStatusOf(s), frontend::ErrorJson(s)};
    const std::uint64_t total = comm.Sum(meshes->size());
    return {200, json{{"shards", shard->manifest.shards}, {"rule", shard->manifest.rule},
                      {"next_id", shard->manifest.next_id}, {"generation", shard->manifest.generation},
                      {"built", shard->manifest.built}, {"meshes", total}}};
  }
  // Every rank parses the same parameters the same way: all refuse, or none.
  QueryOptions o;
  const std::multimap<std::string, std::string> params(job.params.begin(), job.params.end());
  const Status parsed = frontend::ParseQueryParams(params, {"id", "format"}, &o);
  if (!parsed.ok()) return {HttpStatusOf(parsed), frontend::ErrorJson(parsed)};
  ShardedQueryResult r;
  const Status s = job.kind == Job::kQueryId
                       ? ShardedQueryById(comm, *shard->impl, shard->manifest.shards, job.id, o, candidates, &r)
                       : ShardedQueryFile(comm, *shard->impl, job.path, o, candidates, &r);
  if (!s.ok()) return {HttpStatusOf(s), frontend::ErrorJson(s)};
  return {200, ShardedQueryJson(job.kind == Job::kQueryId ? json(job.id) : json("upload"), r.result)};
}

std::string EncodeJob(const Job& job) {
  ByteWriter w;
  w.Put<std::uint8_t>(job.kind);
  w.Put<MeshId>(job.id);
  w.PutString(job.class_name);
  w.PutString(job.name);
  w.PutString(job.source);
  w.Put<std::uint64_t>(job.params.size());
  for (const auto& [k, v] : job.params) {
    w.PutString(k);
    w.PutString(v);
  }
  return w.Take();
}

Status DecodeJob(const std::string& bytes, Job* job) {
  ByteReader r(bytes);
  std::uint8_t kind = 0;
  std::uint64_t n = 0;
  SHAPEDB_RETURN_IF_ERROR(r.Get(&kind));
  SHAPEDB_RETURN_IF_ERROR(r.Get(&job->id));
  SHAPEDB_RETURN_IF_ERROR(r.GetString(&job->class_name));
  SHAPEDB_RETURN_IF_ERROR(r.GetString(&job->name));
  SHAPEDB_RETURN_IF_ERROR(r.GetString(&job->source));
  SHAPEDB_RETURN_IF_ERROR(r.Get(&n));
  job->kind = static_cast<Job::Kind>(kind);
  for (std::uint64_t i = 0; i < n; ++i) {
    std::string k, v;
    SHAPEDB_RETURN_IF_ERROR(r.GetString(&k));
    SHAPEDB_RETURN_IF_ERROR(r.GetString(&v));
    job->params.emplace_back(std::move(k), std::move(v));
  }
  return Status::OK();
}

}  // namespace

nlohmann::json ShardedQueryJson(const nlohmann::json& query, const QueryResult& result) {
  json matches = json::array();
  for (const QueryMatch& m : result.matches) {
    matches.push_back({{"id", m.id}, {"name", m.name}, {"class", m.class_name}, {"cost", m.cost},
                       {"matched", m.matched}, {"complete_scales", m.complete_scales}});
  }
  return {{"query", query},        {"targets", result.targets}, {"candidates", result.candidates},
          {"searched", result.searched}, {"stale", result.stale},     {"seconds", result.seconds},
          {"matches", matches}};
}

Status ServeSharded(const Comm& comm, const std::string& dir, OpenShard* shard, const ShardedServerOptions& options) {
  ShardCandidateIndex candidates;  // built by the first query that needs it
  if (comm.rank() != 0) {
    // Every request rank 0 broadcasts, until the stop.
    for (;;) {
      Job job;
      if (!DecodeJob(comm.Broadcast(std::string(), 0), &job).ok()) return Status::Internal("a malformed request");
      if (job.kind == Job::kStop) return Status::OK();
      (void)RunJob(comm, dir, shard, job, &candidates);
    }
  }
  JobQueue queue;
  httplib::Server http;
  http.new_task_queue = [&] { return new httplib::ThreadPool(static_cast<std::size_t>(std::max(1, options.threads))); };
  const auto answer = [](httplib::Response& res, std::pair<int, json> a) {
    res.status = a.first;
    res.set_content(a.second.dump(), "application/json");
  };
  const auto params_of = [](const httplib::Request& req) {
    return std::vector<std::pair<std::string, std::string>>(req.params.begin(), req.params.end());
  };
  http.Get("/api/health", [&](const httplib::Request&, httplib::Response& res) {
    answer(res, {200, json{{"ok", true}, {"shards", shard->manifest.shards}}});
  });
  http.Get("/api/info", [&](const httplib::Request&, httplib::Response& res) {
    auto job = std::make_unique<Job>();
    job->kind = Job::kInfo;
    answer(res, queue.Push(std::move(job)).get());
  });
  http.Get("/api/query", [&](const httplib::Request& req, httplib::Response& res) {
    MeshId id = 0;
    const std::string text = req.has_param("id") ? req.get_param_value("id") : std::string();
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
    if (text.empty() || ec != std::errc() || end != text.data() + text.size()) {
      answer(res, {400, frontend::ErrorJson(Status::InvalidArgument("give ?id=MESH_ID or POST a mesh file"))});
      return;
    }
    auto job = std::make_unique<Job>();
    job->kind = Job::kQueryId;
    job->id = id;
    job->params = params_of(req);
    answer(res, queue.Push(std::move(job)).get());
  });
  http.Post("/api/query", [&](const httplib::Request& req, httplib::Response& res) {
    const std::string format = req.has_param("format") ? req.get_param_value("format") : "off";
    if (format != "off" && format != "obj" && format != "ply" && format != "stl") {
      answer(res, {400, frontend::ErrorJson(Status::InvalidArgument("format must be off, obj, ply or stl"))});
      return;
    }
    const ScopedTempFile upload(req.body, "." + format);
    if (!upload.status().ok()) return answer(res, {500, frontend::ErrorJson(upload.status())});
    auto job = std::make_unique<Job>();
    job->kind = Job::kQueryFile;
    job->path = upload.path();
    job->params = params_of(req);
    answer(res, queue.Push(std::move(job)).get());
  });
  // Writes and shutdown: the token, as `shapedb serve` takes it or in X-Shapedb-Token.
  const auto authorized = [&](const httplib::Request& req) {
    return !options.token.empty() && (frontend::BearerTokenMatches(req.get_header_value("Authorization"), options.token) ||
                                      frontend::SameToken(req.get_header_value("X-Shapedb-Token"), options.token));
  };
  const auto refuse = [&](httplib::Response& res, const std::string& what) {
    answer(res, {403, frontend::ErrorJson(Status::FailedPrecondition(
                          what + " needs the server's token (header 'Authorization: Bearer <token>')"))});
  };
  http.Post("/api/meshes", [&](const httplib::Request& req, httplib::Response& res) {
    if (!authorized(req)) return refuse(res, "a write");
    // The mesh: multipart field "mesh" (its file name gives the format and the default name), or
    // the body with ?format=.
    std::string content, filename;
    if (req.is_multipart_form_data()) {
      if (!req.has_file("mesh")) {
        answer(res, {400, frontend::ErrorJson(Status::InvalidArgument("give the mesh file in the field 'mesh'"))});
        return;
      }
      const httplib::MultipartFormData f = req.get_file_value("mesh");
      content = f.content;
      filename = std::filesystem::path(f.filename).filename().string();
    } else {
      const std::string format = req.has_param("format") ? req.get_param_value("format") : "off";
      content = req.body;
      filename = "upload." + format;
    }
    const std::string ext = std::filesystem::path(filename).extension().string();
    if (ext != ".off" && ext != ".obj" && ext != ".ply" && ext != ".stl") {
      answer(res, {400, frontend::ErrorJson(Status::InvalidArgument("the mesh must be off, obj, ply or stl"))});
      return;
    }
    const ScopedTempFile upload(content, ext);
    if (!upload.status().ok()) return answer(res, {500, frontend::ErrorJson(upload.status())});
    auto job = std::make_unique<Job>();
    job->kind = Job::kInsert;
    job->path = upload.path();
    job->class_name = req.has_param("class") ? req.get_param_value("class") : std::string();
    job->name = req.has_param("name") ? req.get_param_value("name") : std::filesystem::path(filename).stem().string();
    job->source = "upload:" + filename;
    answer(res, queue.Push(std::move(job)).get());
  });
  http.Delete(R"(/api/meshes/(\d+))", [&](const httplib::Request& req, httplib::Response& res) {
    if (!authorized(req)) return refuse(res, "a write");
    MeshId id = 0;
    const std::string text = req.matches[1];
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
    if (ec != std::errc() || end != text.data() + text.size()) {
      answer(res, {400, frontend::ErrorJson(Status::InvalidArgument("no mesh id " + text))});
      return;
    }
    auto job = std::make_unique<Job>();
    job->kind = Job::kRemove;
    job->id = id;
    answer(res, queue.Push(std::move(job)).get());
  });
  const auto set_class = [&](const httplib::Request& req, httplib::Response& res) {
    if (!authorized(req)) return refuse(res, "a write");
    MeshId id = 0;
    const std::string text = req.matches[1];
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
    if (ec != std::errc() || end != text.data() + text.size() || !req.has_param("class")) {
      answer(res, {400, frontend::ErrorJson(Status::InvalidArgument("give a mesh id and the field 'class' (empty to "
                                                                    "unclassify)"))});
      return;
    }
    auto job = std::make_unique<Job>();
    job->kind = Job::kSetClass;
    job->id = id;
    job->class_name = req.get_param_value("class");
    answer(res, queue.Push(std::move(job)).get());
  };
  http.Put(R"(/api/meshes/(\d+)/class)", set_class);
  http.Post(R"(/api/meshes/(\d+)/class)", set_class);
  http.Post("/api/shutdown", [&](const httplib::Request& req, httplib::Response& res) {
    if (!authorized(req)) return refuse(res, "shutdown");
    auto job = std::make_unique<Job>();
    job->kind = Job::kStop;
    answer(res, queue.Push(std::move(job)).get());
  });
  int port = options.port;
  if (port == 0) {
    port = http.bind_to_any_port(options.host.c_str());
  } else if (!http.bind_to_port(options.host.c_str(), port)) {
    port = -1;
  }
  // Every rank learns whether rank 0 listens (the others are waiting for its first request).
  if (port < 0) {
    Job stop;
    stop.kind = Job::kStop;
    (void)comm.Broadcast(EncodeJob(stop), 0);
    return Status::IOError("cannot listen on " + options.host + ":" + std::to_string(options.port));
  }
  std::cout << json{{"listening", options.host + ":" + std::to_string(port)}}.dump() << std::endl;
  std::thread listener([&] { http.listen_after_bind(); });
  for (;;) {
    std::unique_ptr<Job> job = queue.Pop();
    (void)comm.Broadcast(EncodeJob(*job), 0);
    if (job->kind == Job::kStop) {
      queue.Close();
      job->answer.set_value({200, json{{"stopping", true}}});
      break;
    }
    job->answer.set_value(RunJob(comm, dir, shard, *job, &candidates));
  }
  // Let the shutdown answer go out, then stop listening.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  http.stop();
  listener.join();
  return Status::OK();
}

}  // namespace shapedb::mpi
