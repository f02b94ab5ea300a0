#include "matching/index_from_renders.h"

#include <algorithm>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "vision/frame_io.h"

namespace posedb::matching {

namespace {

using RenderKeys = std::map<std::pair<int, std::string>, const storage::RenderRecord*>;

// The pose's gap renders into `in` when both are stored at the height map's size (a model
// rendered before they were drawn has none: its columns have no gaps).
core::Status ReadGaps(storage::Store& store, const std::string& model_id, int pose,
                      const RenderKeys& by_key, vision::PoseRenders* in) {
  if (in->height.empty() || !by_key.count({pose, "gap-low"}) || !by_key.count({pose, "gap-high"})) {
    return core::OkStatus();
  }
  std::vector<std::uint16_t> gaps[2];
  const char* kinds[2] = {"gap-low", "gap-high"};
  for (int k = 0; k < 2; ++k) {
    POSEDB_ASSIGN_OR_RETURN(const auto render, store.GetRender(model_id, pose, kinds[k]));
    POSEDB_ASSIGN_OR_RETURN(const core::Gray16Image g, vision::DecodeGray16(render.png));
    if (g.pixels.size() != in->height.size()) return core::OkStatus();
    gaps[k] = g.pixels;
  }
  in->gap_low = std::move(gaps[0]);
  in->gap_high = std::move(gaps[1]);
  return core::OkStatus();
}

}  // namespace

core::Result<vision::ModelIndex> ModelIndexFromStoredRenders(storage::Store& store,
                                                             const std::string& model_id) {
  POSEDB_ASSIGN_OR_RETURN(const auto poses, store.ListPoses(model_id));
  POSEDB_ASSIGN_OR_RETURN(const auto renders, store.ListRenders(model_id));
  RenderKeys by_key;
  for (const storage::RenderRecord& r : renders) {
    if (r.pose_index >= 0) by_key[{r.pose_index, r.kind}] = &r;
  }
  std::vector<vision::PoseRenders> inputs;
  for (const storage::PoseRecord& pose : poses) {
    const auto mask_it = by_key.find({pose.index, "mask"});
    if (mask_it == by_key.end()) {
      return core::FailedPreconditionError(
          "no_renders", "model " + model_id + " pose " + std::to_string(pose.index) +
                            " has no mask render to match against");
    }
    vision::PoseRenders in;
    in.pose_index = pose.index;
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) T(r, c) = pose.transform[4 * r + c];
    }
    in.X_RM.matrix() = T;
    in.symmetry_class = pose.symmetry_class;
    in.px_per_mm = mask_it->second->px_per_mm;
    in.origin_px = {mask_it->second->origin_u, mask_it->second->origin_v};
    POSEDB_ASSIGN_OR_RETURN(const auto mask, store.GetRender(model_id, pose.index, "mask"));
    POSEDB_ASSIGN_OR_RETURN(in.mask, vision::DecodeFrame(mask.png));
    if (by_key.count({pose.index, "shaded"})) {
      POSEDB_ASSIGN_OR_RETURN(const auto shaded, store.GetRender(model_id, pose.index, "shaded"));
      POSEDB_ASSIGN_OR_RETURN(in.shaded, vision::DecodeFrame(shaded.png));
    }
    if (by_key.count({pose.index, "height"})) {
      POSEDB_ASSIGN_OR_RETURN(const auto height, store.GetRender(model_id, pose.index, "height"));
      POSEDB_ASSIGN_OR_RETURN(const core::Gray16Image h, vision::DecodeGray16(height.png));
      if (h.width == in.mask.width && h.height == in.mask.height) {
        in.height = h.pixels;
        std::uint16_t top = 0;
        for (std::uint16_t v : h.pixels) top = std::max(top, v);
        in.top_height_mm = top * 0.01;
      }
    }
    if (by_key.count({pose.index, "bottom"}) && !in.height.empty()) {
      POSEDB_ASSIGN_OR_RETURN(const auto bottom, store.GetRender(model_id, pose.index, "bottom"));
      POSEDB_ASSIGN_OR_RETURN(const core::Gray16Image b, vision::DecodeGray16(bottom.png));
      if (b.pixels.size() == in.height.size()) in.bottom = b.pixels;
    }
    POSEDB_RETURN_IF_ERROR(ReadGaps(store, model_id, pose.index, by_key, &in));
    inputs.push_back(std::move(in));
  }
  return vision::BuildModelIndex(model_id, storage::MatchIndexSourceSha256(renders), inputs);
}

}  // namespace posedb::matching
