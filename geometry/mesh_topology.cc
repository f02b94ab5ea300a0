#include "geometry/mesh_topology.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <optional>
#include <span>
#include <utility>

#include <Eigen/Geometry>

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;

// ---------------------------------------------------------------------------------------------
// Welding: an open-addressing hash table keyed by the bits of the three coordinates.

std::uint64_t CoordinateBits(double value) { return std::bit_cast<std::uint64_t>(value); }

// splitmix64's finaliser: every input bit affects every output bit.
std::uint64_t Mix(std::uint64_t x) {
  x ^= x >> 30;
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 27;
  x *= 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// The three products are independent (no chain of three finalisers), and the finaliser
// spreads their sum over the top bits that pick the slot.
std::uint64_t PositionHash(const Vector3d& p) {
  return Mix(CoordinateBits(p.x()) * 0x9E3779B97F4A7C15ull +
             CoordinateBits(p.y()) * 0xC2B2AE3D27D4EB4Full +
             CoordinateBits(p.z()) * 0x165667B19E3779F9ull);
}

bool SameBits(const Vector3d& a, const Vector3d& b) {
  return CoordinateBits(a.x()) == CoordinateBits(b.x()) &&
         CoordinateBits(a.y()) == CoordinateBits(b.y()) &&
         CoordinateBits(a.z()) == CoordinateBits(b.z());
}

// ---------------------------------------------------------------------------------------------
// Edges: every triangle side, bucketed by its lower vertex (counting sort, O(n)); ForEachEdge
// sorts each bucket by the higher vertex as it visits it, so that the uses of one undirected
// edge are adjacent.

struct EdgeUse {
  int hi;       // the edge's higher vertex index
  int tri_dir;  // triangle index * 2 + 1 when the triangle traverses it from lower to higher
  int triangle() const { return tri_dir >> 1; }
  bool forward() const { return (tri_dir & 1) != 0; }
};

struct EdgeBuckets {
  std::vector<int> start;  // uses of edges with lower vertex v: [start[v], start[v + 1])
  std::vector<EdgeUse> uses;
};

EdgeBuckets BucketEdges(const TriangleMesh& mesh) {
  const int n = static_cast<int>(mesh.vertices.size());
  const int m = static_cast<int>(mesh.triangles.size());
  EdgeBuckets buckets;
  // Counts per lower vertex, then their running sums; filling backwards leaves each start.
  buckets.start.assign(n + 1, 0);
  for (const Triangle& t : mesh.triangles) {
    ++buckets.start[std::min(t[0], t[1])];
    ++buckets.start[std::min(t[1], t[2])];
    ++buckets.start[std::min(t[2], t[0])];
  }
  std::partial_sum(buckets.start.begin(), buckets.start.end() - 1, buckets.start.begin());
  buckets.start[n] = 3 * m;
  buckets.uses.resize(3 * static_cast<std::size_t>(m));
  for (int ti = 0; ti < m; ++ti) {
    const Triangle& t = mesh.triangles[ti];
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[k == 2 ? 0 : k + 1];
      const int lo = a < b ? a : b;
      buckets.uses[--buckets.start[lo]] = EdgeUse{a < b ? b : a, 2 * ti + (a < b ? 1 : 0)};
    }
  }
  return buckets;
}

// Sorts one bucket by the higher vertex, so that the uses of one edge are adjacent. Buckets
// hold a handful of uses each: insertion sort, std::sort for the rare large fan.
void SortBucket(EdgeUse* first, EdgeUse* last) {
  if (last - first > 32) {
    std::sort(first, last, [](const EdgeUse& x, const EdgeUse& y) { return x.hi < y.hi; });
    return;
  }
  for (EdgeUse* i = first + 1; i < last; ++i) {
    const EdgeUse key = *i;
    EdgeUse* j = i;
    for (; j > first && (j - 1)->hi > key.hi; --j) *j = *(j - 1);
    *j = key;
  }
}

