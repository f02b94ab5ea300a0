#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <functional>
#include <thread>
#include <vector>

namespace posedb::core {

// Runs work(k) for every k < count on up to `threads` threads (the calling one among them),
// each taking the next index in turn; returns when all are done. For a few coarse pieces of
// one request (a frame's blobs): threads are started per call, not pooled.
inline void ForEachIndex(std::size_t count, int threads,
                         const std::function<void(std::size_t)>& work) {
  std::atomic<std::size_t> next{0};
  auto drain = [&] {
    for (std::size_t k = next++; k < count; k = next++) work(k);
  };
  std::vector<std::thread> helpers;
  const std::size_t extra =
      std::min(count, static_cast<std::size_t>(std::max(1, threads))) - (count > 0);
  for (std::size_t i = 0; i < extra; ++i) helpers.emplace_back(drain);
  drain();
  for (std::thread& t : helpers) t.join();
}

}  // namespace posedb::core
