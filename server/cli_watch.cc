#include "server/cli_watch.h"

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "core/result.h"
#include "core/status.h"
#include "core/stopwatch.h"
#include "server/cli_common.h"
#include "vision/frame_source.h"

namespace posedb::server {
namespace {

using Json = nlohmann::ordered_json;
using SteadyClock = std::chrono::steady_clock;

constexpr char kHelp[] =
    "usage: posedb watch --server URL --camera ID --source DEVICE|FILE|DIR|URL\n"
    "                    [--models ID[,ID...]] [--format gray|png|jpeg] [--fps N]\n"
    "                    [--max-frames N] [--api-key KEY] [--stats-every-s S]\n"
    "\n"
    "Reads camera frames and sends each to POST /v1/match on the server, on one keep-alive\n"
    "connection. The source is a V4L2 device (/dev/video0, or an index: 0), a video file, an\n"
    "RTSP or HTTP stream URL, or a folder of .png, .jpg, .pgm and .bmp images (in name order).\n"
    "Every frame gives one JSON line on stdout: frame, file (folders), source_ms, width,\n"
    "height, parts (model_id, pose_index, pose_id, x_mm, y_mm, theta_deg, T_world, score,\n"
    "ambiguous, ambiguous_with, alternatives), unmatched, timing_ms (the server's), encode_ms\n"
    "and latency_ms (the round trip); a frame the server refuses (413, 422, 429, 5xx) gives a\n"
    "line with \"error\" instead. frames/s and latency p50/p95 go to stderr. A live source is\n"
    "read continuously and the newest frame sent: a slow server gets fresh frames, not old\n"
    "ones. The API key may also come in POSEDB_API_KEY.\n"
    "\n"
    "Exit status: 0 at the end of the source, after --max-frames or on SIGINT/SIGTERM; 1 when\n"
    "the source cannot be read, the server stays unreachable for --retry-s, answers 400, 401,\n"
    "403 or 404, or --max-errors frames in a row fail; 2 for bad options.\n"
    "\n"
    "options:\n";

std::vector<OptionSpec> Specs() {
  return {
      {"server", true, "the posedb server, e.g. http://cell-server:8080 (required)"},
      {"camera", true, "camera id registered on the server (required)"},
      {"source", true, "/dev/videoN, a device index, a video file, a folder, a stream URL"},
      {"models", true, "match only these models (comma-separated ids; default: all)"},
      {"format", true, "how frames are sent: gray (raw, default), png, jpeg (quality 90)"},
      {"fps", true, "send at most N frames per second (default 0: as fast as they come)"},
      {"max-frames", true, "stop after N frames (default 0: no limit)"},
      {"api-key", true, "API key (default: $POSEDB_API_KEY)"},
      {"ca-cert", true, "https: PEM CA certificates to trust (default: the system's)"},
      {"client-cert", true, "https: PEM client certificate, for a server with --tls-client-ca"},
      {"client-key", true, "https: PEM private key of --client-cert"},
      {"stats-every-s", true, "frames/s and latency on stderr every S seconds (5; 0: never)"},
      {"max-errors", true, "give up after N failed frames in a row (default 10)"},
      {"retry-s", true, "keep retrying an unreachable server for S seconds (default 30)"},
      {"timeout-s", true, "wait at most S seconds for an answer (default 10)"},
      {"help", false, "show this help"},
  };
}

// Set by SIGINT and SIGTERM; the loop stops at its next check (a request in flight finishes).
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};

extern "C" void OnStopSignal(int signal_number) {
  g_signal.store(signal_number);
  g_stop.store(true);
}

void InstallSignalHandlers() {
  struct sigaction action {};
  action.sa_handler = OnStopSignal;
  sigemptyset(&action.sa_mask);
  // No SA_RESTART, so a blocking read returns; a second signal kills as usual.
  action.sa_flags = SA_RESETHAND;
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
}

// Sleeps up to `seconds`; false when a stop signal came meanwhile.
bool SleepUnlessStopped(double seconds) {
  const auto until = SteadyClock::now() + std::chrono::duration_cast<SteadyClock::duration>(
                                              std::chrono::duration<double>(seconds));
  while (!g_stop.load()) {
    const auto now = SteadyClock::now();
    if (now >= until) return true;
    std::this_thread::sleep_for(
        std::min<SteadyClock::duration>(until - now, std::chrono::milliseconds(20)));
  }
  return false;
}

double R3(double x) { return std::round(x * 1e3) / 1e3; }

// Latencies in log-spaced bins 1 % wide from 0.01 ms to 100 s: percentiles to 1 % in constant
// memory however long the client runs.
class LatencyHistogram {
 public:
  void Add(double ms) {
    const double clamped = std::clamp(ms, kMinMs, kMaxMs);
    const auto bin = static_cast<size_t>(std::log(clamped / kMinMs) / std::log(kGrowth));
    ++bins_[std::min(bin, bins_.size() - 1)];
    ++count_;
  }
  // The q-quantile (0 <= q <= 1), the geometric centre of its bin; 0 when empty.
  double Quantile(double q) const {
    if (count_ == 0) return 0;
    const auto rank = static_cast<std::int64_t>(std::ceil(q * static_cast<double>(count_)));
    std::int64_t seen = 0;
    for (size_t i = 0; i < bins_.size(); ++i) {
      seen += bins_[i];
      if (seen >= std::max<std::int64_t>(rank, 1)) {
        return kMinMs * std::pow(kGrowth, static_cast<double>(i) + 0.5);
      }
    }
    return kMaxMs;
  }
  std::int64_t count() const { return count_; }
  void Clear() { *this = LatencyHistogram(); }

