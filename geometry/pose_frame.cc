#include "geometry/pose_frame.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include <Eigen/Eigenvalues>

namespace posedb::geometry {
namespace {

using Eigen::Matrix2d;
using Eigen::Vector2d;
using Eigen::Vector3d;

double Cross2(const Vector2d& o, const Vector2d& a, const Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Andrew's monotone chain: indices of the 2D hull, counter-clockwise.
std::vector<int> ConvexHull2d(const std::vector<Vector2d>& points) {
  std::vector<int> order(points.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return points[a].x() < points[b].x() ||
           (points[a].x() == points[b].x() && points[a].y() < points[b].y());
  });
  std::vector<int> hull(2 * points.size() + 1);
  size_t k = 0;
  for (int i : order) {
    while (k >= 2 && Cross2(points[hull[k - 2]], points[hull[k - 1]], points[i]) <= 0) --k;
    hull[k++] = i;
  }
  for (size_t j = order.size() - 1, lower = k + 1; j-- > 0;) {
    const int i = order[j];
    while (k >= lower && Cross2(points[hull[k - 2]], points[hull[k - 1]], points[i]) <= 0) --k;
    hull[k++] = i;
  }
  hull.resize(k > 1 ? k - 1 : k);
  return hull;
}

// Central second moments of the area of a counter-clockwise polygon.
Matrix2d AreaMoments(const std::vector<Vector2d>& polygon) {
  double area = 0, cx = 0, cy = 0, xx = 0, yy = 0, xy = 0;
  for (size_t i = 0; i < polygon.size(); ++i) {
    const Vector2d& a = polygon[i];
    const Vector2d& b = polygon[(i + 1) % polygon.size()];
    const double cross = a.x() * b.y() - b.x() * a.y();
    area += cross / 2;
    cx += (a.x() + b.x()) * cross / 6;
    cy += (a.y() + b.y()) * cross / 6;
    xx += (a.x() * a.x() + a.x() * b.x() + b.x() * b.x()) * cross / 12;
    yy += (a.y() * a.y() + a.y() * b.y() + b.y() * b.y()) * cross / 12;
    xy += (a.x() * b.y() + 2 * a.x() * a.y() + 2 * b.x() * b.y() + b.x() * a.y()) * cross / 24;
  }
  if (!(area > 0)) return Matrix2d::Identity();
  cx /= area;
  cy /= area;
  Matrix2d moments;
  moments << xx - area * cx * cx, xy - area * cx * cy, xy - area * cx * cy, yy - area * cy * cy;
  return moments;
}

// The in-plane direction that becomes +x (docs/ALGORITHMS.md section 5 and the header's rule).
Vector2d CanonicalAxis(const std::vector<Vector2d>& points, std::span<const int> tie_index,
                       double tol) {
  const std::vector<int> hull = ConvexHull2d(points);
  std::vector<Vector2d> polygon;
  for (int i : hull) polygon.push_back(points[i]);
  const Eigen::SelfAdjointEigenSolver<Matrix2d> eigen(AreaMoments(polygon));
  const double major = eigen.eigenvalues()[1], minor = eigen.eigenvalues()[0];

  auto lowest_index_among = [&](auto&& is_candidate) {
    int best = -1;
    for (int i : hull) {
      if (is_candidate(i) && (best < 0 || tie_index[i] < tie_index[best])) best = i;
    }
    return best;
  };

  if (!(major > 0) || (major - minor) <= 0.01 * major) {
    double farthest = 0;
    for (int i : hull) farthest = std::max(farthest, points[i].norm());
    const int pick = lowest_index_among([&](int i) { return points[i].norm() >= farthest - tol; });
    return pick >= 0 && points[pick].norm() > 0 ? Vector2d(points[pick].normalized())
                                                : Vector2d(1, 0);
  }
  Vector2d axis = eigen.eigenvectors().col(1).normalized();
  double high = -1e300, low = 1e300;
  for (int i : hull) {
    high = std::max(high, points[i].dot(axis));
    low = std::min(low, points[i].dot(axis));
  }
  if (high - (-low) > tol) return axis;
  if ((-low) - high > tol) return -axis;
  const int pick = lowest_index_among(
      [&](int i) { return std::abs(points[i].dot(axis)) >= std::max(high, -low) - tol; });
  return (pick >= 0 && points[pick].dot(axis) < 0) ? Vector2d(-axis) : axis;
}

}  // namespace

Eigen::Isometry3d RestFrame(const Vector3d& normal_M, std::span<const Vector3d> hull_M,
                            std::span<const int> tie_index, const Vector3d& com_M, double size_mm) {
  // Rows r1, r2, r3 with r3 = -n: an exact rotation taking n to -z for any n (Eigen's
  // FromTwoVectors loses orthogonality when n is nearly +z). The in-plane turn comes next.
  const Vector3d n = normal_M.normalized();
  const Vector3d r1 = n.unitOrthogonal();
  Eigen::Matrix3d down;
  down.row(0) = r1;
  down.row(1) = (-n).cross(r1);
  down.row(2) = -n;
  std::vector<Vector2d> projected;
  projected.reserve(hull_M.size());
  for (const Vector3d& p : hull_M) projected.push_back((down * (p - com_M)).head<2>());
  const Vector2d axis = CanonicalAxis(projected, tie_index, 1e-6 * size_mm);
  const Eigen::Matrix3d spin =
      Eigen::AngleAxisd(-std::atan2(axis.y(), axis.x()), Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d R = spin * down;
  double lowest = 1e300;
  for (const Vector3d& p : hull_M) lowest = std::min(lowest, (R * (p - com_M)).z());
  Eigen::Isometry3d X_RM = Eigen::Isometry3d::Identity();
  X_RM.linear() = R;
  X_RM.translation() = -R * com_M - Vector3d(0, 0, lowest);
  return X_RM;
}

}  // namespace posedb::geometry
