#include "geometry/capture_regions.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

namespace posedb::geometry {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr int kUnknown = -2;
constexpr int kInProgress = -3;
constexpr int kLost = -1;

// How the flow behaves on the arc between a vertex region R_v and its neighbour R_w
// (docs/ALGORITHMS.md section 3, "Edge arcs").
enum class ArcKind {
  kValley,   // 0 < t < 1: points slide along the arc away from the saddle
  kOutflow,  // t >= 1: points leave R_v and move on in R_w
  kInflow,   // t <= 0: points come from R_w into R_v
};

// A piece of a region's boundary on which every point ends at the same sink.
struct Interval {
  Vector3d from, to;
  int outcome;
};

// Where each point of a region's outflow boundary ends, by azimuth around a_v: piece j covers
// [phi[j], phi[j + 1]) and the first and last extend to -inf and +inf, so there are no gaps.
struct Profile {
  Vector3d e1 = Vector3d::UnitX();
  Vector3d e2 = Vector3d::UnitY();
  std::vector<double> phi;
  std::vector<int> outcome;
  int OutcomeAt(double azimuth) const {
    const auto it = std::upper_bound(phi.begin(), phi.end(), azimuth);
    const long j = std::max<long>(0, (it - phi.begin()) - 1);
    return outcome[static_cast<size_t>(j)];
  }
};

double SphericalTriangleArea(const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  return 2 * std::atan2(a.dot(b.cross(c)), 1 + a.dot(b) + b.dot(c) + c.dot(a));
}

double SphericalPolygonArea(const std::vector<Vector3d>& polygon) {
  double area = 0;
  for (size_t i = 1; i + 1 < polygon.size(); ++i) {
    area += SphericalTriangleArea(polygon[0], polygon[i], polygon[i + 1]);
  }
  return area;
}

// Sutherland-Hodgman on the sphere: the part of a convex spherical polygon with m . x >= 0,
// written to `out` (which must not alias `polygon`).
void ClipByHemisphere(const std::vector<Vector3d>& polygon, const Vector3d& m,
                      std::vector<Vector3d>& out) {
  out.clear();
  const size_t n = polygon.size();
  for (size_t i = 0; i < n; ++i) {
    const Vector3d& a = polygon[i];
    const Vector3d& b = polygon[(i + 1) % n];
    const double da = m.dot(a), db = m.dot(b);
    if (da >= 0) out.push_back(a);
    if ((da >= 0) != (db >= 0)) {
      const Vector3d x = a * std::abs(db) + b * std::abs(da);
      if (x.norm() > 0) out.push_back(x.normalized());
    }
  }
}

class FlowSolver {
 public:
  FlowSolver(const ConvexPolyhedron& poly, const PolyhedronTopology& topo, const FlowSetup& setup)
      : poly_(poly), topo_(topo), setup_(setup) {
    const size_t nv = poly.vertices.size();
    direction_.resize(nv);
    for (size_t v = 0; v < nv; ++v) direction_[v] = poly.vertices[v].normalized();
    face_outcome_.assign(poly.faces.size(), kUnknown);
  }

  FlowResult Run() {
    FlowResult result;
    result.probability.assign(poly_.faces.size(), 0.0);
    result.outcome.resize(poly_.faces.size());
    for (size_t f = 0; f < poly_.faces.size(); ++f) {
      result.outcome[f] = FaceOutcome(static_cast<int>(f));
    }
    // Regions whose points cross into a neighbour need that neighbour's profile first; a
    // crossing always moves to a vertex nearer the COM, so ascending |a_v| is a valid order.
    std::vector<int> order(poly_.vertices.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return poly_.vertices[a].squaredNorm() < poly_.vertices[b].squaredNorm();
    });
    profiles_.assign(poly_.vertices.size(), Profile{});
    double total = 0;
    for (int v : order) {
      const std::vector<Interval> intervals = OutflowIntervals(v);
      if (HasInflow(v)) profiles_[v] = ProfileOf(v, intervals);
      // Most regions drain whole into one sink: no need to cut them into lunes.
      const bool one_outcome =
          !intervals.empty() &&
          std::all_of(intervals.begin(), intervals.end(),
                      [&](const Interval& piece) { return piece.outcome == intervals[0].outcome; });
      if (one_outcome) {
        const double area = RegionArea(v) / (4 * std::numbers::pi);
        total += area;
        if (intervals[0].outcome >= 0) {
          result.probability[intervals[0].outcome] += area;
        } else {
          result.lost += area;
        }
        continue;
      }
      for (const Interval& piece : intervals) {
        const double area = LuneArea(v, piece) / (4 * std::numbers::pi);
        total += area;
        if (piece.outcome >= 0) {
          result.probability[piece.outcome] += area;
        } else {
          result.lost += area;
        }
      }
    }
    result.lost += std::max(0.0, 1.0 - total);
    return result;
  }

