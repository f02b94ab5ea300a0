// The only file that includes CGAL (docs/STYLE.md rule 3): CGAL's Convex_hull_3 is
// GPL-3.0-or-later. The hull is a quickhull of our own over CGAL's exact orientation predicate;
// CGAL's convex_hull_3 and Triangulation_3 stay as its fallback and the tests' reference.
#include "geometry/convex_hull.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Triangulation_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>
#include <CGAL/boost/graph/Euler_operations.h>
#include <CGAL/convex_hull_3.h>
#include <CGAL/convex_hull_3_to_face_graph.h>

namespace posedb::geometry {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using CgalPoint = Kernel::Point_3;
using CgalMesh = CGAL::Surface_mesh<CgalPoint>;
using Triangulation = CGAL::Triangulation_3<Kernel>;
// A triangulation whose vertices remember the index of their input point.
using IndexedTriangulation = CGAL::Triangulation_3<
    Kernel,
    CGAL::Triangulation_data_structure_3<CGAL::Triangulation_vertex_base_with_info_3<int, Kernel>,
                                         CGAL::Triangulation_cell_base_3<Kernel>>>;
using Eigen::Vector3d;

// Relative thickness below which a point set counts as flat: far below float32 resolution of
// any real part, far above the round-off of a truly planar one.
constexpr double kFlatTolerance = 1e-9;
// Relative distance within which a hull point counts as lying on a plane of its neighbours:
// float32 coordinates (STL) carry about 1e-7 of relative round-off.
constexpr double kCornerTolerance = 1e-7;

int FarthestFrom(std::span<const Vector3d> points, const Vector3d& from) {
  int best = 0;
  double best_distance = -1;
  for (size_t i = 0; i < points.size(); ++i) {
    const double d = (points[i] - from).squaredNorm();
    if (d > best_distance) {
      best_distance = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

// Checks that the points span three dimensions, by growing a simplex of extreme points.
core::Status CheckFullDimensional(std::span<const Vector3d> points) {
  if (points.size() < 4) {
    return core::InvalidContentError("zero_volume",
                                     "fewer than four distinct points: the part has no volume");
  }
  const Vector3d p0 = points[FarthestFrom(points, points[0])];
  const Vector3d p1 = points[FarthestFrom(points, p0)];
  const double extent = (p1 - p0).norm();
  if (!(extent > 0)) {
    return core::InvalidContentError("zero_volume", "all points coincide: the part has no volume");
  }
  const Vector3d axis = (p1 - p0) / extent;
  double best_line = -1;
  Vector3d p2 = p0;
  for (const Vector3d& p : points) {
    const double d = (p - p0).cross(axis).norm();
    if (d > best_line) {
      best_line = d;
      p2 = p;
    }
  }
  if (best_line <= kFlatTolerance * extent) {
    return core::InvalidContentError("zero_volume",
                                     "all points are collinear: the part has no volume");
  }
  const Vector3d normal = (p1 - p0).cross(p2 - p0).normalized();
  double thickness = 0;
  for (const Vector3d& p : points) thickness = std::max(thickness, std::abs((p - p0).dot(normal)));
  if (thickness <= kFlatTolerance * extent) {
    return core::InvalidContentError("zero_volume",
                                     "all points are coplanar: the part has no volume");
  }
  return core::OkStatus();
}

struct CoordinateHash {
  size_t operator()(const Vector3d& p) const {
    size_t h = 1469598103934665603ull;
    for (int k = 0; k < 3; ++k) {
      const double value = p[k] + 0.0;  // -0 and +0 hash alike
      std::uint64_t bits;
      std::memcpy(&bits, &value, sizeof bits);
      h = (h ^ bits) * 1099511628211ull;
    }
    return h;
  }
};

// Half the directions of a 26-sided discrete orientation polytope (the other half are their
// negatives): the extreme input points along them span a polytope inside the hull, and points
// well inside it cannot be hull vertices.
constexpr int kFilterAxes = 13;
std::array<Vector3d, kFilterAxes> FilterAxes() {
  std::array<Vector3d, kFilterAxes> axes;
  int n = 0;
  for (int x = -1; x <= 1; ++x) {
    for (int y = -1; y <= 1; ++y) {
      for (int z = -1; z <= 1; ++z) {
        // One of each pair d, -d: the first non-zero component positive.
        const bool first_of_pair = x > 0 || (x == 0 && (y > 0 || (y == 0 && z > 0)));
        if (first_of_pair) axes[n++] = Vector3d(x, y, z);
      }
    }
  }
  return axes;
}

// The points extreme along +d and -d for each filter axis d, in one pass over the points (the
// first of equals, as a scan per direction would pick).
std::vector<CgalPoint> FilterExtremes(std::span<const Vector3d> points) {
  const std::array<Vector3d, kFilterAxes> axes = FilterAxes();
  std::array<double, kFilterAxes> lo, hi;
  std::array<int, kFilterAxes> lo_at{}, hi_at{};
  lo.fill(1e300);
  hi.fill(-1e300);
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    for (int a = 0; a < kFilterAxes; ++a) {
      const double value = points[i].dot(axes[a]);
      if (value > hi[a]) {
        hi[a] = value;
        hi_at[a] = i;
      }
      if (value < lo[a]) {
        lo[a] = value;
        lo_at[a] = i;
      }
    }
  }
  std::vector<CgalPoint> extremes;
  for (int a = 0; a < kFilterAxes; ++a) {
    for (int i : {hi_at[a], lo_at[a]}) {
      extremes.emplace_back(points[i].x(), points[i].y(), points[i].z());
    }
  }
  return extremes;
}

// Akl-Toussaint pre-filter: the points that may be on the hull. Conservative: a point is
// dropped only when it is inside every plane of the inner polytope by a clear margin.
std::vector<Vector3d> HullCandidates(std::span<const Vector3d> points, double extent) {
  const std::vector<CgalPoint> extremes = FilterExtremes(points);
  CgalMesh inner;
  CGAL::convex_hull_3(extremes.begin(), extremes.end(), inner);
  // The planes as columns of coefficient arrays: one point is tested against all of them in
  // a few vector instructions (no branch per plane; most points are inside every plane).
  const double margin = 1e-9 * extent;
  std::vector<Vector3d> normals;
  std::vector<double> offsets;
  for (CgalMesh::Face_index f : inner.faces()) {
    std::vector<Vector3d> corner;
    for (CgalMesh::Vertex_index v : inner.vertices_around_face(inner.halfedge(f))) {
      const CgalPoint& p = inner.point(v);
      corner.emplace_back(p.x(), p.y(), p.z());
    }
    const Vector3d n = (corner[1] - corner[0]).cross(corner[2] - corner[0]);
    if (n.norm() <= 0) continue;
    const Vector3d unit = n.normalized();
    normals.push_back(unit);
    offsets.push_back(unit.dot(corner[0]) - margin);
  }
  if (normals.size() < 4) return std::vector<Vector3d>(points.begin(), points.end());
  const auto count = static_cast<Eigen::Index>(normals.size());
  Eigen::ArrayXd nx(count), ny(count), nz(count), offset(count);
  for (Eigen::Index j = 0; j < count; ++j) {
    nx[j] = normals[j].x();
    ny[j] = normals[j].y();
    nz[j] = normals[j].z();
    offset[j] = offsets[j];
  }
  std::vector<Vector3d> candidates;
  for (const Vector3d& p : points) {
    // Outside (or on) some plane: n . p - offset >= 0 for that plane.
    if ((nx * p.x() + ny * p.y() + nz * p.z() - offset).maxCoeff() >= 0) candidates.push_back(p);
  }
  return candidates;
}

// Whether many points lie exactly on one axis-aligned extreme plane (the caps of an
// axis-aligned cylinder, a plate's faces): there CGAL 5.5's quickhull is quadratic in the
// number of points in convex position on that plane, while a 3D triangulation is not.
bool ManyOnAnAxisPlane(const std::vector<Vector3d>& points) {
  constexpr int kLimit = 48;
  for (int axis = 0; axis < 3; ++axis) {
    double lo = 1e300, hi = -1e300;
    for (const Vector3d& p : points) {
      lo = std::min(lo, p[axis]);
      hi = std::max(hi, p[axis]);
    }
    int on_lo = 0, on_hi = 0;
    for (const Vector3d& p : points) {
      on_lo += p[axis] == lo;
      on_hi += p[axis] == hi;
    }
    if (on_lo > kLimit || on_hi > kLimit) return true;
  }
  return false;
}

// A hull surface, triangulated, possibly with points inside its faces and edges, and how the
// corner pass is to judge its triangles: by the planes of their exactly planar faces (for the
// own quickhull's surfaces), or each by its own plane (CGAL's, as before the own quickhull).
struct HullSurface {
  CgalMesh mesh;
  bool planar_faces = false;
};

// The hull surface of `points` by CGAL: quickhull in general, a 3D triangulation where
// quickhull would degrade. The only hull before issue 18's own quickhull below, kept where that
// is not used, as its fallback and as the reference of its test.
HullSurface CgalHullSurface(const std::vector<Vector3d>& points) {
  std::vector<CgalPoint> cgal_points;
  cgal_points.reserve(points.size());
  for (const Vector3d& p : points) cgal_points.emplace_back(p.x(), p.y(), p.z());
  CgalMesh surface;
  if (ManyOnAnAxisPlane(points)) {
    Triangulation triangulation(cgal_points.begin(), cgal_points.end());
    CGAL::convex_hull_3_to_face_graph(triangulation, surface);
  } else {
    CGAL::convex_hull_3(cgal_points.begin(), cgal_points.end(), surface);
  }
  return {std::move(surface), false};
}

// ---------------------------------------------------------------------------------------------
// Quickhull of our own over CGAL's exact, filtered orientation predicate. Why not CGAL's: its
// convex_hull_3 (5.5) is quadratic where many points lie in convex position on one plane (a
// cylinder's caps), and its Triangulation_3, which is not, spent about 36,000 instructions per
// point locating them there. Here a point on a face's plane is outside no face: it joins no
// outside set and costs one test per face it is tried against. Every combinatorial decision is
// an exact orientation sign; floating distances only choose which outside point goes next.

// Where the input is degenerate in a way this hull does not handle (it should not happen):
// the caller falls back to CGAL's hull.
struct DegenerateHull : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A hull triangle: point indices, outward, and the triangles across its edges v[k] -> v[k + 1].
struct HullTriangle {
  std::array<int, 3> v;
  std::array<int, 3> neighbor;
};

class QuickHull {
 public:
  explicit QuickHull(const std::vector<Vector3d>& points) : points_(points) {
    exact_.reserve(points.size());
    for (const Vector3d& p : points) exact_.emplace_back(p.x(), p.y(), p.z());
    next_outside_.assign(points.size(), -1);
    horizon_start_stamp_.assign(points.size(), 0);
    horizon_start_face_.assign(points.size(), -1);
  }

  // The hull's triangles, outward, with their neighbours. Throws DegenerateHull.
  std::vector<HullTriangle> Run() {
    BuildSimplex();
    while (!pending_.empty()) {
      const int f = pending_.back();
      pending_.pop_back();
      if (faces_[f].alive && faces_[f].first_outside >= 0) AddPoint(faces_[f].farthest, f);
    }
    std::vector<int> index_of(faces_.size(), -1);
    int count = 0;
    for (size_t f = 0; f < faces_.size(); ++f) {
      if (faces_[f].alive) index_of[f] = count++;
    }
    std::vector<HullTriangle> triangles;
    triangles.reserve(count);
    for (const Face& face : faces_) {
      if (!face.alive) continue;
      HullTriangle& t = triangles.emplace_back();
      t.v = face.v;
      for (int k = 0; k < 3; ++k) t.neighbor[k] = index_of[face.neighbor[k]];
    }
    return triangles;
  }

 private:
  struct Face {
    std::array<int, 3> v{};         // outward: counter-clockwise seen from outside
    std::array<int, 3> neighbor{};  // across the edge from v[k] to v[k + 1]
    // The orientation filter's face terms (Sees): v[0], the largest absolute differences
    // v[1] - v[0] and v[2] - v[0] per axis, and the 2x2 minors of those differences.
    Vector3d corner = Vector3d::Zero(), max_abs = Vector3d::Zero();
    double m01 = 0, m02 = 0, m12 = 0;
    int first_outside = -1;  // head of the list of points outside this face (next_outside_)
    int farthest = -1;
    double farthest_height = 0;
    int visible_stamp = 0, hidden_stamp = 0;
    bool alive = true;
  };

  // Whether `point` is strictly outside face f, as CGAL::orientation(v0, v1, v2, point) ==
  // POSITIVE says, and its rounded height above the face's plane (times twice the face's area)
  // for choosing the farthest. CGAL's semi-static filter for Orientation_3, inlined, with its
  // determinant transposed so that its 2x2 minors are the face's (computed once per face) and
  // with its error bound, which the transposition leaves valid: every product still takes one
  // x, one y and one z difference. Where the filter cannot decide, CGAL's exact predicate does.
  bool Sees(int f, int point, double& height) const {
    const Face& face = faces_[f];
    const Vector3d& s = points_[point];
    const double psx = s.x() - face.corner.x(), psy = s.y() - face.corner.y(),
                 psz = s.z() - face.corner.z();
    const double maxx = std::max(face.max_abs.x(), std::abs(psx));
    const double maxy = std::max(face.max_abs.y(), std::abs(psy));
    const double maxz = std::max(face.max_abs.z(), std::abs(psz));
    height = face.m01 * psz - face.m02 * psy + face.m12 * psx;
    const double eps = 5.1107127829973299e-15 * maxx * maxy * maxz;
    const double smallest = std::min({maxx, maxy, maxz}), largest = std::max({maxx, maxy, maxz});
    if (smallest >= 1e-97 && largest < 1e102) {  // no underflow in eps, no overflow in height
      if (height > eps) return true;
      if (height < -eps) return false;
    }
    const std::array<int, 3>& v = face.v;
    return CGAL::orientation(exact_[v[0]], exact_[v[1]], exact_[v[2]], exact_[point]) ==
           CGAL::POSITIVE;
  }

  int NewFace(int a, int b, int c) {
    int f;
    if (!free_faces_.empty()) {
      f = free_faces_.back();
      free_faces_.pop_back();
      faces_[f] = Face{};
    } else {
      f = static_cast<int>(faces_.size());
      faces_.emplace_back();
    }
    Face& face = faces_[f];
    face.v = {a, b, c};
    face.corner = points_[a];
    const Vector3d pq = points_[b] - points_[a], pr = points_[c] - points_[a];
    face.max_abs = pq.cwiseAbs().cwiseMax(pr.cwiseAbs());
    face.m01 = pq.x() * pr.y() - pq.y() * pr.x();
    face.m02 = pq.x() * pr.z() - pq.z() * pr.x();
    face.m12 = pq.y() * pr.z() - pq.z() * pr.y();
    return f;
  }

  void AddOutside(int f, int point, double height) {
    Face& face = faces_[f];
    next_outside_[point] = face.first_outside;
    face.first_outside = point;
    if (face.farthest < 0 || height > face.farthest_height) {
      face.farthest = point;
      face.farthest_height = height;
    }
  }

  // Puts the point into the outside set of the first of `faces` that sees it; a point no face
  // sees is inside the hull or on its surface and is dropped.
  void Assign(int point, const std::vector<int>& faces) {
    double height;
    for (int f : faces) {
      if (Sees(f, point, height)) {
        AddOutside(f, point, height);
        return;
      }
    }
  }

  // Links the neighbours of faces that share edges, by brute force (the simplex's four).
  void LinkByEdges(const std::vector<int>& faces) {
    for (int f : faces) {
      for (int k = 0; k < 3; ++k) {
        const int a = faces_[f].v[k], b = faces_[f].v[(k + 1) % 3];
        for (int g : faces) {
          for (int j = 0; j < 3; ++j) {
            if (faces_[g].v[j] == b && faces_[g].v[(j + 1) % 3] == a) faces_[f].neighbor[k] = g;
          }
        }
      }
    }
  }

  // The first point that passes `accept` (an exact test).
  template <typename Accept>
  int FirstAccepted(Accept accept) const {
    for (int i = 0; i < static_cast<int>(points_.size()); ++i) {
      if (accept(i)) return i;
    }
    throw DegenerateHull("the points span less than three dimensions");
  }

  // A tetrahedron of input points, rounded choices checked exactly, and every other point in
  // the outside set of a face that sees it.
  void BuildSimplex() {
    const int n = static_cast<int>(points_.size());
    if (n < 4) throw DegenerateHull("fewer than four points");
    int a = FarthestFrom(points_, points_[0]);
    int b = FarthestFrom(points_, points_[a]);
    const Vector3d axis = points_[b] - points_[a];
    int c = 0;
    double best = -1;
    for (int i = 0; i < n; ++i) {
      const double d = (points_[i] - points_[a]).cross(axis).squaredNorm();
      if (d > best) best = d, c = i;
    }
    if (CGAL::collinear(exact_[a], exact_[b], exact_[c])) {
      c = FirstAccepted([&](int i) { return !CGAL::collinear(exact_[a], exact_[b], exact_[i]); });
    }
    const Vector3d normal = axis.cross(points_[c] - points_[a]);
    int d = 0;
    best = -1;
    for (int i = 0; i < n; ++i) {
      const double h = std::abs(normal.dot(points_[i] - points_[a]));
      if (h > best) best = h, d = i;
    }
    if (CGAL::orientation(exact_[a], exact_[b], exact_[c], exact_[d]) == CGAL::COPLANAR) {
      d = FirstAccepted([&](int i) {
        return CGAL::orientation(exact_[a], exact_[b], exact_[c], exact_[i]) != CGAL::COPLANAR;
      });
    }
    // With d below the plane of a, b, c, these four faces are outward.
    if (CGAL::orientation(exact_[a], exact_[b], exact_[c], exact_[d]) == CGAL::POSITIVE) {
      std::swap(b, c);
    }
    const std::vector<int> simplex{NewFace(a, b, c), NewFace(a, d, b), NewFace(b, d, c),
                                   NewFace(c, d, a)};
    LinkByEdges(simplex);
    for (int i = 0; i < n; ++i) {
      if (i != a && i != b && i != c && i != d) Assign(i, simplex);
    }
    for (int f : simplex) {
      if (faces_[f].first_outside >= 0) pending_.push_back(f);
    }
  }

  // The faces that `point` sees, found from `seen` (one of them) across edges, and the edges
  // where they meet faces it does not see, as (visible face, edge).
  void FindVisible(int point, int seen) {
    ++stamp_;
    visible_.assign(1, seen);
    horizon_.clear();
    faces_[seen].visible_stamp = stamp_;
    for (size_t i = 0; i < visible_.size(); ++i) {
      const int f = visible_[i];
      for (int k = 0; k < 3; ++k) {
        const int g = faces_[f].neighbor[k];
        if (faces_[g].visible_stamp == stamp_) continue;
        if (faces_[g].hidden_stamp != stamp_) {
          double height;
          if (Sees(g, point, height)) {
            faces_[g].visible_stamp = stamp_;
            visible_.push_back(g);
            continue;
          }
          faces_[g].hidden_stamp = stamp_;
        }
        horizon_.emplace_back(f, k);
      }
    }
  }

  // Replaces the faces that `point` sees by a cone of new faces from it to their horizon, and
  // hands their outside points to the new faces.
  void AddPoint(int point, int seen) {
    FindVisible(point, seen);
    new_faces_.clear();
    for (const auto& [f, k] : horizon_) {
      const int a = faces_[f].v[k], b = faces_[f].v[(k + 1) % 3];
      const int g = faces_[f].neighbor[k];
      const int made = NewFace(a, b, point);
      faces_[made].neighbor[0] = g;
      for (int j = 0; j < 3; ++j) {
        if (faces_[g].v[j] == b) faces_[g].neighbor[j] = made;  // g runs from b to a
      }
      // The visible region is a disc, so its horizon passes each vertex once.
      if (horizon_start_stamp_[a] == stamp_) throw DegenerateHull("horizon is not a simple loop");
      horizon_start_stamp_[a] = stamp_;
      horizon_start_face_[a] = made;
      new_faces_.push_back(made);
    }
    for (int made : new_faces_) {
      const int b = faces_[made].v[1];
      if (horizon_start_stamp_[b] != stamp_) throw DegenerateHull("horizon is not closed");
      const int next = horizon_start_face_[b];  // from b to the next horizon vertex
      faces_[made].neighbor[1] = next;
      faces_[next].neighbor[2] = made;
    }
    for (int f : visible_) {
      for (int q = faces_[f].first_outside; q >= 0;) {
        const int after = next_outside_[q];
        if (q != point) Assign(q, new_faces_);
        q = after;
      }
      faces_[f].alive = false;
      faces_[f].first_outside = -1;
    }
    // Freed only now: the new faces must not take the slots whose outside sets were read above.
    free_faces_.insert(free_faces_.end(), visible_.begin(), visible_.end());
    for (int made : new_faces_) {
      if (faces_[made].first_outside >= 0) pending_.push_back(made);
    }
  }

  const std::vector<Vector3d>& points_;
  std::vector<CgalPoint> exact_;
  std::vector<Face> faces_;
  std::vector<int> free_faces_, pending_, visible_, new_faces_;
  std::vector<std::pair<int, int>> horizon_;
  std::vector<int> next_outside_;
  std::vector<int> horizon_start_stamp_, horizon_start_face_;
  int stamp_ = 0;
};

// The triangles of a closed hull as a CGAL surface mesh (for the corner pass), its halfedges
// linked from the triangles' neighbours directly (add_face searches each vertex's fan for
// every edge); its vertices are the points the triangles use.
CgalMesh MeshOf(const std::vector<Vector3d>& points, const std::vector<HullTriangle>& triangles) {
  using Halfedge = CgalMesh::Halfedge_index;
  using Vertex = CgalMesh::Vertex_index;
  CgalMesh mesh;
  const std::size_t count = triangles.size();
  // A closed triangulated sphere: V = F / 2 + 2.
  mesh.reserve(count / 2 + 2, 3 * count / 2, count);
  std::vector<Vertex> vertex(points.size(), CgalMesh::null_vertex());
  for (const HullTriangle& t : triangles) {
    for (int i : t.v) {
      if (vertex[i] == CgalMesh::null_vertex()) {
        vertex[i] = mesh.add_vertex(CgalPoint(points[i].x(), points[i].y(), points[i].z()));
      }
    }
  }
  // Halfedge 3 t + k runs along edge k of triangle t; each edge's pair made once.
  std::vector<Halfedge> along(3 * count, CgalMesh::null_halfedge());
  for (std::size_t t = 0; t < count; ++t) {
    for (int k = 0; k < 3; ++k) {
      if (along[3 * t + k] != CgalMesh::null_halfedge()) continue;
      const Halfedge h = mesh.add_edge();
      along[3 * t + k] = h;
      const HullTriangle& other = triangles[triangles[t].neighbor[k]];
      const int from = triangles[t].v[k];
      int j = 0;
      while (j < 3 && other.v[(j + 1) % 3] != from) ++j;
      if (j == 3) throw DegenerateHull("the hull's neighbours do not match");
      along[3 * triangles[t].neighbor[k] + j] = mesh.opposite(h);
    }
  }
  for (std::size_t t = 0; t < count; ++t) {
    const CgalMesh::Face_index f = mesh.add_face();
    mesh.set_halfedge(f, along[3 * t]);
    for (int k = 0; k < 3; ++k) {
      const Halfedge h = along[3 * t + k];
      const Vertex to = vertex[triangles[t].v[(k + 1) % 3]];
      mesh.set_target(h, to);
      mesh.set_halfedge(to, h);
      mesh.set_face(h, f);
      mesh.set_next(h, along[3 * t + (k + 1) % 3]);
    }
  }
  return mesh;
}

// The hull surface of `points` by the own quickhull, or CGAL's where that gives up.
HullSurface OwnHullSurface(const std::vector<Vector3d>& points) {
  try {
    return {MeshOf(points, QuickHull(points).Run()), true};
  } catch (const DegenerateHull&) {
    return CgalHullSurface(points);
  }
}

// CGAL's hull surface judged by planar faces, as the own quickhull's (the tests' reference for
// the quickhull alone, with the corner rule held the same).
HullSurface CgalHullSurfaceByPlanarFaces(const std::vector<Vector3d>& points) {
  return {CgalHullSurface(points).mesh, true};
}

// Which hull surface the corners are taken from: the own one, or CGAL's (the reference).
using HullSurfaceOf = HullSurface (*)(const std::vector<Vector3d>&);

// Plane of a surface triangle, unit normal and offset.
std::pair<Vector3d, double> PlaneOf(const CgalMesh& surface, CgalMesh::Face_index f) {
  const auto at = [&](CgalMesh::Halfedge_index h) {
    const CgalPoint& q = surface.point(surface.target(h));
    return Vector3d(q.x(), q.y(), q.z());
  };
  const CgalMesh::Halfedge_index h = surface.halfedge(f);
  const Vector3d p0 = at(h), p1 = at(surface.next(h)), p2 = at(surface.next(surface.next(h)));
  const Vector3d n = (p1 - p0).cross(p2 - p0);
  const Vector3d unit = n.norm() > 0 ? Vector3d(n.normalized()) : Vector3d::Zero();
  return {unit, unit.dot(p0)};
}

double MaxDistance(const CgalMesh& surface, CgalMesh::Face_index f,
                   const std::pair<Vector3d, double>& plane) {
  double worst = 0;
  for (CgalMesh::Vertex_index v : surface.vertices_around_face(surface.halfedge(f))) {
    const CgalPoint& q = surface.point(v);
    worst =
        std::max(worst, std::abs(plane.first.dot(Vector3d(q.x(), q.y(), q.z())) - plane.second));
  }
  return worst;
}

// The triangles of a surface grouped into exactly planar faces over shared edges.
struct PlanarFaces {
  std::vector<int> face_of;  // by triangle index
  int count = 0;
};

PlanarFaces GroupPlanarFaces(const CgalMesh& mesh) {
  PlanarFaces planar;
  std::vector<int>& face_of = planar.face_of;
  face_of.assign(mesh.number_of_faces(), -1);
  std::vector<CgalMesh::Face_index> stack;
  for (CgalMesh::Face_index seed : mesh.faces()) {
    if (face_of[seed.idx()] >= 0) continue;
    const CgalMesh::Halfedge_index h0 = mesh.halfedge(seed);
    const CgalPoint& a = mesh.point(mesh.source(h0));
    const CgalPoint& b = mesh.point(mesh.target(h0));
    const CgalPoint& c = mesh.point(mesh.target(mesh.next(h0)));
    stack.assign(1, seed);
    face_of[seed.idx()] = planar.count;
    while (!stack.empty()) {
      const CgalMesh::Face_index f = stack.back();
      stack.pop_back();
      for (CgalMesh::Halfedge_index h : mesh.halfedges_around_face(mesh.halfedge(f))) {
        const CgalMesh::Face_index g = mesh.face(mesh.opposite(h));
        if (g == CgalMesh::null_face() || face_of[g.idx()] >= 0) continue;
        const CgalPoint& far = mesh.point(mesh.target(mesh.next(mesh.opposite(h))));
        if (!CGAL::coplanar(a, b, c, far)) continue;
        face_of[g.idx()] = planar.count;
        stack.push_back(g);
      }
    }
    ++planar.count;
  }
  return planar;
}

// Twice the area of a surface triangle, rounded: how well its rounded normal is conditioned.
double TwiceArea(const CgalMesh& surface, CgalMesh::Face_index f) {
  std::array<Vector3d, 3> corner;
  int k = 0;
  for (CgalMesh::Vertex_index v : surface.vertices_around_face(surface.halfedge(f))) {
    const CgalPoint& p = surface.point(v);
    corner[k++] = Vector3d(p.x(), p.y(), p.z());
  }
  return (corner[1] - corner[0]).cross(corner[2] - corner[0]).norm();
}

// Whether neighbouring triangles lie on one plane within `tol`, judged by their exactly planar
// faces as wholes: a face's plane is that of its largest triangle (a sliver's rounded normal
// can be zero, which every plane would match, or point anywhere), and every vertex of either
// face must be within `tol` of the other's plane. Judged by the two triangles alone, as CGAL's
// surfaces were, the answer near `tol` depended on how a planar face happened to be
// triangulated; judged by the faces it does not.
class PlanarFaceJudge {
 public:
  PlanarFaceJudge(const CgalMesh& surface, double tol)
      : planar_(GroupPlanarFaces(surface)), tol_(tol), same_across_(surface.number_of_edges(), -1) {
    std::vector<double> largest(planar_.count, -1);
    plane_.resize(planar_.count);
    std::vector<std::pair<int, int>> face_vertex;  // (planar face, vertex), then unique
    face_vertex.reserve(3 * surface.number_of_faces());
    for (CgalMesh::Face_index f : surface.faces()) {
      const int face = planar_.face_of[f.idx()];
      const double area = TwiceArea(surface, f);
      if (area > largest[face]) {
        largest[face] = area;
        plane_[face] = PlaneOf(surface, f);
      }
      for (CgalMesh::Vertex_index v : surface.vertices_around_face(surface.halfedge(f))) {
        face_vertex.emplace_back(face, static_cast<int>(v.idx()));
      }
    }
    std::sort(face_vertex.begin(), face_vertex.end());
    face_vertex.erase(std::unique(face_vertex.begin(), face_vertex.end()), face_vertex.end());
    first_.assign(planar_.count + 1, 0);
    for (const auto& [face, v] : face_vertex) {
      ++first_[face + 1];
      const CgalPoint& p = surface.point(CgalMesh::Vertex_index(v));
      positions_.emplace_back(p.x(), p.y(), p.z());
    }
    for (int face = 0; face < planar_.count; ++face) first_[face + 1] += first_[face];
  }

  // Whether the triangles on the two sides of halfedge h lie on one plane.
  bool SamePlaneAcross(const CgalMesh& surface, CgalMesh::Halfedge_index h) {
    const int fa = planar_.face_of[surface.face(h).idx()];
    const int fb = planar_.face_of[surface.face(surface.opposite(h)).idx()];
    if (fa == fb) return true;
    std::int8_t& same = same_across_[surface.edge(h).idx()];  // both ends of an edge ask
    if (same < 0) same = WithinTolOfPlane(fa, fb) && WithinTolOfPlane(fb, fa) ? 1 : 0;
    return same == 1;
  }

 private:
  // Whether every vertex of planar face `from` is within the tolerance of the plane of face
  // `to`; most pairs are not, and say so at one of their first vertices.
  bool WithinTolOfPlane(int from, int to) const {
    const auto& [normal, offset] = plane_[to];
    for (int i = first_[from]; i < first_[from + 1]; ++i) {
      if (std::abs(normal.dot(positions_[i]) - offset) > tol_) return false;
    }
    return true;
  }

  PlanarFaces planar_;
  double tol_;
  std::vector<std::pair<Vector3d, double>> plane_;  // by planar face
  std::vector<int> first_;  // planar face k's vertices: positions_[first_[k]..first_[k+1])
  std::vector<Vector3d> positions_;
  std::vector<std::int8_t> same_across_;  // by edge: -1 not judged yet, 0 no, 1 yes
};

// CornerFlags by planar faces: around each vertex, the neighbouring triangles of each edge
// that ends there (closed surface: consecutive triangles share one such edge).
std::vector<bool> CornerFlagsByPlanarFaces(const CgalMesh& surface, double tol) {
  PlanarFaceJudge judge(surface, tol);
  std::vector<bool> corner(surface.number_of_vertices(), false);
  for (CgalMesh::Vertex_index v : surface.vertices()) {
    int changes = 0;
    for (CgalMesh::Halfedge_index h : surface.halfedges_around_target(surface.halfedge(v))) {
      if (!judge.SamePlaneAcross(surface, h)) ++changes;
    }
    corner[v.idx()] = changes >= 3;
  }
  return corner;
}

// Which of the surface's vertices are corners: on three or more distinct planes, indexed by
// vertex. Planes closer than `tol` count as one, so float round-off on a flat or a straight
// edge makes no corner. With `planar_faces` neighbouring triangles are judged by their planar
// faces (PlanarFaceJudge), otherwise each by its own plane and corners (CGAL's surfaces, the
// rule before issue 18's quickhull, kept for the reference path).
std::vector<bool> CornerFlags(const CgalMesh& surface, double tol, bool planar_faces) {
  if (planar_faces) return CornerFlagsByPlanarFaces(surface, tol);
  std::vector<std::pair<Vector3d, double>> planes(surface.number_of_faces());
  for (CgalMesh::Face_index f : surface.faces()) planes[f.idx()] = PlaneOf(surface, f);
  std::vector<bool> corner(surface.number_of_vertices(), false);
  std::vector<CgalMesh::Face_index> faces;
  for (CgalMesh::Vertex_index v : surface.vertices()) {
    faces.clear();
    for (CgalMesh::Face_index f : surface.faces_around_target(surface.halfedge(v))) {
      if (f != CgalMesh::null_face()) faces.push_back(f);
    }
    int changes = 0;
    for (size_t i = 0; i < faces.size(); ++i) {
      const CgalMesh::Face_index a = faces[i], b = faces[(i + 1) % faces.size()];
      const bool same_plane = MaxDistance(surface, b, planes[a.idx()]) <= tol &&
                              MaxDistance(surface, a, planes[b.idx()]) <= tol;
      if (!same_plane) ++changes;
    }
    corner[v.idx()] = changes >= 3;
  }
  return corner;
}

// ---------------------------------------------------------------------------------------------
// Removing the few vertices that are not corners from a hull surface, without hulling the
// corners again (which costs as much as the first hull when nearly all points are corners).

using Halfedge = CgalMesh::Halfedge_index;

std::vector<Halfedge> FaceLoop(const CgalMesh& mesh, Halfedge h) {
  std::vector<Halfedge> loop;
  for (Halfedge g : mesh.halfedges_around_face(h)) loop.push_back(g);
  return loop;
}

// Whether the triangle a, b, c (outward) may be a hull face of the points `others`: none is
// outside its plane (exact predicates), and it has an area.
bool IsHullTriangle(const CgalPoint& a, const CgalPoint& b, const CgalPoint& c,
                    const std::vector<CgalPoint>& others) {
  if (CGAL::collinear(a, b, c)) return false;
  for (const CgalPoint& d : others) {
    if (CGAL::orientation(a, b, c, d) == CGAL::POSITIVE) return false;
  }
  return true;
}

// Triangulates the polygon face of `h` by cutting off ears that no corner of the polygon lies
// outside of; `made` gets the triangles. False when no such ear is left.
bool CutIntoHullTriangles(CgalMesh& mesh, Halfedge h, std::vector<CgalMesh::Face_index>& made) {
  for (;;) {
    const std::vector<Halfedge> loop = FaceLoop(mesh, h);  // loop[j] from corner j to j + 1
    const int k = static_cast<int>(loop.size());
    if (k == 3) {
      made.push_back(mesh.face(h));
      return true;
    }
    std::vector<CgalPoint> corner(k);
    for (int j = 0; j < k; ++j) corner[j] = mesh.point(mesh.source(loop[j]));
    int ear = -1;
    for (int i = 0; i < k && ear < 0; ++i) {
      if (IsHullTriangle(corner[(i + k - 1) % k], corner[i], corner[(i + 1) % k], corner)) ear = i;
    }
    if (ear < 0) return false;
    // The diagonal from corner ear + 1 to corner ear - 1 cuts off the ear, which keeps the
    // halfedges loop[ear - 1] and loop[ear].
    const Halfedge cut = CGAL::Euler::split_face(loop[ear], loop[(ear + k - 2) % k], mesh);
    made.push_back(mesh.face(loop[ear]));
    h = mesh.face(cut) == mesh.face(loop[ear]) ? mesh.opposite(cut) : cut;
  }
}

// Whether the surface is convex across every edge of `faces`: the far corner of each
// neighbouring triangle is not outside the face's plane.
bool LocallyConvex(const CgalMesh& mesh, const std::vector<CgalMesh::Face_index>& faces) {
  for (CgalMesh::Face_index f : faces) {
    const Halfedge h = mesh.halfedge(f);
    const CgalPoint& a = mesh.point(mesh.source(h));
    const CgalPoint& b = mesh.point(mesh.target(h));
    const CgalPoint& c = mesh.point(mesh.target(mesh.next(h)));
    if (CGAL::collinear(a, b, c)) return false;
    for (Halfedge g : mesh.halfedges_around_face(h)) {
      const CgalPoint& far = mesh.point(mesh.target(mesh.next(mesh.opposite(g))));
      if (CGAL::orientation(a, b, c, far) == CGAL::POSITIVE) return false;
    }
  }
  return true;
}

// Removes vertex v and fills its hole with hull triangles of its neighbours: on a convex
// surface whose vertices are all extreme, the faces that replace a removed vertex's star
// span its neighbours only. False when that fails the exact checks.
bool RemoveVertex(CgalMesh& mesh, CgalMesh::Vertex_index v) {
  constexpr std::size_t kMaxLink = 64;
  if (mesh.degree(v) > kMaxLink) return false;
  const Halfedge hole = CGAL::Euler::remove_center_vertex(mesh.halfedge(v), mesh);
  std::vector<CgalMesh::Face_index> made;
  return CutIntoHullTriangles(mesh, hole, made) && LocallyConvex(mesh, made);
}

// The surface without its vertices that are not corners, or false when the cheap local
// removal does not apply (too many of them, or a hole it cannot fill exactly).
bool RemoveNonCorners(CgalMesh& surface, const std::vector<bool>& corner) {
  std::vector<CgalMesh::Vertex_index> remove;
  for (CgalMesh::Vertex_index v : surface.vertices()) {
    if (!corner[v.idx()]) remove.push_back(v);
  }
  const std::size_t limit = std::max<std::size_t>(16, surface.number_of_vertices() / 32);
  if (remove.size() > limit || surface.number_of_vertices() - remove.size() < 8) return false;
  for (CgalMesh::Vertex_index v : remove) {
    if (!RemoveVertex(surface, v)) return false;
  }
  surface.collect_garbage();
  return true;
}

// The surface with its corners only: locally where few vertices are not corners, otherwise
// as the hull of the corners.
CgalMesh CornersOnly(HullSurface hull_surface, double tol, HullSurfaceOf hull_surface_of) {
  CgalMesh& surface = hull_surface.mesh;
  const std::vector<bool> corner = CornerFlags(surface, tol, hull_surface.planar_faces);
  const auto corner_count =
      static_cast<std::size_t>(std::count(corner.begin(), corner.end(), true));
  if (corner_count == surface.number_of_vertices()) return surface;
  std::vector<Vector3d> corners;
  for (CgalMesh::Vertex_index v : surface.vertices()) {
    if (!corner[v.idx()]) continue;
    const CgalPoint& p = surface.point(v);
    corners.emplace_back(p.x(), p.y(), p.z());
  }
  if (RemoveNonCorners(surface, corner)) return surface;
  return hull_surface_of(corners).mesh;
}

// Rotates a triangle so that its smallest index comes first (orientation kept).
Triangle Rotated(const Triangle& t) {
  const int k = t[0] < t[1] ? (t[0] < t[2] ? 0 : 2) : (t[1] < t[2] ? 1 : 2);
  return Triangle{t[k], t[(k + 1) % 3], t[(k + 2) % 3]};
}

// The hull as a canonical triangulation, independent of the order in which CGAL happened to
// build it (its quickhull keys sets by address): vertices sorted by coordinates, every exactly
// planar face fanned from its smallest vertex, triangles sorted.
ConvexHull Canonical(const CgalMesh& mesh) {
  ConvexHull hull;
  std::vector<int> order(mesh.number_of_vertices());
  std::vector<Vector3d> position(mesh.number_of_vertices());
  for (CgalMesh::Vertex_index v : mesh.vertices()) {
    const CgalPoint& p = mesh.point(v);
    position[v.idx()] = Vector3d(p.x(), p.y(), p.z());
  }
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return std::lexicographical_compare(position[a].data(), position[a].data() + 3,
                                        position[b].data(), position[b].data() + 3);
  });
  std::vector<int> rank(order.size());
  for (size_t i = 0; i < order.size(); ++i) {
    rank[order[i]] = static_cast<int>(i);
    hull.vertices.push_back(position[order[i]]);
  }
  const PlanarFaces planar = GroupPlanarFaces(mesh);
  const std::vector<int>& face_of = planar.face_of;
  const int face_count = planar.count;
  // Each face's boundary loop, fanned from its smallest vertex.
  std::vector<std::vector<std::pair<int, int>>> boundary(face_count);
  for (CgalMesh::Face_index f : mesh.faces()) {
    for (CgalMesh::Halfedge_index h : mesh.halfedges_around_face(mesh.halfedge(f))) {
      const CgalMesh::Face_index g = mesh.face(mesh.opposite(h));
      if (g != CgalMesh::null_face() && face_of[g.idx()] == face_of[f.idx()]) continue;
      boundary[face_of[f.idx()]].emplace_back(rank[mesh.source(h).idx()],
                                              rank[mesh.target(h).idx()]);
    }
  }
  std::vector<int> loop;
  for (auto& edges : boundary) {
    // Sorted by first vertex, each next edge is a binary search away (no map per face: most
    // faces of a scan's hull are single triangles), and the loop starts at its smallest vertex.
    std::sort(edges.begin(), edges.end());
    const auto next_of = [&edges](int v) {
      const auto it = std::lower_bound(edges.begin(), edges.end(), std::make_pair(v, INT_MIN));
      return it != edges.end() && it->first == v ? it->second : -1;
    };
    const int start = edges[0].first;
    loop.assign(1, start);
    for (int v = next_of(start); v != start && v >= 0 && loop.size() <= edges.size();
         v = next_of(v)) {
      loop.push_back(v);
    }
    for (size_t k = 1; k + 1 < loop.size(); ++k) {
      hull.triangles.push_back(Triangle{loop[0], loop[k], loop[k + 1]});
    }
  }
  for (Triangle& t : hull.triangles) t = Rotated(t);
  std::sort(hull.triangles.begin(), hull.triangles.end());
  return hull;
}

core::Status CheckFinite(std::span<const Vector3d> points) {
  for (const Vector3d& p : points) {
    if (!p.allFinite()) {
      return core::InvalidContentError("non_finite", "a point has a NaN or infinite coordinate");
    }
  }
  return core::OkStatus();
}

core::Result<ConvexHull> ConvexHullWith(std::span<const Vector3d> points,
                                        HullSurfaceOf hull_surface_of) {
  POSEDB_RETURN_IF_ERROR(CheckFinite(points));
  POSEDB_RETURN_IF_ERROR(CheckFullDimensional(points));
  Vector3d lo = points[0], hi = points[0];
  for (const Vector3d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }

  CgalMesh hull_mesh;
  try {
    // Triangulate the candidates' hull, keep its corners, and triangulate those alone: the
    // result has extreme points only, as qhull and the paper count hull vertices.
    const double extent = (hi - lo).norm();
    hull_mesh = CornersOnly(hull_surface_of(HullCandidates(points, extent)),
                            kCornerTolerance * extent, hull_surface_of);
  } catch (const std::exception& e) {
    return core::InternalError("convex_hull", std::string("CGAL hull failed: ") + e.what());
  }

  ConvexHull hull = Canonical(hull_mesh);
  // Hull vertices are exact copies of input points: map them back to the first such input,
  // with one pass over the input against a table of the (few) hull vertices.
  std::unordered_map<Vector3d, int, CoordinateHash> hull_index;
  hull_index.reserve(hull.vertices.size());
  for (size_t v = 0; v < hull.vertices.size(); ++v) {
    hull_index.emplace(hull.vertices[v], static_cast<int>(v));
  }
  hull.source_index.assign(hull.vertices.size(), -1);
  std::size_t found = 0;
  for (size_t i = 0; i < points.size() && found < hull.vertices.size(); ++i) {
    auto it = hull_index.find(points[i]);
    if (it != hull_index.end() && hull.source_index[it->second] < 0) {
      hull.source_index[it->second] = static_cast<int>(i);
      ++found;
    }
  }
  return hull;
}

}  // namespace

