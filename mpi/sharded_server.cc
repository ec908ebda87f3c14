#include "mpi/sharded_server.h"

// After Eigen: httplib includes <resolv.h>, whose _res macro breaks Eigen's headers.
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <future>
#include <iostream>
#include <mutex>
#include <thread>

#include <unistd.h>

#include "frontend/json.h"
#include "mpi/sharded_query.h"

namespace shapedb::mpi {
namespace {

using nlohmann::json;

// A request for the ranks, from an HTTP worker to rank 0's main thread.
struct Job {
  enum Kind : std::uint8_t { kInfo = 1, kQueryId = 2, kQueryFile = 3, kStop = 4 };
  Kind kind = kInfo;
  MeshId id = 0;
  int top = 10;
  std::string path;  // kQueryFile: the uploaded mesh, written by rank 0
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
std::pair<int, json> RunJob(const Comm& comm, OpenShard* shard, Job::Kind kind, MeshId id, int top,
                            const std::string& path) {
  QueryOptions o;
  o.top = top;
  if (kind == Job::kInfo) {
    Result<std::vector<MeshInfo>> meshes = shard->db->List();
    const Status s = comm.Agree(meshes.status());
    if (!s.ok()) return {HttpStatusOf(s), frontend::ErrorJson(s)};
    const std::uint64_t total = comm.Sum(meshes->size());
    return {200, json{{"shards", shard->manifest.shards}, {"rule", shard->manifest.rule},
                      {"next_id", shard->manifest.next_id}, {"generation", shard->manifest.generation},
                      {"built", shard->manifest.built}, {"meshes", total}}};
  }
  ShardedQueryResult r;
  const Status s = kind == Job::kQueryId ? ShardedQueryById(comm, *shard->impl, shard->manifest.shards, id, o, &r)
                                         : ShardedQueryFile(comm, *shard->impl, path, o, &r);
  if (!s.ok()) return {HttpStatusOf(s), frontend::ErrorJson(s)};
  return {200, ShardedQueryJson(kind == Job::kQueryId ? json(id) : json("upload"), r.result)};
}

}  // namespace

nlohmann::json ShardedQueryJson(const nlohmann::json& query, const QueryResult& result) {
  json matches = json::array();
  for (const QueryMatch& m : result.matches) {
    matches.push_back({{"id", m.id}, {"name", m.name}, {"class", m.class_name}, {"cost", m.cost},
                       {"matched", m.matched}, {"complete_scales", m.complete_scales}});
  }
  return {{"query", query}, {"targets", result.targets}, {"searched", result.searched}, {"stale", result.stale},
          {"matches", matches}};
}

Status ServeSharded(const Comm& comm, OpenShard* shard, const ShardedServerOptions& options) {
  if (comm.rank() != 0) {
    // Every request rank 0 broadcasts, until the stop.
    for (;;) {
      const std::string bytes = comm.Broadcast(std::string(), 0);
      ByteReader r(bytes);
      std::uint8_t kind = 0;
      MeshId id = 0;
      int top = 10;
      if (!r.Get(&kind).ok() || !r.Get(&id).ok() || !r.Get(&top).ok()) return Status::Internal("a malformed request");
      if (kind == Job::kStop) return Status::OK();
      (void)RunJob(comm, shard, static_cast<Job::Kind>(kind), id, top, std::string());
    }
  }
  JobQueue queue;
  httplib::Server http;
  http.new_task_queue = [&] { return new httplib::ThreadPool(static_cast<std::size_t>(std::max(1, options.threads))); };
  const auto answer = [](httplib::Response& res, std::pair<int, json> a) {
    res.status = a.first;
    res.set_content(a.second.dump(), "application/json");
  };
  const auto top_of = [](const httplib::Request& req) {
    const int top = req.has_param("top") ? std::atoi(req.get_param_value("top").c_str()) : 10;
    return std::clamp(top, 1, 100000);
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
    job->top = top_of(req);
    answer(res, queue.Push(std::move(job)).get());
  });
  std::atomic<std::uint64_t> uploads{0};
  http.Post("/api/query", [&](const httplib::Request& req, httplib::Response& res) {
    const std::string format = req.has_param("format") ? req.get_param_value("format") : "off";
    if (format != "off" && format != "obj" && format != "ply" && format != "stl") {
      answer(res, {400, frontend::ErrorJson(Status::InvalidArgument("format must be off, obj, ply or stl"))});
      return;
    }
    const std::string path = (std::filesystem::temp_directory_path() /
                              ("shapedb-mpi-upload-" + std::to_string(::getpid()) + "-" +
                               std::to_string(uploads++) + "." + format))
                                 .string();
    {
      std::ofstream out(path, std::ios::binary);
      out.write(req.body.data(), static_cast<std::streamsize>(req.body.size()));
    }
    auto job = std::make_unique<Job>();
    job->kind = Job::kQueryFile;
    job->path = path;
    job->top = top_of(req);
    answer(res, queue.Push(std::move(job)).get());
    std::error_code ec;
    std::filesystem::remove(path, ec);
  });
  http.Post("/api/shutdown", [&](const httplib::Request& req, httplib::Response& res) {
    if (options.token.empty() || req.get_header_value("X-Shapedb-Token") != options.token) {
      answer(res, {403, frontend::ErrorJson(Status::FailedPrecondition("shutdown needs the server's token"))});
      return;
    }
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
    ByteWriter stop;
    stop.Put<std::uint8_t>(Job::kStop);
    stop.Put<MeshId>(0);
    stop.Put<int>(0);
    (void)comm.Broadcast(stop.Take(), 0);
    return Status::IOError("cannot listen on " + options.host + ":" + std::to_string(options.port));
  }
  std::cout << json{{"listening", options.host + ":" + std::to_string(port)}}.dump() << std::endl;
  std::thread listener([&] { http.listen_after_bind(); });
  for (;;) {
    std::unique_ptr<Job> job = queue.Pop();
    ByteWriter w;
    w.Put<std::uint8_t>(job->kind);
    w.Put<MeshId>(job->id);
    w.Put<int>(job->top);
    (void)comm.Broadcast(w.Take(), 0);
    if (job->kind == Job::kStop) {
      queue.Close();
      job->answer.set_value({200, json{{"stopping", true}}});
      break;
    }
    job->answer.set_value(RunJob(comm, shard, job->kind, job->id, job->top, job->path));
  }
  // Let the shutdown answer go out, then stop listening.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  http.stop();
  listener.join();
  return Status::OK();
}

}  // namespace shapedb::mpi
