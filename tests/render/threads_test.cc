// Renderers on several threads at once give the same bytes as one renderer alone.
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "render/part_renders.h"
#include "tests/render/picture_checks.h"
#include "tests/support/shapes.h"

namespace posedb::render {
namespace {

namespace shapes = ::posedb::testing;

// Every PNG of a part, in a fixed order.
std::vector<std::string> AllPngs(const geometry::PartAnalysis& analysis) {
  auto renderer = CreateOsMesaRenderer();
  if (!renderer.ok()) return {"no renderer: " + renderer.status().ToString()};
  const auto renders = RenderPart(**renderer, analysis, {});
  if (!renders.ok()) return {"render failed: " + renders.status().ToString()};
  const auto pngs = EncodePartRenders(*renders);
  if (!pngs.ok()) return {"encode failed: " + pngs.status().ToString()};
  std::vector<std::string> bytes = {pngs->overview, pngs->contact_sheet};
  for (const PosePngs& pose : pngs->poses) {
    bytes.insert(bytes.end(), {pose.shaded, pose.mask, pose.height});
  }
  return bytes;
}

TEST(RenderThreadsTest, FourThreadsAtOnceGiveTheBytesOfOne) {
  const geometry::PartAnalysis analysis = testing::AnalyzeShape(shapes::LBracket(50, 30, 5, 20));
  const std::vector<std::string> alone = AllPngs(analysis);
  ASSERT_EQ(alone.size(), 2 + 3 * analysis.poses.poses.size()) << alone[0];

  constexpr int kThreads = 4;
  std::vector<std::vector<std::string>> results(kThreads);
  std::vector<std::thread> threads;
  threads.reserve(kThreads);
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&analysis, &results, t] {
      for (int round = 0; round < 2; ++round) results[t] = AllPngs(analysis);
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (int t = 0; t < kThreads; ++t) {
    ASSERT_EQ(results[t].size(), alone.size()) << "thread " << t << ": " << results[t][0];
    for (size_t i = 0; i < alone.size(); ++i) {
      EXPECT_TRUE(results[t][i] == alone[i]) << "thread " << t << " picture " << i;
    }
  }
}

}  // namespace
}  // namespace posedb::render
