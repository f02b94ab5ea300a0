// The only file that includes CGAL (docs/STYLE.md rule 3): CGAL's Convex_hull_3 is
// GPL-3.0-or-later.
#include "geometry/convex_hull.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstring>
#include <numeric>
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

// The hull surface of `points`, triangulated, possibly with points inside its faces and edges:
// quickhull in general, a 3D triangulation where quickhull would degrade.
CgalMesh HullSurface(const std::vector<Vector3d>& points) {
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
  return surface;
}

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

// Which of the surface's vertices are corners: on three or more distinct planes, indexed by
// vertex. Planes closer than `tol` count as one, so float round-off on a flat or a straight
// edge makes no corner.
std::vector<bool> CornerFlags(const CgalMesh& surface, double tol) {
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
CgalMesh CornersOnly(CgalMesh surface, double tol) {
  const std::vector<bool> corner = CornerFlags(surface, tol);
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
  return HullSurface(corners);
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
  // Group triangles into exactly planar faces over shared edges.
  std::vector<int> face_of(mesh.number_of_faces(), -1);
  int face_count = 0;
  for (CgalMesh::Face_index seed : mesh.faces()) {
    if (face_of[seed.idx()] >= 0) continue;
    const CgalMesh::Halfedge_index h0 = mesh.halfedge(seed);
    const CgalPoint& a = mesh.point(mesh.source(h0));
    const CgalPoint& b = mesh.point(mesh.target(h0));
    const CgalPoint& c = mesh.point(mesh.target(mesh.next(h0)));
    std::vector<CgalMesh::Face_index> stack{seed};
    face_of[seed.idx()] = face_count;
    while (!stack.empty()) {
      const CgalMesh::Face_index f = stack.back();
      stack.pop_back();
      for (CgalMesh::Halfedge_index h : mesh.halfedges_around_face(mesh.halfedge(f))) {
        const CgalMesh::Face_index g = mesh.face(mesh.opposite(h));
        if (g == CgalMesh::null_face() || face_of[g.idx()] >= 0) continue;
        const CgalPoint& far = mesh.point(mesh.target(mesh.next(mesh.opposite(h))));
        if (!CGAL::coplanar(a, b, c, far)) continue;
        face_of[g.idx()] = face_count;
        stack.push_back(g);
      }
    }
    ++face_count;
  }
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

}  // namespace

core::Result<ConvexHull> ConvexHullOf(std::span<const Vector3d> points) {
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
    hull_mesh = CornersOnly(HullSurface(HullCandidates(points, extent)), kCornerTolerance * extent);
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