  ArcKind KindOf(int v, int slot) const {
    const Vector3d& a = poly_.vertices[v];
    const Vector3d edge = poly_.vertices[topo_.vertex_neighbors[v][slot]] - a;
    const double t = -a.dot(edge) / edge.squaredNorm();
    if (t >= 1) return ArcKind::kOutflow;
    if (t <= 0) return ArcKind::kInflow;
    return ArcKind::kValley;
  }

  // The saddle direction on the arc of (v, slot) and whether it lies strictly inside the arc.
  bool SaddleInside(int v, int slot, Vector3d* saddle) const {
    const Vector3d& a = poly_.vertices[v];
    const Vector3d edge = poly_.vertices[topo_.vertex_neighbors[v][slot]] - a;
    const double t = -a.dot(edge) / edge.squaredNorm();
    const Vector3d g = (a + t * edge).normalized();
    if (saddle != nullptr) *saddle = g;
    const Vector3d& A = CornerNormal(v, slot);
    const Vector3d& B = CornerNormal(v, slot + 1);
    const Vector3d axis = A.cross(B);
    return A.cross(g).dot(axis) > 0 && g.cross(B).dot(axis) > 0;
  }

 private:
  const Vector3d& CornerNormal(int v, int slot) const {
    const auto& faces = topo_.vertex_faces[v];
    return poly_.normals[faces[static_cast<size_t>(slot) % faces.size()]];
  }
  int CornerFace(int v, int slot) const {
    const auto& faces = topo_.vertex_faces[v];
    return faces[static_cast<size_t>(slot) % faces.size()];
  }
  int SlotCount(int v) const { return static_cast<int>(topo_.vertex_faces[v].size()); }

  bool HasInflow(int v) const {
    for (int i = 0; i < SlotCount(v); ++i) {
      if (KindOf(v, i) == ArcKind::kInflow) return true;
    }
    return false;
  }

  int LowerEnd(int v, int slot) const {
    const int a = CornerFace(v, slot), b = CornerFace(v, slot + 1);
    return poly_.heights[b] < poly_.heights[a] ? b : a;
  }

  // The face a point at `q` on valley arc (v, slot) slides to.
  int SlideEnd(int v, int slot, const Vector3d& q) const {
    Vector3d saddle;
    if (!SaddleInside(v, slot, &saddle)) return LowerEnd(v, slot);
    const Vector3d axis = CornerNormal(v, slot).cross(CornerNormal(v, slot + 1));
    return q.cross(saddle).dot(axis) > 0 ? CornerFace(v, slot) : CornerFace(v, slot + 1);
  }

  int FaceOutcome(int f) {
    int& memo = face_outcome_[f];
    if (memo == kInProgress) return kLost;  // a cycle: round-off made the flow go uphill
    if (memo != kUnknown) return memo;
    memo = kInProgress;
    int result;
    if (setup_.sink[f]) {
      result = f;
    } else {
      result = UnstableFaceOutcome(f);
    }
    face_outcome_[f] = result;
    return result;
  }

