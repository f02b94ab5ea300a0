// The pose index built from real OSMesa renders: symmetry orders, twins and mirror images,
// and its serialized form.
#include "vision/pose_index.h"

#include <algorithm>
#include <string>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"
#include "tests/support/test_paths.h"
#include "tests/vision/synthetic.h"

namespace posedb::vision {
namespace {

using std::string_literals::operator""s;

const PosePair* PairOf(const ModelIndex& index, int a, int b) {
  for (const PosePair& p : index.pairs) {
    if ((p.a == a && p.b == b) || (p.a == b && p.b == a)) return &p;
  }
  return nullptr;
}

// Poses whose silhouette area is within 1% of `area_mm2`.
std::vector<const PoseTemplate*> PosesOfArea(const ModelIndex& index, double area_mm2) {
  std::vector<const PoseTemplate*> out;
  for (const PoseTemplate& t : index.poses) {
    if (std::abs(t.area_mm2 - area_mm2) < 0.01 * area_mm2) out.push_back(&t);
  }
  return out;
}

TEST(PoseIndexTest, LBracketFlatPosesAreMirrorImagesNotTwins) {
  const auto part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_l");
  // Lying on either L-shaped end face: the L's area, 50*5 + 25*5 = 375 mm^2.
  const auto flat = PosesOfArea(index, 375);
  ASSERT_EQ(flat.size(), 2u);
  const PosePair* pair = PairOf(index, flat[0]->pose_index, flat[1]->pose_index);
  ASSERT_NE(pair, nullptr);
  EXPECT_EQ(pair->mirror_difference_mm, 0) << "upside down, the L is its mirror image";
  EXPECT_GT(pair->difference_mm, 2.0) << "a top camera tells mirror images apart";
  EXPECT_TRUE(index.TwinsOf(flat[0]->pose_index, 0.5).empty());
  for (const PoseTemplate* t : flat) {
    EXPECT_EQ(t->silhouette_order, 1);
    EXPECT_EQ(t->symmetry_order, 1);
  }
  // On its back (50 x 20 rectangle) the silhouette turns onto itself by 180 degrees, but the
  // tall leg at one end does not: the part's own order is 1.
  const auto back = PosesOfArea(index, 1000);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0]->silhouette_order, 2);
  EXPECT_EQ(back[0]->symmetry_order, 1);
  EXPECT_NEAR(back[0]->perimeter_mm, 140, 1.5);
}

TEST(PoseIndexTest, BoxTopAndBottomAreIndistinguishable) {
  const auto part = testing::RenderMesh(testing::Box(30, 20, 10));
  const ModelIndex index = testing::IndexOf(part, "m_box");
  ASSERT_EQ(index.poses.size(), 6u);
  for (double area : {600.0, 300.0, 200.0}) {
    const auto faces = PosesOfArea(index, area);
    ASSERT_EQ(faces.size(), 2u) << area;
    const PosePair* pair = PairOf(index, faces[0]->pose_index, faces[1]->pose_index);
    ASSERT_NE(pair, nullptr) << area;
    EXPECT_EQ(pair->difference_mm, 0) << area;
    EXPECT_FALSE(pair->inner_distinguishable) << area;
    EXPECT_EQ(index.TwinsOf(faces[0]->pose_index, 0.1), std::vector<int>{faces[1]->pose_index});
    for (const PoseTemplate* t : faces) {
      EXPECT_EQ(t->silhouette_order, 2) << area;
      EXPECT_EQ(t->symmetry_order, 2) << area;
    }
  }
}

TEST(PoseIndexTest, SquareFaceHasOrderFourAndHexNutOrderSix) {
  const ModelIndex square = testing::IndexOf(testing::RenderMesh(testing::Box(20, 20, 8)), "m_sq");
  const auto squares = PosesOfArea(square, 400);
  ASSERT_EQ(squares.size(), 2u);
  EXPECT_EQ(squares[0]->silhouette_order, 4);
  EXPECT_EQ(squares[0]->symmetry_order, 4);

  const ModelIndex nut =
      testing::IndexOf(testing::RenderMesh(testing::HexNut(24, 10, 12)), "m_nut");
  int flats = 0;
  for (const PoseTemplate& t : nut.poses) {
    if (t.silhouette_order == 6) {
      ++flats;
      EXPECT_EQ(t.symmetry_order, 6);
      EXPECT_EQ(t.orientation_order % 6, 0);
      // Hexagon across flats 24 minus the bore of 12 (a 36-gon).
      EXPECT_NEAR(t.area_mm2, 24 * 24 * std::sqrt(3.0) / 2 - 113.1 * 0.995, 3);
    }
  }
  EXPECT_EQ(flats, 2);
}

TEST(PoseIndexTest, CylinderOnItsCapHasEveryRotation) {
  const ModelIndex index =
      testing::IndexOf(testing::RenderMesh(testing::Cylinder(12, 30, 96)), "m_cyl");
  int round = 0;
  for (const PoseTemplate& t : index.poses) {
    if (t.silhouette_order == 0) {
      ++round;
      EXPECT_EQ(t.orientation_order, 0);
    }
  }
  EXPECT_EQ(round, 2);
}

