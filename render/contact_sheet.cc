#include "render/contact_sheet.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include <opencv2/imgproc.hpp>

#include "render/opencv_image.h"
#include "render/overview.h"

namespace posedb::render {
namespace {

constexpr int kPad = 14;
constexpr int kCaptionHeight = 30;
constexpr int kFooterHeight = 36;
constexpr int kMinCellWidth = 150;
const cv::Scalar kSheetColor(34, 34, 38);
const cv::Scalar kFrameColor(84, 84, 90);
const cv::Scalar kTextColor(232, 232, 232);

void PutText(cv::Mat& sheet, const std::string& text, cv::Point origin, double scale) {
  cv::putText(sheet, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, kTextColor, 1, cv::LINE_AA);
}

// The longest 1, 2 or 5 times a power of ten millimetres that is at most `max_mm`.
double RoundLength(double max_mm) {
  const double decade = std::pow(10.0, std::floor(std::log10(max_mm)));
  for (double step : {5.0, 2.0, 1.0}) {
    if (step * decade <= max_mm) return step * decade;
  }
  return decade;
}

// A bar of a round length at the thumbnails' scale, and the pictures' own scale beside it.
void DrawScaleBar(cv::Mat& sheet, double thumb_px_per_mm, double image_px_per_mm, int max_px) {
  const double length_mm = RoundLength(max_px / thumb_px_per_mm);
  const int length_px = static_cast<int>(std::lround(length_mm * thumb_px_per_mm));
  const int y = sheet.rows - kFooterHeight / 2;
  cv::line(sheet, {kPad, y}, {kPad + length_px, y}, kTextColor, 2);
  cv::line(sheet, {kPad, y - 5}, {kPad, y + 5}, kTextColor, 1);
  cv::line(sheet, {kPad + length_px, y - 5}, {kPad + length_px, y + 5}, kTextColor, 1);
  char text[96];
  std::snprintf(text, sizeof(text), "%g mm   (pose images: %.3g px/mm)", length_mm,
                image_px_per_mm);
  PutText(sheet, text, {kPad + length_px + 10, y + 5}, 0.45);
}

void DrawCaption(cv::Mat& sheet, cv::Point origin, const geometry::Pose& pose) {
  const Rgb c = PoseColor(pose.index);
  cv::rectangle(sheet, cv::Rect(origin.x, origin.y + 8, 12, 12), cv::Scalar(c.r, c.g, c.b),
                cv::FILLED);
  char text[64];
  std::snprintf(text, sizeof(text), "pose %d   p = %.3f", pose.index, pose.probability);
  PutText(sheet, text, {origin.x + 20, origin.y + 19}, 0.5);
}

}  // namespace

core::Result<RgbImage> ContactSheet(std::span<const TopView> views,
                                    std::span<const geometry::Pose> poses,
                                    const ContactSheetOptions& options) {
  if (views.empty() || views.size() != poses.size()) {
    return core::InvalidArgumentError("no_poses", "one top view per pose is needed");
  }
  if (options.cell_px < 32 || options.cell_px > 4096 || options.max_columns < 1) {
    return core::InvalidArgumentError("bad_size", "cell size must lie in 32..4096, columns >= 1");
  }
  // One shrink factor for all thumbnails keeps the poses' sizes comparable.
  int largest = 1;
  for (const TopView& v : views) largest = std::max({largest, v.info.width_px, v.info.height_px});
  const double factor = std::min(1.0, static_cast<double>(options.cell_px) / largest);
  int cell_w = kMinCellWidth, cell_h = 1;
  for (const TopView& v : views) {
    cell_w = std::max(cell_w, static_cast<int>(std::lround(v.info.width_px * factor)));
    cell_h = std::max(cell_h, static_cast<int>(std::lround(v.info.height_px * factor)));
  }
  const int n = static_cast<int>(views.size());
  const int columns = std::min(n, options.max_columns);
  const int rows = (n + columns - 1) / columns;
  const int step_x = cell_w + kPad, step_y = cell_h + kCaptionHeight + kPad;

  try {
    cv::Mat sheet(kPad + rows * step_y + kFooterHeight, kPad + columns * step_x, CV_8UC3,
                  kSheetColor);
    for (int i = 0; i < n; ++i) {
      const TopView& view = views[i];
      cv::Mat thumb;
      const int w = static_cast<int>(std::lround(view.info.width_px * factor));
      const int h = static_cast<int>(std::lround(view.info.height_px * factor));
      cv::resize(internal::MatView(view.shaded), thumb, cv::Size(w, h), 0, 0, cv::INTER_AREA);
      cv::cvtColor(thumb, thumb, cv::COLOR_GRAY2RGB);
      const cv::Point cell(kPad + (i % columns) * step_x, kPad + (i / columns) * step_y);
      const cv::Rect place(cell.x + (cell_w - w) / 2, cell.y + (cell_h - h) / 2, w, h);
      thumb.copyTo(sheet(place));
      cv::rectangle(sheet, place + cv::Point(-1, -1) + cv::Size(2, 2), kFrameColor, 1);
      DrawCaption(sheet, {cell.x, cell.y + cell_h}, poses[i]);
    }
    DrawScaleBar(sheet, views[0].info.px_per_mm * factor, views[0].info.px_per_mm, cell_w / 2);
    return internal::RgbFromMat(sheet);
  } catch (const std::exception& e) {
    return core::InternalError("draw_text",
                               std::string("composing the contact sheet failed: ") + e.what());
  }
}

}  // namespace posedb::render
