// Parallel loops whose calls can fail, on TBB's shared pool.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "shapedb/status.h"

namespace shapedb::engine {

// Calls fn(i) -> Status for every i in [begin, end), in parallel, and returns the error of the
// lowest i whose call failed, or OK. Every call runs even after one fails, so the outcome never
// depends on scheduling; fn must be safe to call concurrently for distinct i. `grain` is the
// fewest indices a task takes (1: every index may run on its own thread, for heavy calls).
template <typename Fn>
[[nodiscard]] Status ParallelForStatus(std::size_t begin, std::size_t end, Fn&& fn, std::size_t grain = 1) {
  if (end <= begin) return Status::OK();
  std::vector<Status> status(end - begin);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end, grain), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) status[i - begin] = fn(i);
  });
  for (Status& s : status) {
    if (!s.ok()) return std::move(s);
  }
  return Status::OK();
}

}  // namespace shapedb::engine
