#include "tests/support/shapes.h"

#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <stdexcept>
#include <tuple>

#include "geometry/mesh_topology.h"

namespace posedb::testing {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using geometry::Triangle;
using geometry::TriangleMesh;

int AddVertex(TriangleMesh& mesh, const Vector3d& p) {
  mesh.vertices.push_back(p);
  return static_cast<int>(mesh.vertices.size()) - 1;
}

// Adds triangle (a, b, c), reversing it when its normal points against `outward`.
void AddTriangle(TriangleMesh& mesh, int a, int b, int c, const Vector3d& outward) {
  const Vector3d n =
      (mesh.vertices[b] - mesh.vertices[a]).cross(mesh.vertices[c] - mesh.vertices[a]);
  if (n.dot(outward) < 0) std::swap(b, c);
  mesh.triangles.push_back(Triangle{a, b, c});
}

void AddQuad(TriangleMesh& mesh, int a, int b, int c, int d, const Vector3d& outward) {
  AddTriangle(mesh, a, b, c, outward);
  AddTriangle(mesh, a, c, d, outward);
}

double Cross2(const Vector2d& a, const Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

bool InsideTriangle2(const Vector2d& p, const Vector2d& a, const Vector2d& b, const Vector2d& c) {
  return Cross2(b - a, p - a) > 0 && Cross2(c - b, p - b) > 0 && Cross2(a - c, p - c) > 0;
}

// Ear clipping of a simple counter-clockwise polygon; returns index triples.
std::vector<std::array<int, 3>> EarClip(const std::vector<Vector2d>& polygon) {
  std::vector<int> remaining(polygon.size());
  for (size_t i = 0; i < polygon.size(); ++i) remaining[i] = static_cast<int>(i);
  std::vector<std::array<int, 3>> ears;
  while (remaining.size() > 3) {
    bool clipped = false;
    const size_t n = remaining.size();
    for (size_t i = 0; i < n && !clipped; ++i) {
      const int ia = remaining[(i + n - 1) % n], ib = remaining[i], ic = remaining[(i + 1) % n];
      const Vector2d &a = polygon[ia], &b = polygon[ib], &c = polygon[ic];
      if (Cross2(b - a, c - b) <= 0) continue;  // reflex corner
      bool empty = true;
      for (int other : remaining) {
        if (other == ia || other == ib || other == ic) continue;
        if (InsideTriangle2(polygon[other], a, b, c)) empty = false;
      }
      if (!empty) continue;
      ears.push_back({ia, ib, ic});
      remaining.erase(remaining.begin() + static_cast<long>(i));
      clipped = true;
    }
    if (!clipped) throw std::runtime_error("EarClip: polygon is not simple and CCW");
  }
  ears.push_back({remaining[0], remaining[1], remaining[2]});
  return ears;
}

}  // namespace

TriangleMesh Box(double sx, double sy, double sz) {
  TriangleMesh mesh;
  for (int i = 0; i < 8; ++i) {
    AddVertex(mesh, Vector3d((i & 1) ? sx : 0, (i & 2) ? sy : 0, (i & 4) ? sz : 0));
  }
  const Vector3d centre(sx / 2, sy / 2, sz / 2);
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    const Vector3d mid =
        (mesh.vertices[f[0]] + mesh.vertices[f[1]] + mesh.vertices[f[2]] + mesh.vertices[f[3]]) / 4;
    AddQuad(mesh, f[0], f[1], f[2], f[3], mid - centre);
  }
  return mesh;
}

TriangleMesh RegularTetrahedron(double edge) {
  TriangleMesh mesh;
  const double s = edge / (2 * std::sqrt(2.0));
  AddVertex(mesh, Vector3d(s, s, s));
  AddVertex(mesh, Vector3d(s, -s, -s));
  AddVertex(mesh, Vector3d(-s, s, -s));
  AddVertex(mesh, Vector3d(-s, -s, s));
  const int faces[4][3] = {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}};
  for (const auto& f : faces) {
    const Vector3d mid = (mesh.vertices[f[0]] + mesh.vertices[f[1]] + mesh.vertices[f[2]]) / 3;
    AddTriangle(mesh, f[0], f[1], f[2], mid);
  }
  return mesh;
}

TriangleMesh Cylinder(double radius, double height, int segments) {
  TriangleMesh mesh;
  const int bottom_centre = AddVertex(mesh, Vector3d(0, 0, 0));
  const int top_centre = AddVertex(mesh, Vector3d(0, 0, height));
  std::vector<int> bottom(segments), top(segments);
  for (int i = 0; i < segments; ++i) {
    const double angle = 2 * std::numbers::pi * i / segments;
    const Vector3d p(radius * std::cos(angle), radius * std::sin(angle), 0);
    bottom[i] = AddVertex(mesh, p);
    top[i] = AddVertex(mesh, p + Vector3d(0, 0, height));
  }
  for (int i = 0; i < segments; ++i) {
    const int j = (i + 1) % segments;
    AddTriangle(mesh, bottom_centre, bottom[i], bottom[j], Vector3d(0, 0, -1));
    AddTriangle(mesh, top_centre, top[i], top[j], Vector3d(0, 0, 1));
    const Vector3d radial = (mesh.vertices[bottom[i]] + mesh.vertices[bottom[j]]).normalized();
    AddQuad(mesh, bottom[i], bottom[j], top[j], top[i], radial);
  }
  return mesh;
}

