#include "vision/segment.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace posedb::vision {
namespace {

cv::Mat MatOf(GrayView v) {
  return cv::Mat(v.height, v.width, CV_8UC1, const_cast<std::uint8_t*>(v.data),
                 static_cast<size_t>(v.stride));
}

// Least-squares plane a + b i + c j through the pixels where `select` is set (every fourth
// pixel in each direction).
Eigen::Vector3d FitPlane(const cv::Mat& J, const cv::Mat& select) {
  double n = 0, si = 0, sj = 0, sii = 0, sij = 0, sjj = 0, sv = 0, siv = 0, sjv = 0;
  for (int j = 0; j < J.rows; j += 4) {
    const std::uint8_t* row = J.ptr<std::uint8_t>(j);
    const std::uint8_t* sel = select.ptr<std::uint8_t>(j);
    double rn = 0, ri = 0, rii = 0, rv = 0, riv = 0;
    for (int i = 0; i < J.cols; i += 4) {
      if (!sel[i]) continue;
      const double v = row[i];
      rn += 1;
      ri += i;
      rii += static_cast<double>(i) * i;
      rv += v;
      riv += i * v;
    }
    n += rn;
    si += ri;
    sj += rn * j;
    sii += rii;
    sij += ri * j;
    sjj += rn * j * j;
    sv += rv;
    siv += riv;
    sjv += rv * j;
  }
  if (n < 3) return {n > 0 ? sv / n : 0, 0, 0};
  Eigen::Matrix3d AtA;
  AtA << n, si, sj, si, sii, sij, sj, sij, sjj;
  return AtA.ldlt().solve(Eigen::Vector3d(sv, siv, sjv));
}

}  // namespace

float CanonicalAt(GrayView frame, GrayView background, Polarity polarity, int u, int v) {
  const float value = frame.at(u, v);
  if (!background.empty()) {
    const float table = background.at(u, v);
    return polarity == Polarity::kDarkOnLight ? table - value : value - table;
  }
  return polarity == Polarity::kDarkOnLight ? 255.0f - value : value;
}

