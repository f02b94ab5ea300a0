// The job queue's own capacity (issue 17): claims per second and claim latency with 1, 2 and 4
// claimers, each on its own store (its own connections, as worker processes have), taking and
// completing every one of N drop jobs queued behind M finished ones. No job may be claimed
// twice; the program exits 1 when one is.
//   queue_benchmark DATABASE [JOBS=10000] [FINISHED=0]
// DATABASE: a SQLite file path or a postgresql:// URL (use an empty database or schema:
// the run adds its jobs). bench/RESULTS.md has the figures.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "storage/open_store.h"
#include "storage/store.h"

namespace {

using posedb::storage::JobRecord;
using posedb::storage::JobType;
using posedb::storage::Store;

constexpr posedb::storage::TimestampMs kNow = 1'800'000'000'000;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: queue_benchmark DATABASE [JOBS] [FINISHED]\n");
    return 2;
  }
  const std::string db = argv[1];
  const int jobs = argc > 2 ? std::atoi(argv[2]) : 10000;
  const int finished = argc > 3 ? std::atoi(argv[3]) : 0;
  auto opened = posedb::storage::OpenStore(db);
  if (!opened.ok()) {
    std::fprintf(stderr, "%s\n", opened.status().ToString().c_str());
    return 1;
  }
  Store& store = **opened;
  posedb::storage::NewModel model;
  model.model.id = posedb::storage::NewId("m");
  model.model.name = "bench";
  model.model.format = "stl";
  model.model.unit = "mm";
  model.model.options_json = "{\"bench\":\"" + model.model.id + "\"}";
  model.model.sha256 = model.model.id;
  model.original = "solid";
  model.job.id = posedb::storage::NewId("j");
  model.job.model_id = model.model.id;
  if (!store.CreateModel(model).ok()) return 1;
  // The model's own poses job is not the benchmark's: it ends at once.
  if (auto lease = store.ClaimJob("setup", kNow, 60'000); lease.ok() && lease->has_value()) {
    (void)store.FailJob(**lease, "{}", false, 0, kNow);
  }
  const auto enqueue = [&](int n) {
    for (int i = 0; i < n; ++i) {
      JobRecord job;
      job.id = posedb::storage::NewId("j");
      job.type = JobType::kDrops;
      job.model_id = model.model.id;
      job.created_ms = kNow + i;
      if (!store.EnqueueJob(job).ok()) std::exit(1);
    }
  };
  // The finished jobs first: claimed and failed for good (max_attempts 0 ends them at once).
  if (finished > 0) {
    enqueue(finished);
    for (;;) {
      auto lease = store.ClaimJob("setup", kNow + finished, 60'000);
      if (!lease.ok() || !lease->has_value()) break;
      (void)store.FailJob(**lease, "{}", false, 0, kNow);
    }
  }
  std::printf("database %s, %d finished jobs behind\n", posedb::storage::DisplayName(db).c_str(),
              finished);
  std::printf("%-9s %8s %12s %12s %12s\n", "claimers", "jobs", "claims/s", "p50 ms", "p99 ms");
  for (const int claimers : {1, 2, 4}) {
    enqueue(jobs);
    std::vector<std::unique_ptr<Store>> stores;
    for (int c = 0; c < claimers; ++c) stores.push_back(std::move(*posedb::storage::OpenStore(db)));
    std::mutex mu;
    std::set<std::string> claimed;
    std::vector<double> latencies;
    int duplicates = 0;
    const auto start = std::chrono::steady_clock::now();
    std::vector<std::thread> threads;
    for (int c = 0; c < claimers; ++c) {
      threads.emplace_back([&, c] {
        std::vector<double> mine;
        for (;;) {
          const auto t0 = std::chrono::steady_clock::now();
          auto lease = stores[c]->ClaimJob("bench-" + std::to_string(c), kNow + 2 * jobs, 60'000);
          const auto t1 = std::chrono::steady_clock::now();
          if (!lease.ok()) continue;
          if (!lease->has_value()) break;
          mine.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
          posedb::storage::DropJobResults results;
          results.run.id = posedb::storage::NewId("d");
          results.run.model_id = model.model.id;
          results.job_result_json = "{}";
          while (!stores[c]->CompleteDropJob(**lease, results, kNow).ok()) {
          }
          std::lock_guard<std::mutex> lock(mu);
          if (!claimed.insert((*lease)->job.id).second) ++duplicates;
        }
        std::lock_guard<std::mutex> lock(mu);
        latencies.insert(latencies.end(), mine.begin(), mine.end());
      });
    }
    for (auto& t : threads) t.join();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%-9d %8zu %12.0f %12.2f %12.2f%s\n", claimers, claimed.size(),
                static_cast<double>(claimed.size()) / seconds, Percentile(latencies, 0.5),
                Percentile(latencies, 0.99), duplicates > 0 ? "  CLAIMED TWICE" : "");
    if (duplicates > 0 || static_cast<int>(claimed.size()) != jobs) return 1;
  }
  return 0;
}