  // At the normal of a face whose COM projection p lies outside it, the part rolls about the
  // polygon edge nearest to p, or pivots about the nearest polygon vertex.
  int UnstableFaceOutcome(int f) {
    const auto& face = poly_.faces[f];
    const Vector3d p = poly_.heights[f] * poly_.normals[f];
    double best = std::numeric_limits<double>::infinity();
    int best_k = 0;
    bool at_vertex = false;
    int vertex_k = 0;
    for (size_t k = 0; k < face.size(); ++k) {
      const Vector3d& a = poly_.vertices[face[k]];
      const Vector3d& b = poly_.vertices[face[(k + 1) % face.size()]];
      const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      const double d = (a + t * (b - a) - p).norm();
      if (d < best) {
        best = d;
        best_k = static_cast<int>(k);
        at_vertex = t <= 0 || t >= 1;
        vertex_k = t <= 0 ? static_cast<int>(k) : static_cast<int>((k + 1) % face.size());
      }
    }
    if (!at_vertex) return FaceOutcome(topo_.neighbor[f][best_k]);
    return TracePoint(face[vertex_k], poly_.normals[f]);
  }

  // Follows a point at g in region R_v radially away from a_v until it reaches a sink.
  int TracePoint(int v, Vector3d g) {
    for (size_t step = 0; step < 4 * poly_.vertices.size() + 8; ++step) {
      int slot = 0;
      double along = 0;
      Vector3d q = Vector3d::Zero();
      if (!ExitOfRegion(v, g, &slot, &along, &q)) return kLost;
      constexpr double kCorner = 1e-9;
      if (along < kCorner) return FaceOutcome(CornerFace(v, slot));
      if (along > 1 - kCorner) return FaceOutcome(CornerFace(v, slot + 1));
      switch (KindOf(v, slot)) {
        case ArcKind::kValley:
          return FaceOutcome(SlideEnd(v, slot, q));
        case ArcKind::kInflow:
          return FaceOutcome(LowerEnd(v, slot));
        case ArcKind::kOutflow:
          v = topo_.vertex_neighbors[v][slot];
          g = q;
          break;
      }
    }
    return kLost;
  }

  // Gnomonic chart of R_v centred on a_v: great circles are lines, the flow is radial.
  void Chart(int v, Vector3d* e1, Vector3d* e2) const {
    const Vector3d& axis = direction_[v];
    *e1 = axis.unitOrthogonal();
    *e2 = axis.cross(*e1);
  }
  Vector2d ToChart(int v, const Vector3d& x, const Vector3d& e1, const Vector3d& e2) const {
    const Vector3d y = x / x.dot(direction_[v]);
    return Vector2d(y.dot(e1), y.dot(e2));
  }

  // Where the ray from a_v through g leaves R_v: the slot of the arc, the position along it
  // (0 at its first corner, 1 at its second) and the point.
  bool ExitOfRegion(int v, const Vector3d& g, int* slot, double* along, Vector3d* q) const {
    Vector3d e1, e2;
    Chart(v, &e1, &e2);
    const Vector2d d = ToChart(v, g, e1, e2);
    if (d.norm() < 1e-14) return false;
    double best_s = std::numeric_limits<double>::infinity();
    const int n = SlotCount(v);
    for (int i = 0; i < n; ++i) {
      const Vector2d a = ToChart(v, CornerNormal(v, i), e1, e2);
      const Vector2d b = ToChart(v, CornerNormal(v, i + 1), e1, e2);
      const Vector2d ab = b - a;
      const double det = d.x() * (-ab.y()) - d.y() * (-ab.x());
      if (std::abs(det) < 1e-300) continue;
      // s * d = a + u * ab
      const double s = (a.x() * (-ab.y()) - a.y() * (-ab.x())) / det;
      const double u = (d.x() * a.y() - d.y() * a.x()) / det;
      if (u < -1e-12 || u > 1 + 1e-12 || s <= 1 + 1e-12 || s >= best_s) continue;
      best_s = s;
      *slot = i;
      *along = std::clamp(u, 0.0, 1.0);
    }
    if (!std::isfinite(best_s)) return false;
    const Vector2d x = best_s * d;
    *q = (direction_[v] + x.x() * e1 + x.y() * e2).normalized();
    return true;
  }