core::Result<Segmentation> Segment(GrayView frame, const SegmentOptions& options) {
  if (!options.background.empty() &&
      (options.background.width != frame.width || options.background.height != frame.height)) {
    return core::InvalidArgumentError(
        "bad_background", "the camera's background frame is " +
                              std::to_string(options.background.width) + " x " +
                              std::to_string(options.background.height) + ", the frame " +
                              std::to_string(frame.width) + " x " + std::to_string(frame.height));
  }
  Segmentation seg;
  const long pixels = static_cast<long>(frame.width) * frame.height;
  seg.factor = pixels <= 120'000 ? 1 : pixels <= 1'000'000 ? 2 : 4;
  const int f = seg.factor;
  try {
    cv::Mat small;
    cv::Mat small_bg;
    if (f == 1) {
      small = MatOf(frame);
      if (!options.background.empty()) small_bg = MatOf(options.background);
    } else {
      cv::resize(MatOf(frame), small, cv::Size(frame.width / f, frame.height / f), 0, 0,
                 cv::INTER_AREA);
      if (!options.background.empty()) {
        cv::resize(MatOf(options.background), small_bg, small.size(), 0, 0, cv::INTER_AREA);
      }
    }
    // Polarity, then the canonical image (parts bright).
    cv::Mat J;
    Polarity polarity = options.polarity;
    if (!small_bg.empty()) {
      cv::Mat diff;
      cv::subtract(small, small_bg, diff, cv::noArray(), CV_16S);
      if (polarity == Polarity::kAuto) {
        cv::Mat magnitude = cv::abs(diff);
        magnitude.convertTo(magnitude, CV_8U);
        cv::Mat strong;
        cv::threshold(magnitude, strong, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
        cv::Mat diff32;
        diff.convertTo(diff32, CV_32F);
        const double total = cv::mean(diff32, strong)[0];
        polarity = total < 0 ? Polarity::kDarkOnLight : Polarity::kLightOnDark;
      }
      cv::Mat oriented = polarity == Polarity::kDarkOnLight ? cv::Mat(-diff) : diff;
      oriented.convertTo(J, CV_8U);  // saturates: negative differences are table
    } else {
      if (polarity == Polarity::kAuto) {
        // The frame's border is mostly table: dark-on-light when it is above Otsu's split.
        cv::Mat otsu;
        const double t = cv::threshold(small, otsu, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
        std::vector<std::uint8_t> border;
        for (int i = 0; i < small.cols; ++i) {
          border.push_back(small.at<std::uint8_t>(0, i));
          border.push_back(small.at<std::uint8_t>(small.rows - 1, i));
        }
        for (int j = 0; j < small.rows; ++j) {
          border.push_back(small.at<std::uint8_t>(j, 0));
          border.push_back(small.at<std::uint8_t>(j, small.cols - 1));
        }
        std::nth_element(border.begin(), border.begin() + border.size() / 2, border.end());
        polarity = border[border.size() / 2] > t ? Polarity::kDarkOnLight : Polarity::kLightOnDark;
      }
      if (polarity == Polarity::kDarkOnLight) {
        cv::bitwise_not(small, J);
      } else {
        J = small;
      }
    }
    seg.polarity = polarity;

    // First split, then the table's plane, then the split of the flattened image.
    cv::Mat binary;
    const double t1 = cv::threshold(J, binary, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
    cv::Mat table_mask;
    cv::compare(J, t1, table_mask, cv::CMP_LE);
    const Eigen::Vector3d plane = FitPlane(J, table_mask);
    const double ci = 0.5 * (J.cols - 1);
    const double cj = 0.5 * (J.rows - 1);
    const double centre = plane(0) + plane(1) * ci + plane(2) * cj;
    // Flatten only when the table's ramp is worth it.
    cv::Mat flat = J;
    double t2 = t1;
    const double ramp = std::abs(plane(1)) * J.cols + std::abs(plane(2)) * J.rows;
    if (ramp > 4) {
      flat = cv::Mat(J.size(), CV_8UC1);
      for (int j = 0; j < J.rows; ++j) {
        const std::uint8_t* in = J.ptr<std::uint8_t>(j);
        std::uint8_t* out = flat.ptr<std::uint8_t>(j);
        const double base = plane(2) * (j - cj) - plane(1) * ci;
        for (int i = 0; i < J.cols; ++i) {
          out[i] = cv::saturate_cast<std::uint8_t>(in[i] - (base + plane(1) * i));
        }
      }
      t2 = cv::threshold(flat, binary, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
    }
    cv::Mat part_mask;
    cv::compare(flat, t2, part_mask, cv::CMP_GT);
    cv::Mat table2;
    cv::bitwise_not(part_mask, table2);
    seg.table_level = cv::mean(flat, table2)[0];
    seg.part_level = cv::mean(flat, part_mask)[0];
    // Full-resolution pixel (u, v) is small-image position ((u + 0.5) / f - 0.5, ...).
    if (ramp > 4) {
      seg.tu = plane(1) / f;
      seg.tv = plane(2) / f;
      seg.t0 = t2 - centre + plane(0) + (plane(1) + plane(2)) * (0.5 / f - 0.5);
    } else {
      seg.t0 = t1;
    }
    if (cv::countNonZero(part_mask) == 0 ||
        seg.part_level - seg.table_level < options.min_contrast) {
      return seg;  // an empty table
    }

    cv::Mat labels;
    cv::Mat stats;
    cv::Mat centroids;
    const int n = cv::connectedComponentsWithStats(part_mask, labels, stats, centroids, 8, CV_32S);
    const int min_area = std::max(1, options.min_area_px / (f * f));
    for (int k = 1; k < n; ++k) {
      const int area = stats.at<int>(k, cv::CC_STAT_AREA);
      if (area < min_area) continue;
      Blob b;
      const int x = stats.at<int>(k, cv::CC_STAT_LEFT);
      const int y = stats.at<int>(k, cv::CC_STAT_TOP);
      const int w = stats.at<int>(k, cv::CC_STAT_WIDTH);
      const int h = stats.at<int>(k, cv::CC_STAT_HEIGHT);
      b.x = x * f;
      b.y = y * f;
      b.width = std::min(w * f, frame.width - b.x);
      b.height = std::min(h * f, frame.height - b.y);
      b.area_px = area * f * f;
      b.touches_border = x == 0 || y == 0 || x + w >= J.cols || y + h >= J.rows;
      seg.blobs.push_back(b);
    }
    std::sort(seg.blobs.begin(), seg.blobs.end(),
              [](const Blob& a, const Blob& b) { return a.area_px > b.area_px; });
  } catch (const cv::Exception& e) {
    return core::InternalError("opencv", std::string("segmentation: ") + e.what());
  }
  return seg;
}

core::Result<Coverage> MeasureCoverage(const float* canonical, int width, int height,
                                       double threshold, const CoverageOptions& options,
                                       int max_order) {
  Coverage out;
  out.width = width;
  out.height = height;
  try {
    const cv::Mat J(height, width, CV_32F, const_cast<float*>(canonical));
    cv::Mat above;
    cv::compare(J, threshold, above, cv::CMP_GT);
    cv::Mat labels;
    cv::Mat stats;
    cv::Mat centroids;
    const int n = cv::connectedComponentsWithStats(above, labels, stats, centroids, 8, CV_32S);
    int best = 0;
    for (int k = 1; k < n; ++k) {
      if (best == 0 || stats.at<int>(k, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) {
        best = k;
      }
    }
    if (best == 0) return core::NotFoundError("no_part", "nothing above the threshold here");
    cv::Mat part;
    cv::compare(labels, best, part, cv::CMP_EQ);
    cv::Mat others;
    cv::bitwise_and(above, ~part, others);
    {
      const int x = stats.at<int>(best, cv::CC_STAT_LEFT);
      const int y = stats.at<int>(best, cv::CC_STAT_TOP);
      out.touches_edge = x == 0 || y == 0 || x + stats.at<int>(best, cv::CC_STAT_WIDTH) >= width ||
                         y + stats.at<int>(best, cv::CC_STAT_HEIGHT) >= height;
    }
    const int r = std::max(1, options.band_px);
    const cv::Mat disc =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
    cv::Mat inner;
    cv::Mat dilated;
    cv::erode(part, inner, disc);
    cv::dilate(part, dilated, disc);
    cv::Mat others_near;
    if (cv::countNonZero(others) > 0) {
      cv::dilate(others, others_near,
                 cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 5, 2 * r + 5)));
    } else {
      others_near = cv::Mat::zeros(J.size(), CV_8UC1);
    }
    cv::Mat outer = ~dilated & ~others_near;
    // Part and table levels near each pixel: normalised convolution over a window that reaches
    // from any band pixel into the interior and into the table.
    const int win = 4 * r + 3;
    cv::Mat inner_f;
    cv::Mat outer_f;
    inner.convertTo(inner_f, CV_32F, 1.0 / 255);
    outer.convertTo(outer_f, CV_32F, 1.0 / 255);
    const double global_part =
        cv::countNonZero(inner) > 0 ? cv::mean(J, inner)[0] : cv::mean(J, part)[0];
    const double global_table =
        cv::countNonZero(outer) > 0 ? cv::mean(J, outer)[0] : threshold - options.min_contrast;
    out.contrast = global_part - global_table;
    if (out.contrast < options.min_contrast) {
      return core::FailedPreconditionError(kReasonLowContrast,
                                           "the part barely differs from the table");
    }
    cv::Mat part_sum, part_count, table_sum, table_count;
    cv::boxFilter(J.mul(inner_f), part_sum, CV_32F, cv::Size(win, win), cv::Point(-1, -1), false);
    cv::boxFilter(inner_f, part_count, CV_32F, cv::Size(win, win), cv::Point(-1, -1), false);
    cv::boxFilter(J.mul(outer_f), table_sum, CV_32F, cv::Size(win, win), cv::Point(-1, -1), false);
    cv::boxFilter(outer_f, table_count, CV_32F, cv::Size(win, win), cv::Point(-1, -1), false);

    out.c.assign(static_cast<size_t>(width) * height, 0.0f);
    out.inside.assign(static_cast<size_t>(width) * height, 0);
    for (int j = 0; j < height; ++j) {
      const std::uint8_t* in_row = inner.ptr<std::uint8_t>(j);
      const std::uint8_t* dil_row = dilated.ptr<std::uint8_t>(j);
      const std::uint8_t* oth_row = others_near.ptr<std::uint8_t>(j);
      const std::uint8_t* part_row = part.ptr<std::uint8_t>(j);
      const float* j_row = J.ptr<float>(j);
      float* c_row = &out.c[static_cast<size_t>(j) * width];
      std::uint8_t* inside_row = &out.inside[static_cast<size_t>(j) * width];
      for (int i = 0; i < width; ++i) {
        inside_row[i] = part_row[i] ? 1 : 0;
        if (in_row[i]) {
          c_row[i] = 1.0f;
          continue;
        }
        if (!dil_row[i] || oth_row[i]) continue;
        const float pc = part_count.at<float>(j, i);
        const float tc = table_count.at<float>(j, i);
        const double fg = pc > 0.5f ? part_sum.at<float>(j, i) / pc : global_part;
        const double bg = tc > 0.5f ? table_sum.at<float>(j, i) / tc : global_table;
        const double contrast = fg - bg;
        const double value = contrast > options.min_contrast
                                 ? (j_row[i] - bg) / contrast
                                 : (j_row[i] - global_table) / out.contrast;
        c_row[i] = static_cast<float>(std::clamp(value, -0.5, 1.5));
      }
    }
  } catch (const cv::Exception& e) {
    return core::InternalError("opencv", std::string("coverage: ") + e.what());
  }
  out.moments = MomentsOf(out.c.data(), width, height, width, {0, 0}, max_order);
  if (out.moments.area <= 0) return core::NotFoundError("no_part", "the part has no area");
  return out;
}

}  // namespace posedb::vision