TriangleMesh ExtrudedProfile(const std::vector<Vector2d>& profile_yz, double length) {
  TriangleMesh mesh;
  const int n = static_cast<int>(profile_yz.size());
  std::vector<int> near(n), far(n);
  for (int i = 0; i < n; ++i) {
    near[i] = AddVertex(mesh, Vector3d(0, profile_yz[i].x(), profile_yz[i].y()));
    far[i] = AddVertex(mesh, Vector3d(length, profile_yz[i].x(), profile_yz[i].y()));
  }
  for (const auto& ear : EarClip(profile_yz)) {
    AddTriangle(mesh, far[ear[0]], far[ear[1]], far[ear[2]], Vector3d(1, 0, 0));
    AddTriangle(mesh, near[ear[0]], near[ear[1]], near[ear[2]], Vector3d(-1, 0, 0));
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const Vector2d d = profile_yz[j] - profile_yz[i];
    AddQuad(mesh, near[i], near[j], far[j], far[i], Vector3d(0, d.y(), -d.x()));
  }
  return mesh;
}

TriangleMesh LBracket(double leg_y, double leg_z, double thickness, double width) {
  const double t = thickness;
  return ExtrudedProfile({Vector2d(0, 0), Vector2d(leg_y, 0), Vector2d(leg_y, t), Vector2d(t, t),
                          Vector2d(t, leg_z), Vector2d(0, leg_z)},
                         width);
}

TriangleMesh HexNut(double across_flats, double thickness, double bore_diameter,
                    int bore_segments) {
  if (bore_segments % 6 != 0) throw std::invalid_argument("bore_segments must be a multiple of 6");
  TriangleMesh mesh;
  const double apothem = across_flats / 2;
  const double deg = std::numbers::pi / 180;
  const int n = bore_segments;
  std::vector<int> inner_bottom(n), inner_top(n), outer_bottom(n), outer_top(n);
  for (int i = 0; i < n; ++i) {
    const double angle = 2 * std::numbers::pi * i / n;
    const double sector_normal = (std::floor(angle / (60 * deg)) * 60 + 30) * deg;
    const double outer_radius = apothem / std::cos(angle - sector_normal);
    const Vector3d dir(std::cos(angle), std::sin(angle), 0);
    const Vector3d up(0, 0, thickness);
    inner_bottom[i] = AddVertex(mesh, dir * bore_diameter / 2);
    inner_top[i] = AddVertex(mesh, dir * bore_diameter / 2 + up);
    outer_bottom[i] = AddVertex(mesh, dir * outer_radius);
    outer_top[i] = AddVertex(mesh, dir * outer_radius + up);
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const Vector3d radial =
        (mesh.vertices[outer_bottom[i]] + mesh.vertices[outer_bottom[j]]).normalized();
    AddQuad(mesh, inner_top[i], outer_top[i], outer_top[j], inner_top[j], Vector3d(0, 0, 1));
    AddQuad(mesh, inner_bottom[i], outer_bottom[i], outer_bottom[j], inner_bottom[j],
            Vector3d(0, 0, -1));
    AddQuad(mesh, outer_bottom[i], outer_bottom[j], outer_top[j], outer_top[i], radial);
    AddQuad(mesh, inner_bottom[i], inner_bottom[j], inner_top[j], inner_top[i], -radial);
  }
  return mesh;
}

TriangleMesh ScannedBox(double sx, double sy, double sz, double cell_mm, double jitter_mm,
                        std::uint32_t seed) {
  const int n[3] = {std::max(1, static_cast<int>(std::lround(sx / cell_mm))),
                    std::max(1, static_cast<int>(std::lround(sy / cell_mm))),
                    std::max(1, static_cast<int>(std::lround(sz / cell_mm)))};
  const double size[3] = {sx, sy, sz};
  TriangleMesh mesh;
  std::map<std::tuple<int, int, int>, int> lattice;
  auto vertex = [&](int i, int j, int k) {
    const auto key = std::make_tuple(i, j, k);
    auto it = lattice.find(key);
    if (it != lattice.end()) return it->second;
    const int index =
        AddVertex(mesh, Vector3d(size[0] * i / n[0], size[1] * j / n[1], size[2] * k / n[2]));
    lattice.emplace(key, index);
    return index;
  };
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      Vector3d outward = Vector3d::Zero();
      outward[axis] = side == 0 ? -1 : 1;
      for (int a = 0; a < n[u]; ++a) {
        for (int b = 0; b < n[v]; ++b) {
          int corner[4];
          const int da[4] = {0, 1, 1, 0}, db[4] = {0, 0, 1, 1};
          for (int c = 0; c < 4; ++c) {
            int idx[3];
            idx[axis] = side == 0 ? 0 : n[axis];
            idx[u] = a + da[c];
            idx[v] = b + db[c];
            corner[c] = vertex(idx[0], idx[1], idx[2]);
          }
          AddQuad(mesh, corner[0], corner[1], corner[2], corner[3], outward);
        }
      }
    }
  }
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> offset(-jitter_mm, jitter_mm);
  for (Vector3d& p : mesh.vertices) {
    for (int k = 0; k < 3; ++k) p[k] += offset(random);
  }
  return mesh;
}

