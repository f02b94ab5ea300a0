#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/result.h"
#include "geometry/part_analysis.h"
#include "render/contact_sheet.h"
#include "render/image.h"
#include "render/overview.h"
#include "render/renderer.h"
#include "render/top_view.h"

// Every picture of one analysed part, as the CLI and the jobs store them: a top view per pose,
// the overview and the contact sheet.
namespace posedb::render {

struct PartRenderOptions {
  TopViewOptions top_view;
  OverviewOptions overview;
  ContactSheetOptions contact_sheet;
  MeshUploadOptions upload;
  // Polled before each picture; returning true stops with kCancelled "cancelled".
  std::function<bool()> cancelled;
};

struct PartRenders {
  std::vector<TopView> poses;  // in the order of analysis.poses.poses
  RgbImage overview;
  RgbImage contact_sheet;
};

// Uploads the part's mesh once, draws all its pictures and frees the mesh again. Errors of
// PlanTopViews, the renderer, Overview and ContactSheet; kCancelled "cancelled" when
// options.cancelled said so. Thread-safety: the renderer's.
core::Result<PartRenders> RenderPart(Renderer& renderer, const geometry::PartAnalysis& analysis,
                                     const PartRenderOptions& options);

// The pictures as PNG bytes.
struct PosePngs {
  RenderInfo info;
  std::string shaded;
  std::string mask;
  std::string height;
  std::string bottom;   // 16-bit, as height (TopView::bottom)
  std::string gap_low;  // 16-bit, as height (TopView::gap_low and gap_high)
  std::string gap_high;
};
struct PartPngs {
  std::vector<PosePngs> poses;
  std::string overview;
  std::string contact_sheet;
};

// Errors of core::EncodePng; kCancelled "cancelled" when `cancelled` (polled before each
// pose's pictures) said so. Thread-safe.
core::Result<PartPngs> EncodePartRenders(const PartRenders& renders,
                                         const std::function<bool()>& cancelled = {});

}  // namespace posedb::render