// Standing on a cap a cylinder rests on the table under its whole silhouette: no underside is
// kept. Lying, its underside rises from the line it rests on towards the axis' height (12 mm)
// at its outline, and serialising keeps it.
TEST(PoseIndexTest, LyingCylinderKeepsItsUndersideAndStandingOneNone) {
  const ModelIndex index =
      testing::IndexOf(testing::RenderMesh(testing::Cylinder(12, 30, 96)), "m_cyl");
  const auto back = DeserializeModelIndex(SerializeModelIndex(index));
  ASSERT_TRUE(back.ok()) << back.status();
  int lying = 0;
  for (size_t i = 0; i < index.poses.size(); ++i) {
    const PoseTemplate& t = index.poses[i];
    EXPECT_EQ(back->poses[i].bottom_cmm, t.bottom_cmm);
    if (t.silhouette_order == 0) {
      EXPECT_TRUE(t.bottom_cmm.empty()) << "pose " << t.pose_index;
      continue;
    }
    ++lying;
    ASSERT_EQ(t.bottom_cmm.size(), t.mask.size()) << "pose " << t.pose_index;
    int on_table = 0, high = 0;
    for (size_t k = 0; k < t.mask.size(); ++k) {
      if (!t.mask[k]) continue;
      EXPECT_LE(t.bottom_cmm[k], t.height_cmm[k]);
      on_table += t.bottom_cmm[k] <= 5;
      high += t.bottom_cmm[k] > 800;  // within the outer third of the radius
    }
    EXPECT_GT(on_table, 0);
    EXPECT_GT(high, 0);
  }
  EXPECT_GT(lying, 0);
}

TEST(PoseIndexTest, SerializedIndexRoundTrips) {
  const auto part = testing::RenderMesh(testing::LBracket(50, 30, 5, 20));
  const ModelIndex index = testing::IndexOf(part, "m_l");
  const std::string bytes = SerializeModelIndex(index);
  const auto back = DeserializeModelIndex(bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->model_id, "m_l");
  ASSERT_EQ(back->poses.size(), index.poses.size());
  for (size_t i = 0; i < index.poses.size(); ++i) {
    const PoseTemplate& a = index.poses[i];
    const PoseTemplate& b = back->poses[i];
    EXPECT_EQ(a.pose_index, b.pose_index);
    EXPECT_EQ(a.area_mm2, b.area_mm2);
    EXPECT_EQ(a.moments, b.moments);
    EXPECT_EQ(a.mask, b.mask);
    EXPECT_EQ(a.silhouette_order, b.silhouette_order);
    EXPECT_EQ(a.symmetry_order, b.symmetry_order);
    EXPECT_TRUE(a.X_RM.isApprox(b.X_RM, 0));
    EXPECT_EQ(a.inner_edges_R.size(), b.inner_edges_R.size());
    EXPECT_EQ(a.height_cmm, b.height_cmm);
    EXPECT_EQ(a.mean_height_mm, b.mean_height_mm);
  }
  // The bracket's poses stand 5 to 30 mm tall: the heights came along.
  EXPECT_GT(index.poses.front().mean_height_mm, 2.0);
  EXPECT_EQ(back->pairs.size(), index.pairs.size());
  EXPECT_EQ(DeserializeModelIndex(bytes.substr(0, bytes.size() / 2)).status().code(),
            core::StatusCode::kDataLoss);
  EXPECT_EQ(DeserializeModelIndex("garbage").status().reason(), "bad_index");
}

// The stored format is little-endian on every host (core/bytes.h), byte for byte.
TEST(PoseIndexTest, SerializedIndexIsLittleEndian) {
  ModelIndex index;
  index.model_id = "m_x";
  index.source_sha256 = "ab";
  index.pairs.push_back({1, 258, 0.5, 0.25, true});
  const std::string expected = "PDBX"s + "\x04\0\0\0"s +             // format version 4
                               "\x03\0\0\0m_x"s + "\x02\0\0\0ab"s +  // the model id and the digest
                               "\0\0\0\0"s +                         // no poses
                               "\x01\0\0\0"s +  // one pair: 1, 258, 0.5, 0.25, distinguishable
                               "\x01\0\0\0"s + "\x02\x01\0\0"s + "\0\0\0\0\0\0\xE0\x3F"s +
                               "\0\0\0\0\0\0\xD0\x3F"s + "\x01"s;
  EXPECT_EQ(SerializeModelIndex(index), expected);
  const auto back = DeserializeModelIndex(expected);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->pairs.size(), 1u);
  EXPECT_EQ(back->pairs[0].b, 258);
  EXPECT_EQ(back->pairs[0].mirror_difference_mm, 0.25);
  // Version 3's bytes, the same without poses, still read.
  std::string v3 = expected;
  v3[4] = '\x03';
  EXPECT_TRUE(DeserializeModelIndex(v3).ok());
}

