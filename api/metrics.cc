#include "api/metrics.h"

#include <sstream>

namespace posedb::api {
namespace {

std::string Escape(const std::string& value) {
  std::string out;
  for (char c : value) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

}  // namespace

const std::vector<double>& Metrics::Buckets() {
  static const std::vector<double> buckets = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                              0.1,    0.25,  0.5,    1,     2.5,  5,     10};
  return buckets;
}

void Metrics::ObserveRequest(const std::string& route, const std::string& method, int status,
                             double seconds) {
  core::MutexLock lock(mu_);
  ++requests_[{route, method, status}];
  Histogram& h = latency_[route];
  if (h.counts.empty()) h.counts.assign(Buckets().size(), 0);
  for (size_t i = 0; i < Buckets().size(); ++i) {
    if (seconds <= Buckets()[i]) {
      ++h.counts[i];
      break;
    }
  }
  ++h.total;
  h.sum += seconds;
}

void Metrics::CountJob(const std::string& type, const std::string& outcome) {
  core::MutexLock lock(mu_);
  ++jobs_[{type, outcome}];
}

std::string Metrics::Render(const std::vector<Gauge>& gauges) const {
  std::ostringstream out;
  core::MutexLock lock(mu_);
  out << "# HELP posedb_http_requests_total HTTP requests answered, by route, method and status.\n"
         "# TYPE posedb_http_requests_total counter\n";
  for (const auto& [key, count] : requests_) {
    const auto& [route, method, status] = key;
    out << "posedb_http_requests_total{route=\"" << Escape(route) << "\",method=\"" << method
        << "\",status=\"" << status << "\"} " << count << "\n";
  }
  out << "# HELP posedb_http_request_duration_seconds Time to answer a request, by route.\n"
         "# TYPE posedb_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) {
    long cumulative = 0;
    for (size_t i = 0; i < Buckets().size(); ++i) {
      cumulative += h.counts[i];
      out << "posedb_http_request_duration_seconds_bucket{route=\"" << Escape(route) << "\",le=\""
          << Buckets()[i] << "\"} " << cumulative << "\n";
    }
    out << "posedb_http_request_duration_seconds_bucket{route=\"" << Escape(route)
        << "\",le=\"+Inf\"} " << h.total << "\n";
    out << "posedb_http_request_duration_seconds_sum{route=\"" << Escape(route) << "\"} " << h.sum
        << "\n";
    out << "posedb_http_request_duration_seconds_count{route=\"" << Escape(route) << "\"} "
        << h.total << "\n";
  }
  out << "# HELP posedb_jobs_total Job transitions, by type and outcome.\n"
         "# TYPE posedb_jobs_total counter\n";
  for (const auto& [key, count] : jobs_) {
    out << "posedb_jobs_total{type=\"" << key.first << "\",outcome=\"" << key.second << "\"} "
        << count << "\n";
  }
  for (const Gauge& gauge : gauges) {
    out << "# HELP " << gauge.name << " " << gauge.help << "\n# TYPE " << gauge.name << " gauge\n";
    for (const auto& [labels, value] : gauge.values) {
      out << gauge.name << (labels.empty() ? "" : "{" + labels + "}") << " " << value << "\n";
    }
  }
  return out.str();
}

}  // namespace posedb::api
