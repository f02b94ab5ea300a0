#include "api/match_json.h"

#include <cmath>

namespace posedb::api {
namespace {

using Json = nlohmann::ordered_json;

// Rounded for the wire: 1e-6 mm and 1e-6 degrees are far below what any camera resolves.
double R6(double x) { return std::round(x * 1e6) / 1e6; }

Json MatrixJson(const Eigen::Matrix4d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 4; ++r) {
    Json row = Json::array();
    for (int c = 0; c < 4; ++c) row.push_back(R6(m(r, c)));
    rows.push_back(row);
  }
  return rows;
}

Json BoxJson(const std::array<int, 4>& b) { return {b[0], b[1], b[2], b[3]}; }

// A polygon for drawing: a hundredth of a pixel is plenty, and keeps 200 points short.
Json PolygonJson(const std::vector<Eigen::Vector2d>& points) {
  Json out = Json::array();
  for (const Eigen::Vector2d& p : points) {
    out.push_back({std::round(p.x() * 100) / 100, std::round(p.y() * 100) / 100});
  }
  return out;
}

}  // namespace

Json MatchResultJson(const std::string& camera_id, const vision::MatchResult& result,
                     const std::vector<std::pair<std::string, double>>& extra_ms, double total_ms,
                     const std::vector<std::vector<Eigen::Vector2d>>& outlines_px) {
  Json parts = Json::array();
  for (size_t i = 0; i < result.parts.size(); ++i) {
    const vision::PartMatch& p = result.parts[i];
    Json alternatives = Json::array();
    for (const vision::PoseAlternative& a : p.alternatives) {
      alternatives.push_back({{"model_id", a.model_id},
                              {"pose_index", a.pose_index},
                              {"x_mm", R6(a.x_mm)},
                              {"y_mm", R6(a.y_mm)},
                              {"theta_deg", R6(a.theta_deg)},
                              {"T_world", MatrixJson(a.T_world)},
                              {"score", R6(a.score)}});
    }
    parts.push_back({{"model_id", p.model_id},
                     {"pose_index", p.pose_index},
                     {"pose_id", p.model_id + "-p" + std::to_string(p.pose_index)},
                     {"x_mm", R6(p.x_mm)},
                     {"y_mm", R6(p.y_mm)},
                     {"theta_deg", R6(p.theta_deg)},
                     {"symmetry_order", p.symmetry_order},
                     {"silhouette_order", p.silhouette_order},
                     {"T_world", MatrixJson(p.T_world)},
                     {"score", R6(p.score)},
                     {"margin", R6(p.margin)},
                     {"ambiguous", p.ambiguous},
                     {"ambiguous_with", p.ambiguous_with},
                     {"alternatives", alternatives},
                     {"bbox_px", BoxJson(p.bbox_px)},
                     {"area_mm2", R6(p.area_mm2)},
                     {"scale", R6(p.scale)},
                     {"centroid_px", {R6(p.centroid_px.x()), R6(p.centroid_px.y())}}});
    if (i < outlines_px.size() && !outlines_px[i].empty()) {
      parts.back()["outline_px"] = PolygonJson(outlines_px[i]);
    }
  }
  Json unmatched = Json::array();
  for (const vision::UnmatchedBlob& u : result.unmatched) {
    unmatched.push_back({{"bbox_px", BoxJson(u.bbox_px)},
                         {"area_mm2", R6(u.area_mm2)},
                         {"reason", u.reason},
                         {"best_score", R6(u.best_score)}});
  }
  Json timing = Json::object();
  for (const auto& [name, ms] : extra_ms) timing[name] = R6(ms);
  timing["segment"] = R6(result.timing.segment_ms);
  timing["measure"] = R6(result.timing.measure_ms);
  timing["classify"] = R6(result.timing.classify_ms);
  timing["match"] = R6(result.timing.total_ms);
  timing["total"] = R6(total_ms);
  return {{"camera_id", camera_id},
          {"frame", {{"width", result.width_px}, {"height", result.height_px}}},
          {"polarity", std::string(vision::PolarityName(result.polarity))},
          {"parts", parts},
          {"unmatched", unmatched},
          {"timing_ms", timing}};
}

Json ModelIndexJson(const vision::ModelIndex& index) {
  Json poses = Json::array();
  for (const vision::PoseTemplate& t : index.poses) {
    Json twins = Json::array();
    Json mirrors = Json::array();
    Json inner = Json::array();
    Json near = Json::array();
    for (const vision::PosePair& p : index.pairs) {
      if (p.a != t.pose_index && p.b != t.pose_index) continue;
      const int other = p.a == t.pose_index ? p.b : p.a;
      if (p.difference_mm == 0) {
        twins.push_back(other);
        if (p.inner_distinguishable) inner.push_back(other);
      } else {
        near.push_back({{"pose_index", other}, {"difference_mm", R6(p.difference_mm)}});
      }
      if (p.mirror_difference_mm == 0 && p.difference_mm > 0) mirrors.push_back(other);
    }
    poses.push_back({{"pose_index", t.pose_index},
                     {"area_mm2", R6(t.area_mm2)},
                     {"perimeter_mm", R6(t.perimeter_mm)},
                     {"centroid_mm", {R6(t.centroid_R.x()), R6(t.centroid_R.y())}},
                     {"silhouette_order", t.silhouette_order},
                     {"symmetry_order", t.symmetry_order},
                     {"top_height_mm", R6(t.top_height_mm)},
                     {"inner_edge_points", t.inner_edges_R.size()},
                     {"indistinguishable", twins},
                     {"inner_distinguishable", inner},
                     {"mirror_images", mirrors},
                     {"similar", near}});
  }
  return {{"model_id", index.model_id},
          {"format_version", vision::kIndexFormatVersion},
          {"poses", poses}};
}

}  // namespace posedb::api