TriangleMesh UvSphere(double radius, int rings, int segments) {
  TriangleMesh mesh;
  const int south = AddVertex(mesh, Vector3d(0, 0, -radius));
  const int north = AddVertex(mesh, Vector3d(0, 0, radius));
  std::vector<std::vector<int>> ring(rings - 1, std::vector<int>(segments));
  for (int r = 1; r < rings; ++r) {
    const double polar = std::numbers::pi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double azimuth = 2 * std::numbers::pi * s / segments;
      ring[r - 1][s] =
          AddVertex(mesh, radius * Vector3d(std::sin(polar) * std::cos(azimuth),
                                            std::sin(polar) * std::sin(azimuth), -std::cos(polar)));
    }
  }
  for (int s = 0; s < segments; ++s) {
    const int t = (s + 1) % segments;
    AddTriangle(mesh, south, ring[0][s], ring[0][t], mesh.vertices[ring[0][s]]);
    AddTriangle(mesh, north, ring[rings - 2][s], ring[rings - 2][t],
                mesh.vertices[ring[rings - 2][s]]);
    for (int r = 0; r + 1 < rings - 1; ++r) {
      const Vector3d mid = mesh.vertices[ring[r][s]] + mesh.vertices[ring[r + 1][t]];
      AddQuad(mesh, ring[r][s], ring[r][t], ring[r + 1][t], ring[r + 1][s], mid);
    }
  }
  return mesh;
}

TriangleMesh Transformed(const TriangleMesh& mesh, const Eigen::Isometry3d& X) {
  TriangleMesh out = mesh;
  for (Vector3d& p : out.vertices) p = X * p;
  return out;
}

TriangleMesh RevolvedProfile(const std::vector<Vector2d>& profile_rz, int segments) {
  TriangleMesh mesh;
  const int n = static_cast<int>(profile_rz.size());
  for (int s = 0; s < segments; ++s) {
    const double angle = 2 * std::numbers::pi * s / segments;
    for (const Vector2d& q : profile_rz) {
      mesh.vertices.emplace_back(q.x() * std::cos(angle), q.x() * std::sin(angle), q.y());
    }
  }
  for (int s = 0; s < segments; ++s) {
    const int a = s * n, b = ((s + 1) % segments) * n;
    for (int i = 0; i < n; ++i) {
      const int j = (i + 1) % n;
      mesh.triangles.push_back({a + i, a + j, b + j});
      mesh.triangles.push_back({a + i, b + j, b + i});
    }
  }
  return geometry::SignedVolume(mesh) < 0 ? Inverted(mesh) : mesh;
}

TriangleMesh Pulley(int segments) {
  std::vector<Vector2d> profile = {Vector2d(4, 0), Vector2d(20, 0)};
  // The groove: an arc from (20, 1.5) to (20, 10.5) reaching in to r = 18.
  const int kArc = 31;
  const Vector2d centre(24.0, 6.0);
  const double radius = (Vector2d(20, 1.5) - centre).norm();
  const double half = std::asin(4.5 / radius);
  for (int k = 0; k < kArc; ++k) {
    const double angle = std::numbers::pi + half - 2 * half * k / (kArc - 1);
    profile.emplace_back(centre.x() + radius * std::cos(angle),
                         centre.y() + radius * std::sin(angle));
  }
  for (const Vector2d& q : {Vector2d(20, 12), Vector2d(4, 12), Vector2d(4, 8), Vector2d(4, 4)}) {
    profile.push_back(q);
  }
  return RevolvedProfile(profile, segments);
}

TriangleMesh Inverted(const TriangleMesh& mesh) {
  TriangleMesh out = mesh;
  for (Triangle& t : out.triangles) std::swap(t[1], t[2]);
  return out;
}

TriangleMesh Concatenated(const TriangleMesh& a, const TriangleMesh& b) {
  TriangleMesh out = a;
  const int offset = static_cast<int>(a.vertices.size());
  out.vertices.insert(out.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (const Triangle& t : b.triangles) {
    out.triangles.push_back(Triangle{t[0] + offset, t[1] + offset, t[2] + offset});
  }
  return out;
}

}  // namespace posedb::testing
