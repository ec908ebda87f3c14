// Time for reports of where time went: a wall-clock stopwatch, and the Unix time records store.
#pragma once

#include <chrono>
#include <cstdint>

namespace shapedb::engine {

// Seconds of wall time since construction or the last Restart (steady clock: never jumps).
class Stopwatch {
 public:
  using Clock = std::chrono::steady_clock;

  Stopwatch() : start_(Clock::now()) {}
  [[nodiscard]] double Seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  // The seconds so far, and starts again from now.
  double Restart() {
    const Clock::time_point now = Clock::now();
    const double s = std::chrono::duration<double>(now - start_).count();
    start_ = now;
    return s;
  }

 private:
  Clock::time_point start_;
};

// Milliseconds since the Unix epoch (system clock), the unit of every time a record stores.
[[nodiscard]] inline std::int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace shapedb::engine