  // The pieces of R_v's outflow boundary, each with the sink its points end at.
  std::vector<Interval> OutflowIntervals(int v) {
    std::vector<Interval> intervals;
    for (int i = 0; i < SlotCount(v); ++i) {
      const Vector3d& A = CornerNormal(v, i);
      const Vector3d& B = CornerNormal(v, i + 1);
      switch (KindOf(v, i)) {
        case ArcKind::kInflow:
          break;
        case ArcKind::kValley: {
          Vector3d saddle;
          if (SaddleInside(v, i, &saddle)) {
            intervals.push_back({A, saddle, FaceOutcome(CornerFace(v, i))});
            intervals.push_back({saddle, B, FaceOutcome(CornerFace(v, i + 1))});
          } else {
            intervals.push_back({A, B, FaceOutcome(LowerEnd(v, i))});
          }
          break;
        }
        case ArcKind::kOutflow: {
          const int w = topo_.vertex_neighbors[v][i];
          MapOntoArc(w, A, B, poly_.vertices[w] - poly_.vertices[v], &intervals);
          break;
        }
      }
    }
    return intervals;
  }

  double Azimuth(const Profile& profile, const Vector3d& x) const {
    return std::atan2(x.dot(profile.e2), x.dot(profile.e1));
  }

  Profile ProfileOf(int v, const std::vector<Interval>& intervals) const {
    Profile profile;
    const Vector3d& axis = direction_[v];
    Vector3d mean = Vector3d::Zero();
    for (int i = 0; i < SlotCount(v); ++i) {
      const Vector3d& c = CornerNormal(v, i);
      mean += c - c.dot(axis) * axis;
    }
    profile.e1 = mean.norm() > 1e-12 ? Vector3d(mean.normalized()) : axis.unitOrthogonal();
    profile.e2 = axis.cross(profile.e1);
    std::vector<std::pair<double, int>> starts;
    for (const Interval& piece : intervals) {
      const double a = Azimuth(profile, piece.from), b = Azimuth(profile, piece.to);
      starts.emplace_back(std::min(a, b), piece.outcome);
    }
    std::stable_sort(starts.begin(), starts.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    // A piece that ends where its predecessor ends is no new piece: fewer cuts for the arcs
    // that enter this region, and so fewer lunes to measure downstream.
    for (const auto& [phi, outcome] : starts) {
      if (!profile.outcome.empty() && profile.outcome.back() == outcome) continue;
      profile.phi.push_back(phi);
      profile.outcome.push_back(outcome);
    }
    if (profile.phi.empty()) {
      profile.phi.push_back(0);
      profile.outcome.push_back(kLost);
    }
    return profile;
  }

  // The arc from A to B, entering R_w, cut where w's profile changes outcome.
  void MapOntoArc(int w, const Vector3d& A, const Vector3d& B, const Vector3d& edge,
                  std::vector<Interval>* out) const {
    const Profile& profile = profiles_[w];
    if (profile.phi.empty()) {
      out->push_back({A, B, kLost});
      return;
    }
    const double phi_a = Azimuth(profile, A), phi_b = Azimuth(profile, B);
    const Vector3d n = edge.normalized();
    const Vector3d& axis = direction_[w];
    const double lo = std::min(phi_a, phi_b), hi = std::max(phi_a, phi_b);
    std::vector<std::pair<double, int>> cuts;  // (azimuth, outcome from there on)
    cuts.emplace_back(lo, profile.OutcomeAt(lo));
    for (size_t j = 0; j < profile.phi.size(); ++j) {
      if (profile.phi[j] > lo && profile.phi[j] < hi && profile.outcome[j] != cuts.back().second) {
        cuts.emplace_back(profile.phi[j], profile.outcome[j]);
      }
    }
    auto point_at = [&](double phi) -> Vector3d {
      if (phi <= lo) return phi_a <= phi_b ? A : B;
      if (phi >= hi) return phi_a <= phi_b ? B : A;
      const Vector3d u = std::cos(phi) * profile.e1 + std::sin(phi) * profile.e2;
      Vector3d x = n.dot(u) * axis - n.dot(axis) * u;
      if (x.dot(u) < 0) x = -x;
      return x.normalized();
    };
    std::vector<Interval> pieces;
    for (size_t j = 0; j < cuts.size(); ++j) {
      const double end = j + 1 < cuts.size() ? cuts[j + 1].first : hi;
      pieces.push_back({point_at(cuts[j].first), point_at(end), cuts[j].second});
    }
    if (phi_a > phi_b) {
      std::reverse(pieces.begin(), pieces.end());
      for (Interval& piece : pieces) std::swap(piece.from, piece.to);
    }
    out->insert(out->end(), pieces.begin(), pieces.end());
  }

  double RegionArea(int v) {
    std::vector<Vector3d>& region = scratch_[0];
    region.clear();
    for (int i = 0; i < SlotCount(v); ++i) region.push_back(CornerNormal(v, i));
    return std::max(0.0, SphericalPolygonArea(region));
  }

  // Area of the points of R_v whose radial path from a_v ends on `piece`.
  double LuneArea(int v, const Interval& piece) {
    const Vector3d& axis = direction_[v];
    Vector3d m1 = axis.cross(piece.from);
    Vector3d m2 = axis.cross(piece.to);
    const double width = m1.dot(piece.to);
    if (std::abs(width) < 1e-15) return 0;
    if (width < 0) m1 = -m1;
    if (m2.dot(piece.from) < 0) m2 = -m2;
    std::vector<Vector3d>& region = scratch_[0];
    std::vector<Vector3d>& half = scratch_[1];
    std::vector<Vector3d>& lune = scratch_[2];
    region.clear();
    for (int i = 0; i < SlotCount(v); ++i) region.push_back(CornerNormal(v, i));
    ClipByHemisphere(region, m1, half);
    if (half.size() < 3) return 0;
    ClipByHemisphere(half, m2, lune);
    if (lune.size() < 3) return 0;
    return std::max(0.0, SphericalPolygonArea(lune));
  }

  const ConvexPolyhedron& poly_;
  const PolyhedronTopology& topo_;
  const FlowSetup& setup_;
  std::vector<Vector3d> direction_;
  std::vector<int> face_outcome_;
  std::vector<Profile> profiles_;
  std::vector<Vector3d> scratch_[3];  // reused polygon buffers of the area computations
};

}  // namespace

