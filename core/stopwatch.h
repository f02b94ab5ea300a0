#pragma once

#include <chrono>

// Wall-clock intervals for the timing_ms fields of results.
namespace posedb::core {

class Stopwatch {
 public:
  Stopwatch() : start_(Clock::now()) {}
  // Milliseconds since construction or the last Restart().
  double ElapsedMs() const {
    return std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
  }
  // Returns ElapsedMs() and starts a new interval.
  double Lap() {
    const auto now = Clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - start_).count();
    start_ = now;
    return ms;
  }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

}  // namespace posedb::core