core::Result<ConvexHull> ConvexHullOf(std::span<const Vector3d> points) {
  return ConvexHullWith(points, OwnHullSurface);
}

namespace internal {
core::Result<ConvexHull> ConvexHullOfByCgal(std::span<const Vector3d> points) {
  return ConvexHullWith(points, CgalHullSurface);
}
core::Result<ConvexHull> ConvexHullOfByCgalWithPlanarFaces(std::span<const Vector3d> points) {
  return ConvexHullWith(points, CgalHullSurfaceByPlanarFaces);
}
}  // namespace internal

core::Result<std::vector<Triangle>> HullSurfaceTriangles(std::span<const Vector3d> points) {
  POSEDB_RETURN_IF_ERROR(CheckFinite(points));
  std::vector<Triangle> triangles;
  try {
    // Inserted in input order, each next to the last: the order a caller gives is kept, and
    // neighbouring points (the normals of neighbouring faces) are found quickly.
    IndexedTriangulation triangulation;
    IndexedTriangulation::Vertex_handle hint;
    for (size_t i = 0; i < points.size(); ++i) {
      const std::size_t before = triangulation.number_of_vertices();
      hint = triangulation.insert(CgalPoint(points[i].x(), points[i].y(), points[i].z()), hint);
      if (triangulation.number_of_vertices() > before) hint->info() = static_cast<int>(i);
    }
    if (triangulation.dimension() < 3) {
      return core::InvalidContentError("zero_volume", "the points span less than three dimensions");
    }
    // Each cell on the infinite vertex holds one hull triangle, opposite that vertex; this
    // vertex order is the one CGAL's convex_hull_3_to_face_graph gives, outward.
    std::vector<IndexedTriangulation::Cell_handle> cells;
    triangulation.incident_cells(triangulation.infinite_vertex(), std::back_inserter(cells));
    triangles.reserve(cells.size());
    for (const IndexedTriangulation::Cell_handle& cell : cells) {
      const int infinite = cell->index(triangulation.infinite_vertex());
      Triangle t;
      for (int k = 0; k < 3; ++k) {
        t[k] = cell->vertex(IndexedTriangulation::vertex_triple_index(infinite, k))->info();
      }
      triangles.push_back(t);
    }
  } catch (const std::exception& e) {
    return core::InternalError("convex_hull",
                               std::string("CGAL triangulation failed: ") + e.what());
  }
  return triangles;
}

}  // namespace posedb::geometry
