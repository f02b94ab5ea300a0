#include "vision/moments.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <numbers>

namespace posedb::vision {
namespace {

// Area and first moments, with each row's extent of the non-zero weights (first[j] > last[j]
// for an empty row).
struct FirstPass {
  double m00 = 0;
  double m10 = 0;
  double m01 = 0;
  std::vector<int> first;
  std::vector<int> last;
};

template <typename Weight>
FirstPass FirstPassOf(Weight weight, int width, int height) {
  FirstPass pass;
  pass.first.assign(static_cast<size_t>(height), width);
  pass.last.assign(static_cast<size_t>(height), -1);
  for (int j = 0; j < height; ++j) {
    double row = 0;
    double row_u = 0;
    for (int i = 0; i < width; ++i) {
      const double w = weight(i, j);
      if (w == 0) continue;
      pass.first[j] = std::min(pass.first[j], i);
      pass.last[j] = i;
      row += w;
      row_u += w * i;
    }
    pass.m00 += row;
    pass.m10 += row_u;
    pass.m01 += row * j;
  }
  return pass;
}

// Eight mask bytes at once: runs of a predicted silhouette are tens of pixels long.
std::uint64_t Word(const std::uint8_t* p) {
  std::uint64_t w;
  std::memcpy(&w, p, sizeof w);
  return w;
}
bool HasZeroByte(std::uint64_t w) {
  constexpr std::uint64_t kOnes = 0x0101010101010101ull;
  return ((w - kOnes) & ~w & (kOnes << 7)) != 0;
}
// The first index from i (below end) whose byte is zero, or end.
int SkipSet(const std::uint8_t* row, int i, int end) {
  while (i + 8 <= end && !HasZeroByte(Word(row + i))) i += 8;
  while (i < end && row[i] != 0) ++i;
  return i;
}
// The first index from i (below end) whose byte is not zero, or end.
int SkipClear(const std::uint8_t* row, int i, int end) {
  while (i + 8 <= end && Word(row + i) == 0) i += 8;
  while (i < end && row[i] == 0) ++i;
  return i;
}

// The same for a 0/1 mask, in integers, with each row's runs of set pixels: the matcher takes
// the moments of every silhouette it predicts, and a pass per pixel and order was most of
// their cost; per run the second pass needs only two lookups per order (RunRowSums).
struct MaskPass {
  FirstPass pass;
  std::vector<int> run_begin;  // half-open runs [run_begin, run_end) of set pixels
  std::vector<int> run_end;
  std::vector<int> row_runs;  // row j's runs are [row_runs[j], row_runs[j + 1])
};

MaskPass FirstPassOfMask(const std::uint8_t* mask, int width, int height, int stride) {
  MaskPass out;
  FirstPass& pass = out.pass;
  pass.first.assign(static_cast<size_t>(height), width);
  pass.last.assign(static_cast<size_t>(height), -1);
  out.row_runs.assign(static_cast<size_t>(height) + 1, 0);
  std::int64_t m00 = 0;
  std::int64_t m10 = 0;
  std::int64_t m01 = 0;
  for (int j = 0; j < height; ++j) {
    out.row_runs[j] = static_cast<int>(out.run_begin.size());
    const std::uint8_t* row = mask + static_cast<std::ptrdiff_t>(j) * stride;
    const int lo = SkipClear(row, 0, width);
    if (lo == width) continue;
    int hi = width - 1;
    while (row[hi] == 0) --hi;
    std::int64_t count = 0;
    std::int64_t sum_u = 0;
    for (int i = lo; i <= hi;) {
      const int begin = i;
      i = SkipSet(row, i, hi + 1);
      out.run_begin.push_back(begin);
      out.run_end.push_back(i);
      count += i - begin;
      sum_u += (static_cast<std::int64_t>(begin) + i - 1) * (i - begin) / 2;
      i = SkipClear(row, i, hi + 1);
    }
    pass.first[j] = lo;
    pass.last[j] = hi;
    m00 += count;
    m10 += sum_u;
    m01 += count * j;
  }
  out.row_runs[height] = static_cast<int>(out.run_begin.size());
  pass.m00 = static_cast<double>(m00);
  pass.m10 = static_cast<double>(m10);
  pass.m01 = static_cast<double>(m01);
  return out;
}

// Per row j, the real power sums S_a = sum over the row of w x^a, a = 0 .. K, with x the
// pixel's column about the centroid, scaled: x = (i - ic) / L.
template <typename Weight>
void AddPixelRowSums(Weight weight, const FirstPass& pass, int j, double ic, double L, int K,
                     double* S) {
  for (int i = pass.first[j]; i <= pass.last[j]; ++i) {
    const double w = weight(i, j);
    if (w == 0) continue;
    const double x = (i - ic) / L;
    double p = w;
    for (int a = 0; a <= K; ++a) {
      S[a] += p;
      p *= x;
    }
  }
}

// The same from the mask's runs: prefix[a][i] is the sum of x^a over the columns before i.
class RunRowSums {
 public:
  RunRowSums(const MaskPass& runs, int width, double ic, double L, int K)
      : runs_(runs), stride_(width + 1), prefix_(static_cast<size_t>(K + 1) * stride_, 0.0) {
    for (int i = 0; i < width; ++i) {
      const double x = (i - ic) / L;
      double p = 1;
      for (int a = 0; a <= K; ++a) {
        prefix_[a * stride_ + i + 1] = prefix_[a * stride_ + i] + p;
        p *= x;
      }
    }
  }
  void operator()(int j, int K, double* S) const {
    for (int r = runs_.row_runs[j]; r < runs_.row_runs[j + 1]; ++r) {
      const double* begin = prefix_.data() + runs_.run_begin[r];
      const double* end = prefix_.data() + runs_.run_end[r];
      for (int a = 0; a <= K; ++a) S[a] += end[a * stride_] - begin[a * stride_];
    }
  }

