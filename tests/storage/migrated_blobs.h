#pragma once

#include <string>

#include <gtest/gtest.h>

#include "core/sha256.h"
#include "storage/store.h"

// What both backends' blob migrations (SQLite 6, PostgreSQL 2) must leave of the same old rows:
// model m_old with the upload 01 02 03 under a stale hash, two pose masks of the bytes "\x89PNG"
// and the match index aa bb. Internal to tests/storage/.
namespace posedb::testing {

inline void ExpectMigratedBlobs(storage::Store& store) {
  const std::string original("\x01\x02\x03", 3), png("\x89PNG", 4), features("\xaa\xbb", 2);
  EXPECT_EQ(store.GetModel("m_old")->sha256, core::Sha256Hex(original));
  EXPECT_EQ(*store.GetOriginal("m_old"), original);
  auto render = store.GetRender("m_old", 1, "mask");
  ASSERT_TRUE(render.ok()) << render.status();
  EXPECT_EQ(render->png, png);
  EXPECT_EQ(render->sha256, core::Sha256Hex(png));
  EXPECT_EQ(store.GetMatchIndex("m_old")->features, features);
  EXPECT_EQ(*store.GetBlob(core::Sha256Hex(features)), features);
}

}  // namespace posedb::testing