FlowResult QuasiStaticFlow(const ConvexPolyhedron& polyhedron, const PolyhedronTopology& topology,
                           const FlowSetup& setup) {
  FlowSolver solver(polyhedron, topology, setup);
  return solver.Run();
}

EquilibriumCounts CountEquilibria(const ConvexPolyhedron& polyhedron,
                                  const PolyhedronTopology& topology,
                                  const std::vector<bool>& stable) {
  EquilibriumCounts counts;
  counts.stable = static_cast<int>(std::count(stable.begin(), stable.end(), true));
  const FlowSetup no_setup{std::vector<bool>(polyhedron.faces.size(), true)};
  FlowSolver solver(polyhedron, topology, no_setup);
  for (size_t v = 0; v < polyhedron.vertices.size(); ++v) {
    const Vector3d direction = polyhedron.vertices[v].normalized();
    const auto& faces = topology.vertex_faces[v];
    bool inside = true;
    for (size_t i = 0; i < faces.size(); ++i) {
      const int w = topology.vertex_neighbors[v][i];
      // Each edge once: from its lower-numbered end.
      if (static_cast<int>(v) < w &&
          solver.KindOf(static_cast<int>(v), static_cast<int>(i)) == ArcKind::kValley &&
          solver.SaddleInside(static_cast<int>(v), static_cast<int>(i), nullptr)) {
        ++counts.saddle;
      }
      const Vector3d& a = polyhedron.normals[faces[i]];
      const Vector3d& b = polyhedron.normals[faces[(i + 1) % faces.size()]];
      if (a.cross(b).dot(direction) <= 0) inside = false;
    }
    if (inside) ++counts.unstable;
  }
  return counts;
}

}  // namespace posedb::geometry