 private:
  static constexpr double kMinMs = 0.01;
  static constexpr double kMaxMs = 1e5;
  static constexpr double kGrowth = 1.01;
  std::vector<std::int64_t> bins_ = std::vector<std::int64_t>(1621, 0);
  std::int64_t count_ = 0;
};

// What the loop has done, for the periodic stats line and the summary.
struct Counters {
  std::int64_t frames = 0;   // lines printed
  std::int64_t matched = 0;  // frames answered 200
  std::int64_t failed = 0;   // error lines
  LatencyHistogram latency;
};

std::string RateText(const Counters& counters, double seconds) {
  char text[200];
  std::snprintf(text, sizeof text, "%.1f frames/s, latency p50 %.1f ms p95 %.1f ms",
                seconds > 0 ? static_cast<double>(counters.frames) / seconds : 0.0,
                counters.latency.Quantile(0.5), counters.latency.Quantile(0.95));
  return text;
}

// The server's origin (scheme, host, port) and the path it is mounted under ("" or "/x").
struct ServerUrl {
  std::string origin;
  std::string base_path;
};

core::Result<ServerUrl> ParseServerUrl(std::string url) {
  if (url.find("://") == std::string::npos) url = "http://" + url;
  const size_t scheme_end = url.find("://");
  const std::string scheme = url.substr(0, scheme_end);
  if (scheme != "http" && scheme != "https") {
    return core::InvalidArgumentError("server", "--server must be an http:// or https:// URL");
  }
  const size_t path_start = url.find('/', scheme_end + 3);
  ServerUrl out;
  out.origin = url.substr(0, path_start);
  if (path_start != std::string::npos) out.base_path = url.substr(path_start);
  while (!out.base_path.empty() && out.base_path.back() == '/') out.base_path.pop_back();
  if (out.origin.size() <= scheme_end + 3) {
    return core::InvalidArgumentError("server", "--server needs a host: " + url);
  }
  return out;
}

// Percent-encodes a query parameter value (RFC 3986 unreserved characters stay).
std::string QueryValue(std::string_view text) {
  std::string out;
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u) != 0 || c == '-' || c == '_' || c == '.' || c == '~' || c == ',') {
      out += c;
    } else {
      char hex[4];
      std::snprintf(hex, sizeof hex, "%%%02X", u);
      out += hex;
    }
  }
  return out;
}

