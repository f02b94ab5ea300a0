// The pose index as bytes: a small versioned format, little-endian on every host (core/bytes.h),
// stored in the match_index table. x86 hosts wrote the same bytes before core/bytes.h, in host
// order, so indexes stored then read unchanged.
#include <cstring>
#include <string>
#include <vector>

#include "core/bytes.h"
#include "vision/pose_index.h"
#include "vision/projection.h"

namespace posedb::vision {
namespace {

using core::ByteReader;
using core::ByteWriter;

constexpr char kMagic[4] = {'P', 'D', 'B', 'X'};
// The longest model id or digest read back.
constexpr size_t kMaxStringBytes = 1 << 20;

void PutMatrix(ByteWriter& w, const Eigen::Isometry3d& X) {
  const Eigen::Matrix4d m = X.matrix();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) w.Put<double>(m(r, c));
  }
}

bool GetMatrix(ByteReader& r, Eigen::Isometry3d* X) {
  Eigen::Matrix4d m;
  for (int i = 0; i < 4; ++i) {
    for (int c = 0; c < 4; ++c) {
      if (!r.Get(&m(i, c))) return false;
    }
  }
  X->matrix() = m;
  return true;
}

core::Status Bad(const std::string& what) {
  return core::DataLossError("bad_index", "the stored pose index is unreadable (" + what +
                                              "); it is rebuilt from the renders");
}

// Version 4's gaps: a flag, then gap_low and gap_high, mask-sized each (only with heights).
bool GetGaps(ByteReader& r, std::uint8_t has_height, size_t pixels, PoseTemplate* t) {
  std::uint8_t has_gaps = 0;
  if (!r.Get(&has_gaps) || has_gaps > has_height) return false;
  if (!has_gaps) return true;
  for (std::vector<std::uint16_t>* gaps : {&t->gap_low_cmm, &t->gap_high_cmm}) {
    gaps->resize(pixels);
    for (std::uint16_t& g : *gaps) {
      if (!r.Get(&g)) return false;
    }
  }
  return true;
}

}  // namespace

std::string SerializeModelIndex(const ModelIndex& index) {
  ByteWriter w;
  w.PutBytes(kMagic, 4);
  w.Put<std::int32_t>(kIndexFormatVersion);
  w.PutString(index.model_id);
  w.PutString(index.source_sha256);
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(index.poses.size()));
  for (const PoseTemplate& t : index.poses) {
    w.Put<std::int32_t>(t.pose_index);
    PutMatrix(w, t.X_RM);
    w.Put<std::int32_t>(t.symmetry_class);
    w.Put<double>(t.top_height_mm);
    w.Put<double>(t.area_mm2);
    w.Put<double>(t.perimeter_mm);
    w.Put<double>(t.centroid_R.x());
    w.Put<double>(t.centroid_R.y());
    for (const auto& c : t.moments) {
      w.Put<double>(c.real());
      w.Put<double>(c.imag());
    }
    for (double e : t.edge_power) w.Put<double>(e);
    w.Put<std::int32_t>(t.silhouette_order);
    w.Put<std::int32_t>(t.symmetry_order);
    w.Put<std::int32_t>(t.orientation_order);
    w.Put<double>(t.px_per_mm);
    w.Put<double>(t.origin_px.x());
    w.Put<double>(t.origin_px.y());
    w.Put<std::int32_t>(t.mask_width);
    w.Put<std::int32_t>(t.mask_height);
    // The mask, 8 pixels a byte.
    std::string bits((t.mask.size() + 7) / 8, '\0');
    for (size_t i = 0; i < t.mask.size(); ++i) {
      if (t.mask[i]) bits[i / 8] = static_cast<char>(bits[i / 8] | (1 << (i % 8)));
    }
    w.PutBytes(bits.data(), bits.size());
    w.Put<std::uint8_t>(t.height_cmm.empty() ? 0 : 1);
    for (std::uint16_t h : t.height_cmm) w.Put<std::uint16_t>(h);
    w.Put<std::uint8_t>(t.bottom_cmm.empty() ? 0 : 1);
    for (std::uint16_t b : t.bottom_cmm) w.Put<std::uint16_t>(b);
    w.Put<std::uint8_t>(t.gap_low_cmm.empty() ? 0 : 1);
    for (std::uint16_t g : t.gap_low_cmm) w.Put<std::uint16_t>(g);
    for (std::uint16_t g : t.gap_high_cmm) w.Put<std::uint16_t>(g);
    w.Put<std::uint32_t>(static_cast<std::uint32_t>(t.inner_edges_R.size()));
    for (const Eigen::Vector2f& p : t.inner_edges_R) {
      w.Put<float>(p.x());
      w.Put<float>(p.y());
    }
  }
  w.Put<std::uint32_t>(static_cast<std::uint32_t>(index.pairs.size()));
  for (const PosePair& p : index.pairs) {
    w.Put<std::int32_t>(p.a);
    w.Put<std::int32_t>(p.b);
    w.Put<double>(p.difference_mm);
    w.Put<double>(p.mirror_difference_mm);
    w.Put<std::uint8_t>(p.inner_distinguishable ? 1 : 0);
  }
  return w.Take();
}

