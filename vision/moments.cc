#include "vision/moments.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace posedb::vision {
namespace {

// Both passes share this: `weight(i, j)` is the weight of pixel (i, j).
template <typename Weight>
Silhouette Moments(Weight weight, int width, int height, const Eigen::Vector2d& offset_px,
                   int max_order) {
  Silhouette s;
  s.max_order = std::clamp(max_order, 0, kMaxMomentOrder);
  // Pass 1: area and centroid, with the row and column extent of the non-zero weights.
  double m00 = 0;
  double m10 = 0;
  double m01 = 0;
  std::vector<int> first(static_cast<size_t>(height), width);
  std::vector<int> last(static_cast<size_t>(height), -1);
  for (int j = 0; j < height; ++j) {
    double row = 0;
    double row_u = 0;
    for (int i = 0; i < width; ++i) {
      const double w = weight(i, j);
      if (w == 0) continue;
      first[j] = std::min(first[j], i);
      last[j] = i;
      row += w;
      row_u += w * i;
    }
    m00 += row;
    m10 += row_u;
    m01 += row * j;
  }
  if (m00 == 0) return s;
  s.area = m00;
  const double ic = m10 / m00;  // in index units
  const double jc = m01 / m00;
  s.centroid = offset_px + Eigen::Vector2d(ic + 0.5, jc + 0.5);
  // Pass 2: central complex moments. Per row, y is fixed, so sum w z^k =
  // sum_a C(k, a) (i y)^(k - a) S_a with the real power sums S_a = sum w x^a: K real
  // multiply-adds per pixel instead of K complex ones. Coordinates are scaled by 1/L to keep
  // the powers near 1.
  const int K = s.max_order;
  const double L = std::max(1.0, 0.5 * std::hypot(width, height));
  double binom[kMaxMomentOrder + 1][kMaxMomentOrder + 1] = {};
  for (int n = 0; n <= K; ++n) {
    binom[n][0] = 1;
    for (int a = 1; a <= n; ++a)
      binom[n][a] = binom[n - 1][a - 1] + (a <= n - 1 ? binom[n - 1][a] : 0);
  }
  std::complex<double> acc[kMaxMomentOrder + 1] = {};
  double S[kMaxMomentOrder + 1];
  std::complex<double> iy_pow[kMaxMomentOrder + 1];
  for (int j = 0; j < height; ++j) {
    if (last[j] < 0) continue;
    std::fill(S, S + K + 1, 0.0);
    for (int i = first[j]; i <= last[j]; ++i) {
      const double w = weight(i, j);
      if (w == 0) continue;
      const double x = (i - ic) / L;
      double p = w;
      for (int a = 0; a <= K; ++a) {
        S[a] += p;
        p *= x;
      }
    }
    const double y = -(j - jc) / L;  // y up
    iy_pow[0] = 1;
    for (int a = 1; a <= K; ++a) iy_pow[a] = iy_pow[a - 1] * std::complex<double>(0, y);
    for (int k = 0; k <= K; ++k) {
      std::complex<double> sum = 0;
      for (int a = 0; a <= k; ++a) sum += binom[k][a] * S[a] * iy_pow[k - a];
      acc[k] += sum;
    }
  }
  double scale = 1;
  for (int k = 0; k <= K; ++k) {
    s.c[k] = acc[k] * scale;
    scale *= L;
  }
  return s;
}

}  // namespace

Silhouette MomentsOf(const float* w, int width, int height, int stride,
                     const Eigen::Vector2d& offset_px, int max_order) {
  return Moments([&](int i, int j) { return static_cast<double>(w[j * stride + i]); }, width,
                 height, offset_px, max_order);
}

Silhouette MomentsOfMask(const std::uint8_t* mask, int width, int height, int stride,
                         const Eigen::Vector2d& offset_px, int max_order) {
  return Moments([&](int i, int j) { return mask[j * stride + i] != 0 ? 1.0 : 0.0; }, width, height,
                 offset_px, max_order);
}

std::vector<double> NormalizedMagnitudes(const ComplexMoments& c, double area, int max_order) {
  std::vector<double> v;
  for (int k = 2; k <= std::min(max_order, kMaxMomentOrder); ++k) {
    v.push_back(area > 0 ? std::abs(c[k]) / std::pow(area, 0.5 * (k + 2)) : 0.0);
  }
  return v;
}

double WrapPi(double a) {
  constexpr double kTwoPi = 2 * std::numbers::pi;
  a = std::fmod(a + std::numbers::pi, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a - std::numbers::pi;
}

}  // namespace posedb::vision