// The connection failures worth retrying, in words; std::nullopt for other errors.
std::optional<std::string> TransportError(httplib::Error error) {
  switch (error) {
    case httplib::Error::Connection:
      return "cannot connect (connection refused or host unreachable)";
    case httplib::Error::ConnectionTimeout:
      return "the connection timed out";
    case httplib::Error::Read:
      return "the connection closed before the answer came (or it took longer than --timeout-s)";
    case httplib::Error::Write:
      return "the connection closed while the frame was sent";
    case httplib::Error::SSLConnection:
      return "the TLS handshake failed";
    default:
      return std::nullopt;
  }
}

// An answer other than 200: the status and what its problem+json body says.
struct Refusal {
  int status = 0;
  std::string reason;  // the problem type's last part ("undecodable_frame", "camera", ...)
  std::string detail;
  double retry_after_s = 0;
};

Refusal RefusalOf(const httplib::Response& res) {
  Refusal refusal;
  refusal.status = res.status;
  try {
    const Json problem = Json::parse(res.body);
    const std::string type = problem.value("type", "");
    refusal.reason = type.substr(type.rfind(':') == std::string::npos ? 0 : type.rfind(':') + 1);
    refusal.detail = problem.value("detail", "");
  } catch (const Json::exception&) {
    refusal.detail = res.body.substr(0, 200);
  }
  if (refusal.detail.empty()) refusal.detail = res.reason;
  if (res.has_header("Retry-After")) {
    refusal.retry_after_s = std::atof(res.get_header_value("Retry-After").c_str());
  }
  return refusal;
}

// Answers no later frame can change: bad parameters, a key without the right, an unknown
// camera or model. The client stops at the first.
bool IsFatal(int status) {
  return status == 400 || status == 401 || status == 403 || status == 404 || status == 405 ||
         status == 415;
}

core::Status FatalRefusal(const std::string& server, const Refusal& refusal) {
  return core::FailedPreconditionError(
      "refused", "watch: " + server + " answered " + std::to_string(refusal.status) +
                     (refusal.reason.empty() ? "" : " " + refusal.reason) + ": " + refusal.detail);
}

// The line for a matched frame: the fields a robot controller acts on.
Json MatchLine(const vision::SourceFrame& frame, const Json& answer, double encode_ms,
               double latency_ms) {
  Json line = Json::object();
  line["frame"] = frame.index;
  if (!frame.file.empty()) line["file"] = frame.file;
  line["source_ms"] = R3(frame.source_ms);
  line["width"] = frame.image.width;
  line["height"] = frame.image.height;
  Json parts = Json::array();
  for (const Json& p : answer.value("parts", Json::array())) {
    Json part = Json::object();
    for (const char* key : {"model_id", "pose_index", "pose_id", "x_mm", "y_mm", "theta_deg",
                            "T_world", "score", "ambiguous", "ambiguous_with", "alternatives"}) {
      if (p.contains(key)) part[key] = p[key];
    }
    parts.push_back(std::move(part));
  }
  line["parts"] = std::move(parts);
  line["unmatched"] = answer.value("unmatched", Json::array()).size();
  line["timing_ms"] = answer.value("timing_ms", Json::object());
  line["encode_ms"] = R3(encode_ms);
  line["latency_ms"] = R3(latency_ms);
  return line;
}

// The line for a frame that failed: `status` 0 when the server never saw it.
Json ErrorLine(std::int64_t index, const std::string& file, std::optional<double> source_ms,
               int status, const std::string& reason, const std::string& detail,
               std::optional<double> latency_ms) {
  Json line = Json::object();
  line["frame"] = index;
  if (!file.empty()) line["file"] = file;
  if (source_ms) line["source_ms"] = R3(*source_ms);
  Json error = Json::object();
  if (status != 0) error["status"] = status;
  error["reason"] = reason;
  error["detail"] = detail;
  line["error"] = std::move(error);
  if (latency_ms) line["latency_ms"] = R3(*latency_ms);
  return line;
}