// Calls visit(first, count) once per undirected edge with the `count` uses starting at `first`.
// Each bucket is sorted just before its visit, while it is in the cache (one pass, not two).
template <typename Visit>
void ForEachEdge(EdgeBuckets buckets, Visit visit) {
  const int n = static_cast<int>(buckets.start.size()) - 1;
  EdgeUse* uses = buckets.uses.data();
  for (int v = 0; v < n; ++v) {
    int i = buckets.start[v];
    const int end = buckets.start[v + 1];
    SortBucket(uses + i, uses + end);
    while (i < end) {
      int j = i + 1;
      while (j < end && uses[j].hi == uses[i].hi) ++j;
      visit(uses + i, j - i);
      i = j;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Connected components by union-find.

class DisjointSets {
 public:
  explicit DisjointSets(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void Union(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<int> parent_;
};

int CountBodies(const TriangleMesh& mesh) {
  DisjointSets sets(static_cast<int>(mesh.vertices.size()));
  for (const Triangle& t : mesh.triangles) {
    sets.Union(t[0], t[1]);
    sets.Union(t[1], t[2]);
  }
  std::vector<char> is_root(mesh.vertices.size(), 0);
  int bodies = 0;
  for (const Triangle& t : mesh.triangles) {
    const int root = sets.Find(t[0]);
    if (!is_root[root]) {
      is_root[root] = 1;
      ++bodies;
    }
  }
  return bodies;
}

// ---------------------------------------------------------------------------------------------
// Geometry helpers.

struct Box3 {
  Vector3d lo = Vector3d::Constant(INFINITY);
  Vector3d hi = Vector3d::Constant(-INFINITY);
  void Extend(const Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  bool Contains(const Box3& other) const {
    return (lo.array() <= other.lo.array()).all() && (other.hi.array() <= hi.array()).all();
  }
  Vector3d Centre() const { return 0.5 * (lo + hi); }
  double Diagonal() const { return (hi - lo).norm(); }
};

Box3 BoundsOf(const TriangleMesh& mesh) {
  Box3 box;
  for (const Vector3d& p : mesh.vertices) box.Extend(p);
  return box;
}

// Six times the signed volume of the tetrahedron (origin, triangle), origin at `o`.
double TripleProduct(const TriangleMesh& mesh, const Triangle& t, const Vector3d& o) {
  const Vector3d a = mesh.vertices[t[0]] - o, b = mesh.vertices[t[1]] - o,
                 c = mesh.vertices[t[2]] - o;
  return a.dot(b.cross(c));
}

Triangle Reversed(const Triangle& t) { return Triangle{t[0], t[2], t[1]}; }

// Whether the ray p + s * d (s > 0) crosses triangle t (Moller-Trumbore, 1997).
bool RayCrosses(const Vector3d& p, const Vector3d& d, const Vector3d& a, const Vector3d& b,
                const Vector3d& c) {
  const Vector3d e1 = b - a, e2 = c - a;
  const Vector3d q = d.cross(e2);
  const double det = e1.dot(q);
  if (det == 0) return false;
  const double inv = 1.0 / det;
  const Vector3d s = p - a;
  const double u = s.dot(q) * inv;
  if (u < 0 || u > 1) return false;
  const Vector3d r = s.cross(e1);
  const double v = d.dot(r) * inv;
  if (v < 0 || u + v > 1) return false;
  return e2.dot(r) * inv > 0;
}

// ---------------------------------------------------------------------------------------------
// Shells for OrientOutward.

// Per triangle, its neighbours across manifold edges, each as u * 2 + 1 when the two traverse
// the shared edge in the same direction (so one of them must flip), u * 2 otherwise; -1: no
// manifold neighbour. One packed array rather than two: the BFS reads both together.
struct Adjacency {
  std::vector<std::array<int, 3>> link;
  std::vector<char> has_bad_edge;  // the triangle touches a boundary or non-manifold edge
};

int LinkedTriangle(int link) { return link >> 1; }
bool SameDirection(int link) { return (link & 1) != 0; }

// Edges by use: once (boundary), more than twice (non-manifold), twice in the same direction.
struct EdgeCounts {
  int boundary = 0;
  int nonmanifold = 0;
  int misoriented = 0;
};

// The adjacency, and the edge counts on the way (one pass over the edges).
Adjacency ManifoldAdjacency(const TriangleMesh& mesh, EdgeBuckets buckets, EdgeCounts& counts) {
  const std::size_t m = mesh.triangles.size();
  Adjacency adj;
  // All bits set is -1 in every slot: a memset, not a loop of three stores per triangle.
  adj.link.resize(m);
  std::memset(adj.link.data(), 0xFF, m * sizeof(adj.link[0]));
  adj.has_bad_edge.assign(m, 0);
  std::vector<std::uint8_t> filled(m, 0);
  ForEachEdge(std::move(buckets), [&](const EdgeUse* uses, int count) {
    if (count != 2) {
      ++(count == 1 ? counts.boundary : counts.nonmanifold);
      for (int i = 0; i < count; ++i) adj.has_bad_edge[uses[i].triangle()] = 1;
      return;
    }
    const int a = uses[0].triangle(), b = uses[1].triangle();
    const int same = uses[0].forward() == uses[1].forward() ? 1 : 0;
    counts.misoriented += same;
    if (filled[a] == 3 || filled[b] == 3) return;  // only with repeated edges in one triangle
    adj.link[a][filled[a]++] = 2 * b + same;
    adj.link[b][filled[b]++] = 2 * a + same;
  });
  return adj;
}

// Misoriented edges once the triangles marked in `flip` are reversed.
int MisorientedAfter(const Adjacency& adj, const std::vector<char>& flip) {
  int misoriented = 0;
  for (std::size_t t = 0; t < adj.link.size(); ++t) {
    for (const int link : adj.link[t]) {
      const int u = LinkedTriangle(link);
      if (u <= static_cast<int>(t)) continue;  // each pair once (and -1, no neighbour)
      if (SameDirection(link) != (flip[t] != flip[u])) ++misoriented;
    }
  }
  return misoriented;
}

// Edge-connected patches of triangles, each a range of one breadth-first order (no vector
// per shell: the queue of the search is that order).
struct Shell {
  int begin = 0, end = 0;  // its triangles: order[begin, end)
  bool closed = true;      // every edge of its triangles is used exactly twice
  bool orientable = true;  // the BFS found no contradiction
  Box3 box;
};

struct Shells {
  std::vector<Shell> shells;
  std::vector<int> order;     // triangles, shell by shell, each in breadth-first order
  std::vector<int> shell_of;  // per triangle
  int bodies = 0;             // triangles sharing a vertex, as AnalyzeTopology counts them
  std::span<const int> TrianglesOf(const Shell& shell) const {
    return std::span<const int>(order).subspan(shell.begin, shell.end - shell.begin);
  }
};

// Breadth-first search over manifold edges: one shell per edge-connected patch, with the flips
// that make it consistent (relative to its first triangle).
Shells ConsistentShells(const TriangleMesh& mesh, const Adjacency& adj, std::vector<char>& flip) {
  const int m = static_cast<int>(mesh.triangles.size());
  Shells out;
  out.shell_of.assign(m, -1);
  out.order.resize(m);
  int tail = 0;  // order[0, tail): triangles reached so far
  for (int seed = 0; seed < m; ++seed) {
    if (out.shell_of[seed] >= 0) continue;
    const int id = static_cast<int>(out.shells.size());
    Shell& shell = out.shells.emplace_back();
    shell.begin = tail;
    out.shell_of[seed] = id;
    flip[seed] = 0;
    out.order[tail++] = seed;
    for (int head = shell.begin; head < tail; ++head) {
      const int t = out.order[head];
      if (adj.has_bad_edge[t]) shell.closed = false;
      for (const int link : adj.link[t]) {
        if (link < 0) continue;
        const int u = LinkedTriangle(link);
        const char want = static_cast<char>(flip[t] ^ (SameDirection(link) ? 1 : 0));
        if (out.shell_of[u] < 0) {
          out.shell_of[u] = id;
          flip[u] = want;
          out.order[tail++] = u;
        } else if (flip[u] != want) {
          shell.orientable = false;
        }
      }
    }
    shell.end = tail;
  }
  return out;
}

// Each shell's bounding box, and the bodies: shells that share a vertex are one body. One
// pass over the corners, a vertex's box update only where the shell changes (most corners
// repeat a vertex of the same shell), a union-find over shells rather than over vertices.
void BoxesAndBodies(const TriangleMesh& mesh, Shells& out) {
  DisjointSets bodies(static_cast<int>(out.shells.size()));
  std::vector<int> last_shell(mesh.vertices.size(), -1);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const int s = out.shell_of[t];
    for (const int v : mesh.triangles[t]) {
      const int previous = last_shell[v];
      if (previous == s) continue;
      if (previous >= 0) bodies.Union(previous, s);
      last_shell[v] = s;
      out.shells[s].box.Extend(mesh.vertices[v]);
    }
  }
  out.bodies = 0;
  for (int s = 0; s < static_cast<int>(out.shells.size()); ++s) {
    if (bodies.Find(s) == s) ++out.bodies;
  }
}

// Whether point p lies inside the closed shell (ray parity, majority of three skew rays).
bool InsideShell(const TriangleMesh& mesh, std::span<const int> shell, const Vector3d& p) {
  static const std::array<Vector3d, 3> kDirections = {
      Vector3d(0.5773502691896257, 0.5780125657512463, 0.5766876081437651).normalized(),
      Vector3d(-0.7071067811865476, 0.0003141592653589, 0.7071067811865475).normalized(),
      Vector3d(0.0002718281828459, -0.8660254037844386, -0.5).normalized()};
  int inside_votes = 0;
  for (const Vector3d& d : kDirections) {
    int crossings = 0;
    for (int t : shell) {
      const Triangle& tri = mesh.triangles[t];
      if (RayCrosses(p, d, mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]])) {
        ++crossings;
      }
    }
    inside_votes += crossings % 2;
  }
  return inside_votes >= 2;
}

// A point on the shell: the centroid of its largest triangle (the first of equal ones).
Vector3d ProbeOf(const TriangleMesh& mesh, std::span<const int> shell) {
  double largest = -1;
  Vector3d probe = Vector3d::Zero();
  for (int t : shell) {
    const Triangle& tri = mesh.triangles[t];
    const Vector3d &a = mesh.vertices[tri[0]], &b = mesh.vertices[tri[1]],
                   &c = mesh.vertices[tri[2]];
    const double area2 = (b - a).cross(c - a).squaredNorm();
    if (area2 > largest) {
      largest = area2;
      probe = (a + b + c) / 3.0;
    }
  }
  return probe;
}

}  // namespace

PositionWelder::PositionWelder(std::size_t expected_positions) {
  std::size_t capacity = 64;
  while (capacity < 2 * expected_positions) capacity <<= 1;
  positions_.reserve(expected_positions);
  Rehash(capacity);
}

int PositionWelder::Add(const Vector3d& p) {
  // Adding +0.0 turns -0.0 into +0.0, so both weld; every other value keeps its bits.
  const Vector3d key(p.x() + 0.0, p.y() + 0.0, p.z() + 0.0);
  const std::uint64_t hash = PositionHash(key);
  const auto tag = static_cast<std::uint32_t>(hash);
  std::size_t s = hash >> shift_;
  for (; slots_[s] >= 0; s = (s + 1) & mask_) {
    if (tags_[s] == tag && SameBits(positions_[slots_[s]], key)) return slots_[s];
  }
  const int index = static_cast<int>(positions_.size());
  positions_.push_back(key);
  slots_[s] = index;
  tags_[s] = tag;
  // Doubled at half load: short probes, and a table small enough for the cache.
  if (2 * positions_.size() > slots_.size()) Rehash(2 * slots_.size());
  return index;
}

std::vector<Vector3d> PositionWelder::TakePositions() {
  std::vector<Vector3d> out = std::move(positions_);
  positions_.clear();
  Rehash(64);
  return out;
}

void PositionWelder::Rehash(std::size_t capacity) {
  slots_.assign(capacity, -1);
  tags_.assign(capacity, 0);
  mask_ = capacity - 1;
  shift_ = 64 - std::countr_zero(capacity);
  for (int i = 0; i < static_cast<int>(positions_.size()); ++i) {
    const std::uint64_t hash = PositionHash(positions_[i]);
    std::size_t s = hash >> shift_;
    while (slots_[s] >= 0) s = (s + 1) & mask_;
    slots_[s] = i;
    tags_[s] = static_cast<std::uint32_t>(hash);
  }
}

TriangleMesh WithoutUnusedVertices(TriangleMesh mesh) {
  std::vector<int> compact(mesh.vertices.size(), -1);
  for (const Triangle& t : mesh.triangles) {
    for (int v : t) compact[v] = 0;
  }
  int next = 0;
  for (int& c : compact) {
    if (c == 0) c = next++;
  }
  if (next == static_cast<int>(mesh.vertices.size())) return mesh;
  for (std::size_t v = 0; v < compact.size(); ++v) {
    if (compact[v] >= 0) mesh.vertices[compact[v]] = mesh.vertices[v];
  }
  mesh.vertices.resize(next);
  for (Triangle& t : mesh.triangles) {
    for (int& v : t) v = compact[v];
  }
  return mesh;
}

TriangleMesh WeldVertices(const TriangleMesh& mesh, int* dropped_triangles) {
  PositionWelder welder(mesh.vertices.size() / 4);
  std::vector<int> remap(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) remap[i] = welder.Add(mesh.vertices[i]);

  // Remap triangles; drop those that now repeat a vertex (or pointed outside the array).
  const int n = static_cast<int>(mesh.vertices.size());
  TriangleMesh welded;
  welded.triangles.reserve(mesh.triangles.size());
  int dropped = 0;
  for (const Triangle& t : mesh.triangles) {
    if (t[0] < 0 || t[0] >= n || t[1] < 0 || t[1] >= n || t[2] < 0 || t[2] >= n) {
      ++dropped;
      continue;
    }
    const Triangle w = {remap[t[0]], remap[t[1]], remap[t[2]]};
    if (w[0] == w[1] || w[1] == w[2] || w[2] == w[0]) {
      ++dropped;
      continue;
    }
    welded.triangles.push_back(w);
  }
  welded.vertices = welder.TakePositions();
  if (dropped_triangles != nullptr) *dropped_triangles = dropped;
  return WithoutUnusedVertices(std::move(welded));
}

double SignedVolume(const TriangleMesh& mesh) {
  if (mesh.triangles.empty()) return 0;
  // Relative to the box centre: large coordinates would otherwise cancel.
  const Vector3d origin = BoundsOf(mesh).Centre();
  double sum = 0;
  for (const Triangle& t : mesh.triangles) sum += TripleProduct(mesh, t, origin);
  return sum / 6.0;
}

namespace {

// The flips per triangle that orient closed shells outward, and the shells they came from.
struct Orientation {
  std::vector<char> flip;
  Shells shells;
  bool every_shell_oriented = true;  // each shell closed and orientable, so none misoriented
};

// How many of the larger shells contain this one (an odd count: it bounds a void).
int NestingDepth(const TriangleMesh& mesh, const Shells& shells, const std::vector<int>& larger,
                 const Shell& shell) {
  int depth = 0;
  std::optional<Vector3d> probe;  // only where some box contains this shell's: rare
  for (const int j : larger) {
    const Shell& outer = shells.shells[j];
    if (!outer.box.Contains(shell.box)) continue;
    if (!probe) probe = ProbeOf(mesh, shells.TrianglesOf(shell));
    if (InsideShell(mesh, shells.TrianglesOf(outer), *probe)) ++depth;
  }
  return depth;
}

// Orients closed shells (OrientOutward's work).
Orientation OutwardFlips(TriangleMesh& mesh, const Adjacency& adj) {
  const int m = static_cast<int>(mesh.triangles.size());
  Orientation out;
  out.flip.assign(m, 0);
  if (m == 0) return out;
  out.shells = ConsistentShells(mesh, adj, out.flip);
  BoxesAndBodies(mesh, out.shells);
  std::vector<char>& flip = out.flip;

  // Make each orientable closed shell consistent; the others keep the file's winding.
  std::vector<int> candidates;
  for (int s = 0; s < static_cast<int>(out.shells.shells.size()); ++s) {
    const Shell& shell = out.shells.shells[s];
    if (!shell.closed || !shell.orientable) {
      for (int t : out.shells.TrianglesOf(shell)) flip[t] = 0;
      out.every_shell_oriented = false;
      continue;
    }
    for (int t : out.shells.TrianglesOf(shell)) {
      if (flip[t]) mesh.triangles[t] = Reversed(mesh.triangles[t]);
    }
    candidates.push_back(s);
  }

  // Larger boxes first, so that only earlier shells can contain a later one.
  const auto& shells = out.shells.shells;
  std::sort(candidates.begin(), candidates.end(),
            [&](int a, int b) { return shells[a].box.Diagonal() > shells[b].box.Diagonal(); });
  std::vector<int> larger;
  for (const int s : candidates) {
    const Shell& shell = shells[s];
    const int depth = NestingDepth(mesh, out.shells, larger, shell);
    larger.push_back(s);
    const Vector3d origin = shell.box.Centre();
    double volume6 = 0;
    for (int t : out.shells.TrianglesOf(shell)) {
      volume6 += TripleProduct(mesh, mesh.triangles[t], origin);
    }
    const double diagonal = shell.box.Diagonal();
    // A shell without volume (a two-sided sheet) has no inside to point away from.
    if (std::abs(volume6) <= 6e-12 * diagonal * diagonal * diagonal) continue;
    const bool want_positive = depth % 2 == 0;
    if ((volume6 > 0) == want_positive) continue;
    for (int t : out.shells.TrianglesOf(shell)) {
      mesh.triangles[t] = Reversed(mesh.triangles[t]);
      flip[t] ^= 1;
    }
  }
  return out;
}

// The report from the edge counts and the bodies: adds zero-area triangles, volume and the
// flags.
MeshReport Summarize(const TriangleMesh& mesh, const EdgeCounts& counts, int bodies) {
  MeshReport report;
  report.vertices = static_cast<int>(mesh.vertices.size());
  report.triangles = static_cast<int>(mesh.triangles.size());
  report.boundary_edges = counts.boundary;
  report.nonmanifold_edges = counts.nonmanifold;
  report.misoriented_edges = counts.misoriented;
  // One cross product per triangle serves both: (a - o) . ((b - a) x (c - a)) is six times
  // the signed volume of the tetrahedron (o, a, b, c).
  const Vector3d origin = mesh.triangles.empty() ? Vector3d::Zero() : BoundsOf(mesh).Centre();
  double volume6 = 0;
  for (const Triangle& t : mesh.triangles) {
    const Vector3d& a = mesh.vertices[t[0]];
    const Vector3d n = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
    if (n.squaredNorm() == 0) ++report.degenerate_triangles;
    volume6 += (a - origin).dot(n);
  }
  report.bodies = bodies;
  report.closed =
      !mesh.triangles.empty() && report.boundary_edges == 0 && report.nonmanifold_edges == 0;
  report.oriented = report.closed && report.misoriented_edges == 0 && volume6 > 0;
  report.watertight = report.closed && report.oriented;
  return report;
}

}  // namespace

MeshReport AnalyzeTopology(const TriangleMesh& mesh) {
  EdgeCounts counts;
  ForEachEdge(BucketEdges(mesh), [&](const EdgeUse* uses, int count) {
    if (count == 1) {
      ++counts.boundary;
    } else if (count > 2) {
      ++counts.nonmanifold;
    } else if (uses[0].forward() == uses[1].forward()) {
      ++counts.misoriented;
    }
  });
  return Summarize(mesh, counts, CountBodies(mesh));
}

int OrientOutward(TriangleMesh& mesh) {
  EdgeCounts counts;
  const Orientation oriented =
      OutwardFlips(mesh, ManifoldAdjacency(mesh, BucketEdges(mesh), counts));
  return static_cast<int>(std::count(oriented.flip.begin(), oriented.flip.end(), 1));
}

MeshReport OrientOutwardAndAnalyze(TriangleMesh& mesh) {
  EdgeCounts counts;
  const Adjacency adj = ManifoldAdjacency(mesh, BucketEdges(mesh), counts);
  const Orientation oriented = OutwardFlips(mesh, adj);
  // Within an oriented shell every manifold pair agrees by construction (the search checked
  // each one), so only shells left as the file had them can keep misoriented edges.
  counts.misoriented = oriented.every_shell_oriented ? 0 : MisorientedAfter(adj, oriented.flip);
  MeshReport report = Summarize(mesh, counts, oriented.shells.bodies);
  report.flipped_triangles =
      static_cast<int>(std::count(oriented.flip.begin(), oriented.flip.end(), 1));
  return report;
}

}  // namespace posedb::geometry
