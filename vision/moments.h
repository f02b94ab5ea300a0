#pragma once

#include <array>
#include <complex>
#include <vector>

#include <Eigen/Core>

// Complex moments of silhouettes, the rotation-covariant shape measure behind pose
// classification and sub-pixel localisation (Flusser, Suk and Zitova, "2D and 3D Image
// Analysis by Moments", Wiley 2016, chapters 3 and 6). For a coverage w over the plane and
// z = x + i y (right-handed, y up), c_k = sum w (z - z_c)^k about the centroid z_c. A rotation
// by theta multiplies c_k by exp(i k theta), a scale by s multiplies it by s^(k+2), and a
// blur by a circularly symmetric kernel leaves it unchanged (the mean-value property of the
// harmonic polynomials z^k), so position and angle measured this way are not biased by the
// optics' blur.
namespace posedb::vision {

inline constexpr int kMaxMomentOrder = 12;
using ComplexMoments = std::array<std::complex<double>, kMaxMomentOrder + 1>;

struct Silhouette {
  double area = 0;                                     // sum of w (pixel units)
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  // continuous pixel position (u, v)
  ComplexMoments c{};  // about the centroid, z = (u - uc) - i (v - vc), orders 0..max_order
  int max_order = 0;
};

// Moments of a row-major float weight image of width x height (row stride `stride` floats)
// whose pixel (i, j) has its centre at offset_px + (i + 0.5, j + 0.5). Orders above
// `max_order` (at most kMaxMomentOrder) stay zero. An all-zero image gives area 0.
// Thread-safe.
Silhouette MomentsOf(const float* w, int width, int height, int stride,
                     const Eigen::Vector2d& offset_px, int max_order);
// The same for an 8-bit mask (weight 1 where the value is non-zero).
Silhouette MomentsOfMask(const std::uint8_t* mask, int width, int height, int stride,
                         const Eigen::Vector2d& offset_px, int max_order);

// |c_k| / area^((k+2)/2) for k = 2 .. max_order: invariant to rotation, translation and
// scale (and to mirroring, so they never decide between mirror images).
std::vector<double> NormalizedMagnitudes(const ComplexMoments& c, double area, int max_order);

// Wraps an angle into [-pi, pi).
double WrapPi(double angle_rad);

}  // namespace posedb::vision