struct WatchOptions {
  std::string server;
  std::string camera;
  std::string source;
  std::string models;
  // Raw gray by default: no encoding at either end, lossless; 1.2 MB for 1280 x 960, which a
  // gigabit link carries in 10 ms. PNG (half that) and JPEG (a tenth, lossy) are for slower
  // links; both cost more to encode and decode than they save there (README.md).
  vision::FrameEncoding encoding = vision::FrameEncoding::kRawGray;
  double fps = 0;
  int max_frames = 0;
  std::string api_key;
  std::string ca_cert;      // empty: OpenSSL's default trust store
  std::string client_cert;  // with client_key: presented to a server that asks
  std::string client_key;
  double stats_every_s = 5;
  int max_errors = 10;
  double retry_s = 30;
  double timeout_s = 10;
};

core::Result<WatchOptions> WatchOptionsFrom(const ParsedArgs& args) {
  WatchOptions o;
  o.server = args.Get("server").value_or("");
  o.camera = args.Get("camera").value_or("");
  o.source = args.Get("source").value_or("");
  if (o.server.empty()) return core::InvalidArgumentError("usage", "--server URL is required");
  if (o.camera.empty()) return core::InvalidArgumentError("usage", "--camera ID is required");
  if (o.source.empty()) {
    return core::InvalidArgumentError("usage", "--source DEVICE|FILE|DIR|URL is required");
  }
  if (!args.positional().empty()) {
    return core::InvalidArgumentError(
        "usage", "watch takes no positional arguments ('" + args.positional()[0] + "')");
  }
  o.models = args.Get("models").value_or("");
  if (const auto format = args.Get("format")) {
    const auto encoding = vision::FrameEncodingFromName(*format);
    if (!encoding) {
      return core::InvalidArgumentError(
          "format", "--format must be png, jpeg or gray, not '" + *format + "'");
    }
    o.encoding = *encoding;
  }
  POSEDB_ASSIGN_OR_RETURN(o.fps, args.GetDouble("fps", o.fps));
  POSEDB_ASSIGN_OR_RETURN(o.max_frames, args.GetInt("max-frames", o.max_frames));
  POSEDB_ASSIGN_OR_RETURN(o.stats_every_s, args.GetDouble("stats-every-s", o.stats_every_s));
  POSEDB_ASSIGN_OR_RETURN(o.max_errors, args.GetInt("max-errors", o.max_errors));
  POSEDB_ASSIGN_OR_RETURN(o.retry_s, args.GetDouble("retry-s", o.retry_s));
  POSEDB_ASSIGN_OR_RETURN(o.timeout_s, args.GetDouble("timeout-s", o.timeout_s));
  if (o.fps < 0) return core::InvalidArgumentError("fps", "--fps must be 0 or more");
  if (o.max_frames < 0) {
    return core::InvalidArgumentError("max-frames", "--max-frames must be 0 or more");
  }
  if (o.stats_every_s < 0) {
    return core::InvalidArgumentError("stats-every-s", "--stats-every-s must be 0 or more");
  }
  if (o.max_errors < 1)
    return core::InvalidArgumentError("max-errors", "--max-errors must be 1 or more");
  if (o.retry_s < 0) return core::InvalidArgumentError("retry-s", "--retry-s must be 0 or more");
  if (!(o.timeout_s > 0)) {
    return core::InvalidArgumentError("timeout-s", "--timeout-s must be positive");
  }
  o.ca_cert = args.Get("ca-cert").value_or("");
  o.client_cert = args.Get("client-cert").value_or("");
  o.client_key = args.Get("client-key").value_or("");
  if (o.client_cert.empty() != o.client_key.empty()) {
    return core::InvalidArgumentError("usage", "--client-cert and --client-key go together");
  }
  if (const auto key = args.Get("api-key")) {
    o.api_key = *key;
  } else if (const char* env = std::getenv("POSEDB_API_KEY")) {
    o.api_key = env;
  }
  return o;
}