core::Result<ModelIndex> DeserializeModelIndex(std::string_view bytes) {
  ByteReader r(bytes);
  char magic[4];
  std::int32_t version = 0;
  if (!r.GetBytes(magic, 4) || std::memcmp(magic, kMagic, 4) != 0) return Bad("no magic");
  // Version 3 is version 4 without the gaps: its poses are read as having none.
  if (!r.Get(&version) || (version != kIndexFormatVersion && version != kIndexFormatVersion - 1)) {
    return Bad("format version");
  }
  ModelIndex index;
  index.lattices = std::make_shared<ColumnLatticeStore>();
  std::uint32_t n = 0;
  if (!r.GetString(&index.model_id, kMaxStringBytes) ||
      !r.GetString(&index.source_sha256, kMaxStringBytes) || !r.Get(&n) || n > 100000) {
    return Bad("header");
  }
  for (std::uint32_t k = 0; k < n; ++k) {
    PoseTemplate t;
    double cx = 0, cy = 0, ox = 0, oy = 0;
    bool ok = r.Get(&t.pose_index) && GetMatrix(r, &t.X_RM) && r.Get(&t.symmetry_class) &&
              r.Get(&t.top_height_mm) && r.Get(&t.area_mm2) && r.Get(&t.perimeter_mm) &&
              r.Get(&cx) && r.Get(&cy);
    for (auto& c : t.moments) {
      double re = 0, im = 0;
      ok = ok && r.Get(&re) && r.Get(&im);
      c = {re, im};
    }
    for (double& e : t.edge_power) ok = ok && r.Get(&e);
    ok = ok && r.Get(&t.silhouette_order) && r.Get(&t.symmetry_order) &&
         r.Get(&t.orientation_order) && r.Get(&t.px_per_mm) && r.Get(&ox) && r.Get(&oy) &&
         r.Get(&t.mask_width) && r.Get(&t.mask_height);
    if (!ok || t.mask_width <= 0 || t.mask_height <= 0 || t.mask_width > 65536 ||
        t.mask_height > 65536) {
      return Bad("pose header");
    }
    t.centroid_R = {cx, cy};
    t.origin_px = {ox, oy};
    const size_t pixels = static_cast<size_t>(t.mask_width) * t.mask_height;
    std::string bits((pixels + 7) / 8, '\0');
    if (!r.GetBytes(bits.data(), bits.size())) return Bad("mask");
    t.mask.resize(pixels);
    for (size_t i = 0; i < pixels; ++i) t.mask[i] = (bits[i / 8] >> (i % 8)) & 1;
    std::uint8_t has_height = 0;
    if (!r.Get(&has_height) || has_height > 1) return Bad("heights");
    if (has_height) {
      t.height_cmm.resize(pixels);
      for (std::uint16_t& h : t.height_cmm) {
        if (!r.Get(&h)) return Bad("heights");
      }
      t.mean_height_mm = MeanHeightMm(t);
    }
    std::uint8_t has_bottom = 0;
    if (!r.Get(&has_bottom) || has_bottom > has_height) return Bad("underside");
    if (has_bottom) {
      t.bottom_cmm.resize(pixels);
      for (std::uint16_t& b : t.bottom_cmm) {
        if (!r.Get(&b)) return Bad("underside");
      }
    }
    if (version >= 4 && !GetGaps(r, has_height, pixels, &t)) return Bad("gaps");
    std::uint32_t edges = 0;
    if (!r.Get(&edges) || edges > 10'000'000) return Bad("inner edges");
    t.inner_edges_R.resize(edges);
    for (Eigen::Vector2f& p : t.inner_edges_R) {
      if (!r.Get(&p.x()) || !r.Get(&p.y())) return Bad("inner edges");
    }
    index.poses.push_back(std::move(t));
  }
  std::uint32_t pairs = 0;
  if (!r.Get(&pairs) || pairs > 10'000'000) return Bad("pairs");
  for (std::uint32_t k = 0; k < pairs; ++k) {
    PosePair p;
    std::uint8_t inner = 0;
    if (!r.Get(&p.a) || !r.Get(&p.b) || !r.Get(&p.difference_mm) ||
        !r.Get(&p.mirror_difference_mm) || !r.Get(&inner)) {
      return Bad("pairs");
    }
    p.inner_distinguishable = inner != 0;
    index.pairs.push_back(p);
  }
  if (!r.done()) return Bad("trailing bytes");
  return index;
}

}  // namespace posedb::vision
