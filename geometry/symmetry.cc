#include "geometry/symmetry.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <unordered_map>

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;

// Points bucketed in cubes of the tolerance, for nearest-point queries.
class PointGrid {
 public:
  PointGrid(const std::vector<Vector3d>& points, double cell) : points_(points), cell_(cell) {
    for (size_t i = 0; i < points.size(); ++i) cells_[Key(Cell(points[i]))].push_back(i);
  }

  bool HasPointNear(const Vector3d& p, double tol) const {
    const Eigen::Vector3i c = Cell(p);
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (size_t i : it->second) {
            if ((points_[i] - p).squaredNorm() <= tol * tol) return true;
          }
        }
      }
    }
    return false;
  }

 private:
  Eigen::Vector3i Cell(const Vector3d& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / cell_)),
                           static_cast<int>(std::floor(p.y() / cell_)),
                           static_cast<int>(std::floor(p.z() / cell_)));
  }
  static std::uint64_t Key(const Eigen::Vector3i& c) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.x()) & 0x1fffff) << 42) |
           (static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.y()) & 0x1fffff) << 21) |
           (static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.z()) & 0x1fffff));
  }

  const std::vector<Vector3d>& points_;
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<size_t>> cells_;
};

struct RestingPoints {
  std::vector<Vector3d> points;
  double max_z = 0;
  double max_radius = 0;
  int farthest = 0;  // index of the point farthest from the z axis
};

RestingPoints AtRest(const Eigen::Isometry3d& X_RM, std::span<const Vector3d> hull_M) {
  RestingPoints rest;
  rest.points.reserve(hull_M.size());
  for (const Vector3d& p : hull_M) rest.points.push_back(X_RM * p);
  for (size_t i = 0; i < rest.points.size(); ++i) {
    const Vector3d& p = rest.points[i];
    rest.max_z = std::max(rest.max_z, p.z());
    const double r = p.head<2>().norm();
    if (r > rest.max_radius) {
      rest.max_radius = r;
      rest.farthest = static_cast<int>(i);
    }
  }
  return rest;
}

bool AllNear(const std::vector<Vector3d>& points, double angle, const PointGrid& grid, double tol) {
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(angle, Vector3d::UnitZ()).toRotationMatrix();
  for (const Vector3d& p : points) {
    if (!grid.HasPointNear(Rz * p, tol)) return false;
  }
  return true;
}

// Whether `a` and `b` agree in the measures that any rotation about z keeps: a cheap test
// that most pairs of distinct poses fail.
bool SameInvariants(const RestingPoints& a, const RestingPoints& b, double tol) {
  return a.points.size() == b.points.size() && std::abs(a.max_z - b.max_z) <= tol &&
         std::abs(a.max_radius - b.max_radius) <= tol;
}

// Whether some rotation about z maps `a` onto `b` (both ways, within tol).
bool Equivalent(const RestingPoints& a, const RestingPoints& b, const PointGrid& grid_a,
                const PointGrid& grid_b, double tol) {
  const Vector3d& r = a.points[a.farthest];
  const double angle_r = std::atan2(r.y(), r.x());
  for (const Vector3d& s : b.points) {
    if (std::abs(s.head<2>().norm() - a.max_radius) > tol || std::abs(s.z() - r.z()) > tol) {
      continue;
    }
    const double angle = std::atan2(s.y(), s.x()) - angle_r;
    if (AllNear(a.points, angle, grid_b, tol) && AllNear(b.points, -angle, grid_a, tol)) {
      return true;
    }
  }
  return false;
}

}  // namespace

std::vector<int> SymmetryClasses(const std::vector<Eigen::Isometry3d>& X_RM,
                                 std::span<const Vector3d> hull_M, double tol_mm) {
  std::vector<RestingPoints> rest;
  rest.reserve(X_RM.size());
  for (const Eigen::Isometry3d& X : X_RM) rest.push_back(AtRest(X, hull_M));
  // A pose's grid only once a pair with it passes SameInvariants: usually never.
  std::vector<std::optional<PointGrid>> grids(rest.size());
  const auto grid = [&](size_t i) -> const PointGrid& {
    if (!grids[i]) grids[i].emplace(rest[i].points, tol_mm);
    return *grids[i];
  };

  std::vector<int> cls(X_RM.size(), -1);
  std::vector<size_t> representatives;
  for (size_t i = 0; i < rest.size(); ++i) {
    for (size_t c = 0; c < representatives.size() && cls[i] < 0; ++c) {
      const size_t j = representatives[c];
      if (SameInvariants(rest[i], rest[j], tol_mm) &&
          Equivalent(rest[i], rest[j], grid(i), grid(j), tol_mm)) {
        cls[i] = static_cast<int>(c);
      }
    }
    if (cls[i] < 0) {
      cls[i] = static_cast<int>(representatives.size());
      representatives.push_back(i);
    }
  }
  return cls;
}

}  // namespace posedb::geometry