// The client side of one server: requests on one keep-alive connection, retried with
// back-off (0.1 s doubling to 2 s) while the server cannot be reached, for up to retry_s.
class MatchClient {
 public:
  MatchClient(const WatchOptions& options, ServerUrl url)
      : options_(options),
        url_(std::move(url)),
        http_(url_.origin, options.client_cert, options.client_key) {
    // https:// verifies the server's certificate and name, against --ca-cert when given.
    if (!options.ca_cert.empty()) http_.set_ca_cert_path(options.ca_cert);
    http_.set_keep_alive(true);
    // Without it the body's last segment waits for a delayed ACK: 40 ms on every PNG or JPEG
    // frame (measured), whose sizes seldom fill the last segment.
    http_.set_tcp_nodelay(true);
    const auto timeout = std::chrono::duration_cast<std::chrono::microseconds>(
        std::chrono::duration<double>(options.timeout_s));
    http_.set_connection_timeout(std::chrono::seconds(2));
    http_.set_read_timeout(timeout);
    http_.set_write_timeout(timeout);
    if (!options.api_key.empty()) {
      http_.set_default_headers({{"Authorization", "Bearer " + options.api_key}});
    }
  }

  bool valid() const { return http_.is_valid(); }
  const std::string& server() const { return options_.server; }
  std::string Path(const std::string& path) const { return url_.base_path + path; }

  // Waits before the next try after a transport failure; kUnavailable once retry_s has passed
  // since the first failure in a row, kCancelled on a stop signal.
  core::Status BackOff(const std::string& what) {
    const auto now = SteadyClock::now();
    if (!failing_since_) {
      failing_since_ = now;
      delay_s_ = 0.1;
    }
    const double failing_s = std::chrono::duration<double>(now - *failing_since_).count();
    if (failing_s >= options_.retry_s) {
      char tried[64];
      std::snprintf(tried, sizeof tried, " (retried for %.1f s)", failing_s);
      return core::UnavailableError("unreachable",
                                    "watch: " + options_.server + ": " + what + tried);
    }
    const double delay_s = std::min(delay_s_, options_.retry_s - failing_s);
    delay_s_ = std::min(2 * delay_s_, 2.0);
    if (!SleepUnlessStopped(delay_s)) return core::CancelledError("stopped", "stopped");
    return core::OkStatus();
  }
  void Reached() { failing_since_.reset(); }

  httplib::Result Get(const std::string& path) { return http_.Get(Path(path)); }
  httplib::Result Post(const std::string& path, const std::string& body,
                       const std::string& content_type) {
    return http_.Post(Path(path), body, content_type);
  }

 private:
  const WatchOptions& options_;
  ServerUrl url_;
  httplib::Client http_;
  std::optional<SteadyClock::time_point> failing_since_;
  double delay_s_ = 0.1;
};

// Checks the server is there, takes the key and knows the camera, before the first frame.
core::Status CheckCamera(MatchClient& client, const std::string& camera) {
  for (;;) {
    auto res = client.Get("/v1/cameras/" + QueryValue(camera));
    if (res && res->status == 200) {
      client.Reached();
      return core::OkStatus();
    }
    if (res && res->status < 500) return FatalRefusal(client.server(), RefusalOf(*res));
    const std::string what =
        res ? "answered " + std::to_string(res->status)
            : TransportError(res.error()).value_or(httplib::to_string(res.error()));
    POSEDB_RETURN_IF_ERROR(client.BackOff(what));
  }
}

// Writes one line to stdout and flushes it (the reader is a controller waiting for it).
core::Status PrintLine(const Json& line) {
  const std::string text = line.dump() + "\n";
  if (std::fwrite(text.data(), 1, text.size(), stdout) != text.size() || std::fflush(stdout) != 0) {
    return core::UnavailableError("stdout", "watch: cannot write to stdout (closed?)");
  }
  return core::OkStatus();
}

// Why the loop ended without an error.
enum class StopReason { kEndOfSource, kMaxFrames, kSignal };

class Watcher {
 public:
  Watcher(const WatchOptions& options, MatchClient& client, vision::FrameSource& source)
      : options_(options), client_(client), source_(source) {
    // The lines carry no outline, so the server is not asked to draw one.
    match_path_ = "/v1/match?outline=0&camera=" + QueryValue(options.camera);
    if (!options.models.empty()) match_path_ += "&model=" + QueryValue(options.models);
    live_ = source.kind() == vision::SourceKind::kDevice ||
            source.kind() == vision::SourceKind::kStream;
  }

