#pragma once

#include <map>
#include <string>
#include <tuple>
#include <vector>

#include "core/mutex.h"
#include "core/thread_annotations.h"

// Prometheus text metrics (exposition format 0.0.4): request counts and latency histograms
// per route, job outcomes; gauges are sampled by the caller when rendering. Thread-safe.
namespace posedb::api {

class Metrics {
 public:
  void ObserveRequest(const std::string& route, const std::string& method, int status,
                      double seconds);
  void CountJob(const std::string& type, const std::string& outcome);

  struct Gauge {
    std::string name;
    std::string help;
    std::vector<std::pair<std::string, double>> values;  // label set text ("" for none), value
  };
  std::string Render(const std::vector<Gauge>& gauges) const;

  // Latency bucket upper bounds, seconds.
  static const std::vector<double>& Buckets();

 private:
  struct Histogram {
    std::vector<long> counts;  // per bucket, not cumulative
    long total = 0;
    double sum = 0;
  };
  mutable core::Mutex mu_;
  std::map<std::tuple<std::string, std::string, int>, long> requests_ GUARDED_BY(mu_);
  std::map<std::string, Histogram> latency_ GUARDED_BY(mu_);
  std::map<std::pair<std::string, std::string>, long> jobs_ GUARDED_BY(mu_);
};

}  // namespace posedb::api
