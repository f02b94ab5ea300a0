#include <charconv>
#include <cmath>
#include <cstddef>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>
#include "api/httplib_include.h"

#include "api/http_util.h"
#include "api/match_json.h"
#include "api/routes.h"
#include "api/shed_queue.h"
#include "core/stopwatch.h"
#include "matching/match_service.h"
#include "vision/frame_io.h"
#include "vision/outline.h"

// POST /v1/match: a camera frame in, the parts on the table out (docs/DESIGN.md section 5), and
// each model's pose index for inspection.
namespace posedb::api {
namespace {

using matching::MatchService;

using httplib::Request;
using httplib::Response;
using Json = nlohmann::ordered_json;

// Every value of a repeatable query parameter, also split at commas.
std::vector<std::string> Values(const Request& req, const std::string& name) {
  std::vector<std::string> out;
  const size_t n = req.get_param_value_count(name);
  for (size_t i = 0; i < n; ++i) {
    const std::string value = req.get_param_value(name, i);
    size_t start = 0;
    while (start <= value.size()) {
      const size_t comma = value.find(',', start);
      const std::string part =
          value.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      if (!part.empty()) out.push_back(part);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
  }
  return out;
}

// The body's Content-Length when it has one within `limit`, else 0: httplib hands the body over
// in 4 KB pieces, and growing the string by doubling copies a 1280 x 960 frame about twice
// over and faults in twice its pages.
std::size_t DeclaredLength(const Request& req, std::size_t limit) {
  const std::string value = req.get_header_value("Content-Length");
  std::size_t length = 0;
  const auto [end, error] = std::from_chars(value.data(), value.data() + value.size(), length);
  if (error != std::errc() || end != value.data() + value.size() || length > limit) return 0;
  return length;
}

// Query parameter `name`: 1/true (or absent: `fallback`) or 0/false.
core::Result<bool> FlagParam(const Request& req, const std::string& name, bool fallback) {
  const auto text = Param(req, name);
  if (!text) return fallback;
  if (*text == "1" || *text == "true") return true;
  if (*text == "0" || *text == "false") return false;
  return core::InvalidArgumentError(name, "query parameter '" + name + "' must be 1 or 0");
}

// Each part's outline through the camera (vision/outline.h), from the templates of the snapshot
// it was matched with; a part whose model left the snapshot since gets none.
core::Result<std::vector<std::vector<Eigen::Vector2d>>> OutlinesOf(
    const vision::MatchResult& result, const vision::IndexSnapshot& index,
    const vision::CameraModel& camera) {
  std::vector<std::vector<Eigen::Vector2d>> outlines(result.parts.size());
  for (size_t i = 0; i < result.parts.size(); ++i) {
    const vision::PartMatch& part = result.parts[i];
    const auto model = index.models.find(part.model_id);
    if (model == index.models.end()) continue;
    const vision::PoseTemplate* t = model->second->Pose(part.pose_index);
    if (t == nullptr) continue;
    const vision::TablePose pose{{part.x_mm, part.y_mm}, part.theta_deg * M_PI / 180};
    vision::OutlineOptions options;
    options.lattices = model->second->lattices.get();
    POSEDB_ASSIGN_OR_RETURN(outlines[i], vision::ProjectedOutlinePx(*t, pose, camera, options));
  }
  return outlines;
}

core::Status HandleMatch(MatchService& match, const Request& req, Response& res,
                         const httplib::ContentReader& reader) {
  core::Stopwatch total;
  // Read the body first (with its limit), so an answer never leaves bytes unread. Past the
  // limit the rest is read and dropped, up to kMaxDiscardBytes more: a client still sending
  // when the server answers and closes would get a reset in place of its 413.
  constexpr std::size_t kMaxDiscardBytes = std::size_t{16} << 20;
  std::string body;
  bool too_large = false;
  std::size_t dropped = 0;
  const std::size_t limit = match.options().max_frame_bytes;
  body.reserve(DeclaredLength(req, limit));
  reader([&](const char* data, size_t size) {
    if (!too_large && body.size() + size > limit) {
      too_large = true;
      body.clear();
      body.shrink_to_fit();
    }
    if (too_large) {
      dropped += size;
      return dropped <= kMaxDiscardBytes;
    }
    body.append(data, size);
    return true;
  });
  const double read_ms = total.ElapsedMs();
  if (too_large) {
    res.set_header("Connection", "close");
    return core::ResourceExhaustedError(
        "frame_too_large", "the frame is larger than " + std::to_string(limit >> 20) + " MiB");
  }
  const auto camera_id = Param(req, "camera");
  if (!camera_id || camera_id->empty()) {
    return core::InvalidArgumentError("camera", "query parameter 'camera' (a camera id) is needed");
  }
  vision::MatchOptions options;
  options.model_ids = Values(req, "model");
  POSEDB_ASSIGN_OR_RETURN(options.max_parts, IntParam(req, "max_parts", 16, 1, 256));
  if (const auto polarity = Param(req, "polarity")) {
    const auto parsed = vision::PolarityFromName(*polarity);
    if (!parsed) {
      return core::InvalidArgumentError(
          "polarity", "query parameter 'polarity' must be auto, dark_on_light or light_on_dark");
    }
    options.polarity = *parsed;
  }
  POSEDB_ASSIGN_OR_RETURN(const int width, IntParam(req, "width", 0, 1, vision::kMaxFrameSide));
  POSEDB_ASSIGN_OR_RETURN(const int height, IntParam(req, "height", 0, 1, vision::kMaxFrameSide));
  if ((width == 0) != (height == 0)) {
    return core::InvalidArgumentError("width", "a raw frame needs both 'width' and 'height'");
  }
  POSEDB_ASSIGN_OR_RETURN(const bool outline, FlagParam(req, "outline", true));
  // Unknown cameras and models are answered before a slot is taken.
  POSEDB_RETURN_IF_ERROR(match.Camera(*camera_id).status());
  for (const std::string& id : options.model_ids) {
    POSEDB_RETURN_IF_ERROR(match.ModelIndex(id).status());
  }

  double wait_ms = 0;
  auto slot = match.TryAcquire(&wait_ms);
  if (!slot) {
    res.set_header("Retry-After", "1");
    return core::UnavailableError("match_saturated", "every match slot is busy (" +
                                                         std::to_string(match.options().slots) +
                                                         " slots); retry in a moment");
  }
  core::Stopwatch decode;
  core::GrayImage decoded;
  vision::GrayView frame;
  if (width > 0) {
    POSEDB_ASSIGN_OR_RETURN(frame, vision::RawFrame(body, width, height));
  } else {
    POSEDB_ASSIGN_OR_RETURN(decoded, vision::DecodeFrame(body));
    frame = vision::GrayView(decoded);
  }
  const double decode_ms = decode.ElapsedMs();
  POSEDB_ASSIGN_OR_RETURN(const vision::MatchResult result,
                          match.Match(*camera_id, frame, options));
  std::vector<std::pair<std::string, double>> extra_ms = {
      {"read", read_ms}, {"wait", wait_ms}, {"decode", decode_ms}};
  std::vector<std::vector<Eigen::Vector2d>> outlines;
  if (outline && !result.parts.empty()) {
    core::Stopwatch lap;
    POSEDB_ASSIGN_OR_RETURN(const auto camera, match.Camera(*camera_id));
    POSEDB_ASSIGN_OR_RETURN(outlines, OutlinesOf(result, *match.Snapshot(), camera->camera));
    extra_ms.emplace_back("outline", lap.ElapsedMs());
  }
  ReplyJson(res, 200, MatchResultJson(*camera_id, result, extra_ms, total.ElapsedMs(), outlines));
  return core::OkStatus();
}

}  // namespace

void InstallMatchRoutes(httplib::Server& http, RouteContext& ctx,
                        std::shared_ptr<MatchService> match) {
  (void)ctx;
  http.Post("/v1/match",
            [match](const Request& req, Response& res, const httplib::ContentReader& reader) {
              if (ShedThisConnection()) {
                DrainBody(reader);
                return ReplyOverloaded(res);
              }
              CurrentRequest().route = "/v1/match";
              const core::Status status = HandleMatch(*match, req, res, reader);
              if (!status.ok()) ReplyStatus(res, status);
            });
  http.Get(R"(/v1/models/([A-Za-z0-9_]+)/match-index)",
           Wrap("/v1/models/{id}/match-index", [match](const Request& req, Response& res) {
             POSEDB_ASSIGN_OR_RETURN(const auto index, match->ModelIndex(req.matches[1]));
             ReplyJson(res, 200, ModelIndexJson(*index));
             return core::OkStatus();
           }));
  match->StartSync();
}

}  // namespace posedb::api