  core::Result<StopReason> Run() {
    std::int64_t next_index = 0;
    auto next_due = SteadyClock::now();
    for (;;) {
      if (g_stop.load()) return StopReason::kSignal;
      if (options_.max_frames > 0 && total_.frames >= options_.max_frames) {
        return StopReason::kMaxFrames;
      }
      if (options_.fps > 0) {
        const auto now = SteadyClock::now();
        if (next_due > now &&
            !SleepUnlessStopped(std::chrono::duration<double>(next_due - now).count())) {
          return StopReason::kSignal;
        }
        next_due = std::max(next_due, now) + std::chrono::duration_cast<SteadyClock::duration>(
                                                 std::chrono::duration<double>(1.0 / options_.fps));
      }
      auto frame = source_.Next();
      if (!frame.ok()) {
        const core::Status& status = frame.status();
        if (status.code() == core::StatusCode::kCancelled) return StopReason::kSignal;
        if (status.code() != core::StatusCode::kDataLoss) return status.WithContext("watch");
        // A folder file that does not decode: its line, then the next file.
        POSEDB_RETURN_IF_ERROR(
            FrameFailed(ErrorLine(next_index++, "", std::nullopt, 0, status.reason(),
                                  status.message(), std::nullopt),
                        status.message()));
        continue;
      }
      if (!frame->has_value()) return StopReason::kEndOfSource;
      next_index = (*frame)->index + 1;
      POSEDB_RETURN_IF_ERROR(Send(**frame));
    }
  }

  // The last line on stderr.
  std::string Summary(StopReason reason) const {
    const double seconds = started_.ElapsedMs() / 1000;
    const char* why = reason == StopReason::kEndOfSource ? "end of the source"
                      : reason == StopReason::kMaxFrames ? "--max-frames reached"
                      : g_signal.load() == SIGTERM       ? "SIGTERM"
                                                         : "SIGINT";
    char text[400];
    std::snprintf(text, sizeof text,
                  "posedb watch: %s: %lld frames (%lld matched, %lld failed, %lld dropped) in "
                  "%.1f s: %s",
                  why, static_cast<long long>(total_.frames),
                  static_cast<long long>(total_.matched), static_cast<long long>(total_.failed),
                  static_cast<long long>(source_.dropped()), seconds,
                  RateText(total_, seconds).c_str());
    return text;
  }

 private:
  // Encodes and sends one frame until it is answered (or the server stays away), prints its
  // line.
  core::Status Send(const vision::SourceFrame& frame) {
    core::Stopwatch encode_watch;
    POSEDB_ASSIGN_OR_RETURN(const std::string body,
                            vision::EncodedFrame(frame.image, options_.encoding));
    const double encode_ms = encode_watch.ElapsedMs();
    std::string path = match_path_;
    const char* content_type = "image/png";
    if (options_.encoding == vision::FrameEncoding::kRawGray) {
      path += "&width=" + std::to_string(frame.image.width) +
              "&height=" + std::to_string(frame.image.height);
      content_type = "application/octet-stream";
    } else if (options_.encoding == vision::FrameEncoding::kJpeg) {
      content_type = "image/jpeg";
    }
    for (;;) {
      core::Stopwatch round_trip;
      auto res = client_.Post(path, body, content_type);
      const double latency_ms = round_trip.ElapsedMs();
      if (!res) {
        const std::string what =
            TransportError(res.error()).value_or(httplib::to_string(res.error()));
        const core::Status waited = client_.BackOff(what);
        if (waited.code() == core::StatusCode::kCancelled) return core::OkStatus();
        POSEDB_RETURN_IF_ERROR(waited);
        // A live frame is stale by now: the loop sends the newest one instead.
        if (live_) return core::OkStatus();
        continue;
      }
      client_.Reached();
      if (res->status == 200) return Matched(frame, res->body, encode_ms, latency_ms);
      const Refusal refusal = RefusalOf(*res);
      if (IsFatal(refusal.status)) return FatalRefusal(client_.server(), refusal);
      POSEDB_RETURN_IF_ERROR(FrameFailed(
          ErrorLine(frame.index, frame.file, frame.source_ms, refusal.status, refusal.reason,
                    refusal.detail, latency_ms),
          std::to_string(refusal.status) + " " + refusal.reason + ": " + refusal.detail));
      // 503 (every match slot busy) and 429 (over the key's rate) say when to come back.
      if (refusal.retry_after_s > 0) SleepUnlessStopped(std::min(refusal.retry_after_s, 2.0));
      return core::OkStatus();
    }
  }