// The raspberry cover standing on its edge keeps its windows as its columns' gaps (inside each
// column); lying, it has none; and the gaps come back from the bytes.
TEST(PoseIndexTest, StandingWallWithWindowsKeepsItsGaps) {
  const ModelIndex index = testing::IndexOf(
      testing::RenderMeshFile(testing::CorpusMesh("prusa-i3-mk3s/raspberry_cover.stl")), "m_cover");
  const auto back = DeserializeModelIndex(SerializeModelIndex(index));
  ASSERT_TRUE(back.ok()) << back.status();
  int standing = 0;
  for (size_t i = 0; i < index.poses.size(); ++i) {
    const PoseTemplate& t = index.poses[i];
    SCOPED_TRACE("pose " + std::to_string(t.pose_index));
    EXPECT_EQ(back->poses[i].gap_low_cmm, t.gap_low_cmm);
    EXPECT_EQ(back->poses[i].gap_high_cmm, t.gap_high_cmm);
    if (t.top_height_mm < 30) continue;
    ++standing;
    ASSERT_EQ(t.gap_low_cmm.size(), t.mask.size());
    ASSERT_EQ(t.gap_high_cmm.size(), t.mask.size());
    int gaps = 0;
    for (size_t k = 0; k < t.mask.size(); ++k) {
      if (t.gap_low_cmm[k] == 0) continue;
      ++gaps;
      EXPECT_TRUE(t.mask[k]);
      EXPECT_LE(t.bottom_cmm.empty() ? 0 : t.bottom_cmm[k], t.gap_low_cmm[k]);
      EXPECT_LT(t.gap_low_cmm[k], t.gap_high_cmm[k]);
      EXPECT_LE(t.gap_high_cmm[k], t.height_cmm[k]);
    }
    EXPECT_GT(gaps, 1000);
  }
  EXPECT_GT(standing, 0);
}

// An index written by version 3 (before gaps) still reads, as the same index without gaps.
// Its bytes are made here as version 3 wrote them: one pose without inner edges and no pairs,
// whose version 4 bytes end in the pose's gap flag, its edge count and the pair count; version
// 3 had no gap flag.
TEST(PoseIndexTest, AnIndexOfVersionThreeStillReads) {
  ModelIndex index;
  index.model_id = "m_old";
  index.source_sha256 = "cd";
  PoseTemplate t = testing::BoxTemplate(4, 3, 2, 4);
  t.bottom_cmm.assign(t.mask.size(), 0);
  for (size_t k = 0; k < t.mask.size(); ++k) {
    if (t.mask[k]) t.bottom_cmm[k] = static_cast<std::uint16_t>(50 + k % 7);  // lifted
  }
  index.poses.push_back(t);
  const std::string v4 = SerializeModelIndex(index);
  constexpr size_t kGapFlagFromEnd = 1 + 4 + 4;
  ASSERT_EQ(v4[v4.size() - kGapFlagFromEnd], '\0');  // no gaps
  std::string v3 = v4;
  v3.erase(v3.size() - kGapFlagFromEnd, 1);
  ASSERT_EQ(v3[4], '\x04');
  v3[4] = '\x03';
  const auto back = DeserializeModelIndex(v3);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->poses.size(), 1u);
  EXPECT_EQ(back->model_id, "m_old");
  EXPECT_EQ(back->poses[0].mask, t.mask);
  EXPECT_EQ(back->poses[0].height_cmm, t.height_cmm);
  EXPECT_EQ(back->poses[0].bottom_cmm, t.bottom_cmm);
  EXPECT_TRUE(back->poses[0].gap_low_cmm.empty());
  EXPECT_TRUE(back->poses[0].gap_high_cmm.empty());
  EXPECT_EQ(SerializeModelIndex(*back), v4);
  // Version 4's reader takes no version 3 bytes as its own, nor the reverse.
  EXPECT_FALSE(DeserializeModelIndex(v3.substr(0, 4) + "\x04"s + v3.substr(5)).ok());
  EXPECT_FALSE(DeserializeModelIndex(v4.substr(0, 4) + "\x03"s + v4.substr(5)).ok());
  EXPECT_FALSE(DeserializeModelIndex(v4.substr(0, 4) + "\x05"s + v4.substr(5)).ok());
}

TEST(PoseIndexTest, RendersWithoutMaskAreRefused) {
  PoseRenders empty;
  empty.px_per_mm = 10;
  EXPECT_EQ(BuildModelIndex("m", "", {empty}).status().reason(), "bad_render");
  PoseRenders blank;
  blank.px_per_mm = 10;
  blank.mask = GrayImage(10, 10, 0);
  EXPECT_EQ(BuildModelIndex("m", "", {blank}).status().reason(), "bad_render");
}

}  // namespace
}  // namespace posedb::vision