 private:
  const MaskPass& runs_;
  size_t stride_;
  std::vector<double> prefix_;
};

// The second pass, shared: `row_sums(ic, L, K)` gives the function that adds row j's power
// sums to S, `(j, S)`.
template <typename RowSums>
Silhouette Moments(RowSums row_sums, const FirstPass& pass, int width, int height,
                   const Eigen::Vector2d& offset_px, int max_order) {
  Silhouette s;
  s.max_order = std::clamp(max_order, 0, kMaxMomentOrder);
  const double m00 = pass.m00;
  if (m00 == 0) return s;
  s.area = m00;
  const double ic = pass.m10 / m00;  // in index units
  const double jc = pass.m01 / m00;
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
  const auto sums = row_sums(ic, L, K);
  for (int j = 0; j < height; ++j) {
    if (pass.last[j] < 0) continue;
    std::fill(S, S + K + 1, 0.0);
    sums(j, S);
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
  auto weight = [&](int i, int j) { return static_cast<double>(w[j * stride + i]); };
  const FirstPass pass = FirstPassOf(weight, width, height);
  const auto row_sums = [&](double ic, double L, int K) {
    return [&, ic, L, K](int j, double* S) { AddPixelRowSums(weight, pass, j, ic, L, K, S); };
  };
  return Moments(row_sums, pass, width, height, offset_px, max_order);
}

Silhouette MomentsOfMask(const std::uint8_t* mask, int width, int height, int stride,
                         const Eigen::Vector2d& offset_px, int max_order) {
  const MaskPass runs = FirstPassOfMask(mask, width, height, stride);
  const auto row_sums = [&](double ic, double L, int K) {
    return [table = RunRowSums(runs, width, ic, L, K), K](int j, double* S) { table(j, K, S); };
  };
  return Moments(row_sums, runs.pass, width, height, offset_px, max_order);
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