  core::Status Matched(const vision::SourceFrame& frame, const std::string& body, double encode_ms,
                       double latency_ms) {
    Json answer;
    try {
      answer = Json::parse(body);
    } catch (const Json::exception& e) {
      return FrameFailed(ErrorLine(frame.index, frame.file, frame.source_ms, 200, "bad_answer",
                                   e.what(), latency_ms),
                         std::string("an answer that is not JSON: ") + e.what());
    }
    POSEDB_RETURN_IF_ERROR(PrintLine(MatchLine(frame, answer, encode_ms, latency_ms)));
    errors_in_a_row_ = 0;
    ++total_.matched;
    Count(latency_ms);
    return core::OkStatus();
  }

  core::Status FrameFailed(const Json& line, const std::string& what) {
    POSEDB_RETURN_IF_ERROR(PrintLine(line));
    ++total_.failed;
    Count(std::nullopt);
    if (++errors_in_a_row_ >= options_.max_errors) {
      return core::UnavailableError("too_many_errors",
                                    "watch: " + std::to_string(errors_in_a_row_) +
                                        " frames in a row failed; the last: " + what);
    }
    return core::OkStatus();
  }

  // Counts a printed line; prints the stats line when one is due.
  void Count(std::optional<double> latency_ms) {
    ++total_.frames;
    ++window_.frames;
    if (latency_ms) {
      total_.latency.Add(*latency_ms);
      window_.latency.Add(*latency_ms);
    }
    if (options_.stats_every_s <= 0) return;
    const double window_s = window_watch_.ElapsedMs() / 1000;
    if (window_s < options_.stats_every_s) return;
    std::fprintf(stderr, "posedb watch: %s (%lld frames, %lld failed, %lld dropped in all)\n",
                 RateText(window_, window_s).c_str(), static_cast<long long>(total_.frames),
                 static_cast<long long>(total_.failed), static_cast<long long>(source_.dropped()));
    window_ = Counters();
    window_watch_.Lap();
  }

  const WatchOptions& options_;
  MatchClient& client_;
  vision::FrameSource& source_;
  std::string match_path_;
  bool live_ = false;
  int errors_in_a_row_ = 0;
  Counters total_;
  Counters window_;
  core::Stopwatch started_;
  core::Stopwatch window_watch_;
};

}  // namespace

int RunWatchCommand(const std::vector<std::string>& raw_args) {
  const CommandArgs parsed = ParseCommandArgs(raw_args, Specs(), kHelp);
  if (!parsed.args) return parsed.exit_code;
  const auto options = WatchOptionsFrom(*parsed.args);
  if (!options.ok()) return UsageError(options.status().message());
  const auto url = ParseServerUrl(options->server);
  if (!url.ok()) return UsageError(url.status().message());
  MatchClient client(*options, *url);
  if (!client.valid())
    return UsageError("--server: not a URL posedb can reach: " + options->server);
  InstallSignalHandlers();

  // The source first: a camera that is not there is the likelier mistake.
  vision::FrameSourceOptions source_options;
  source_options.device_fps = options->fps;
  source_options.stop = &g_stop;
  auto source = vision::OpenFrameSource(options->source, source_options);
  if (!source.ok()) return Failure(source.status().WithContext("watch"));

  if (const core::Status camera = CheckCamera(client, options->camera); !camera.ok()) {
    if (camera.code() == core::StatusCode::kCancelled) return 0;
    return Failure(camera);
  }
  Watcher watcher(*options, client, **source);
  const auto stopped = watcher.Run();
  if (!stopped.ok()) return Failure(stopped.status());
  std::fprintf(stderr, "%s\n", watcher.Summary(*stopped).c_str());
  return 0;
}

}  // namespace posedb::server
