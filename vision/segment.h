#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/result.h"
#include "vision/camera.h"
#include "vision/image.h"
#include "vision/moments.h"

// Finding parts in a frame and measuring their silhouettes to sub-pixel precision. Everything
// works on a "canonical" intensity in which parts are brighter than the table: the frame itself
// (light on dark), 255 minus it (dark on light), or the difference to a background frame.
namespace posedb::vision {

// The reason of MeasureCoverage's error for a part too faint against the table.
inline constexpr char kReasonLowContrast[] = "low_contrast";

struct SegmentOptions {
  Polarity polarity = Polarity::kAuto;
  GrayView background;       // optional: the empty table, same size as the frame
  int min_area_px = 64;      // smaller blobs are noise
  double min_contrast = 12;  // gray levels between table and parts, at least
};

// A part candidate: the bounding box of one connected region, full-resolution pixels.
struct Blob {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;
  int area_px = 0;
  bool touches_border = false;
};

struct Segmentation {
  Polarity polarity = Polarity::kLightOnDark;  // as decided (never kAuto)
  int factor = 1;                              // the frame was searched at 1/factor resolution
  // Threshold of the canonical intensity at full-resolution pixel (u, v): t0 + tu u + tv v
  // (the table's illumination ramp is followed by a fitted plane).
  double t0 = 128;
  double tu = 0;
  double tv = 0;
  double table_level = 0;  // mean canonical intensity of the table and of the parts
  double part_level = 0;
  std::vector<Blob> blobs;  // largest first

  double ThresholdAt(double u, double v) const { return t0 + tu * u + tv * v; }
};

// Segments the frame: Otsu on a downsampled copy, a plane fitted to the table's intensity,
// Otsu again on the flattened image, connected components. kInvalidArgument "bad_background"
// when a background frame has another size. An empty table gives no blobs. Thread-safe.
core::Result<Segmentation> Segment(GrayView frame, const SegmentOptions& options);

// The canonical intensity of frame pixel (u, v) for `polarity` (with `background` if given).
float CanonicalAt(GrayView frame, GrayView background, Polarity polarity, int u, int v);

// The soft silhouette of one part in a region of canonical intensity (row-major floats,
// width x height): a pixel's coverage is 1 inside, 0 outside, and in the band within band_px of
// the thresholded outline (J - table) / (part - table) with both levels the local means of the
// nearby table and part pixels (normalised convolution): the fraction of the pixel the part
// covers, once blur and noise are averaged out. Only the largest thresholded region counts;
// other parts' pixels (and their surroundings) are excluded.
struct CoverageOptions {
  int band_px = 3;
  double min_contrast = 12;
};
struct Coverage {
  int width = 0;
  int height = 0;
  std::vector<float> c;              // coverage, width * height
  std::vector<std::uint8_t> inside;  // 1 where the part is thresholded in
  Silhouette moments;                // of c, in region pixels
  double contrast = 0;               // mean part minus table level
  bool touches_edge = false;         // the part reaches the region's border
};
// kNotFound "no_part" when nothing in the region exceeds the threshold, kFailedPrecondition
// kReasonLowContrast when the part is less than min_contrast brighter than the table.
// Thread-safe.
core::Result<Coverage> MeasureCoverage(const float* canonical, int width, int height,
                                       double threshold, const CoverageOptions& options,
                                       int max_order);

}  // namespace posedb::vision
