#include "matching/match_service.h"

#include <chrono>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/png.h"
#include "core/sha256.h"
#include "storage/change_events.h"
#include "storage/sqlite_store.h"
#include "tests/support/test_paths.h"
#include "vision/pose_index.h"

namespace posedb::matching {
namespace {

class MatchSlotsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto opened = storage::OpenSqliteStore(dir_.File("posedb.sqlite"));
    ASSERT_TRUE(opened.ok()) << opened.status();
    store_ = std::move(*opened);
  }

  MatchServiceOptions OneSlot(int queue, int max_wait_ms) const {
    MatchServiceOptions options;
    options.slots = 1;
    options.queue = queue;
    options.max_wait_ms = max_wait_ms;
    options.persist = false;
    return options;
  }

  // Polls until `count` requests wait (at most 5 s).
  static void WaitForWaiting(MatchService& match, int count) {
    for (int i = 0; i < 500 && match.waiting() < count; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ASSERT_EQ(match.waiting(), count);
  }

  testing::TempDir dir_;
  std::unique_ptr<storage::Store> store_;
};

TEST_F(MatchSlotsTest, WaitingRequestsGetTheSlotInArrivalOrder) {
  MatchService match(*store_, OneSlot(/*queue=*/8, /*max_wait_ms=*/10'000));
  std::optional<MatchService::Slot> held = match.TryAcquire(nullptr);
  ASSERT_TRUE(held.has_value());
  std::mutex mu;
  std::vector<int> order;
  std::vector<std::thread> waiters;
  for (int i = 0; i < 5; ++i) {
    waiters.emplace_back([&, i] {
      double waited_ms = -1;
      auto slot = match.TryAcquire(&waited_ms);
      ASSERT_TRUE(slot.has_value());
      EXPECT_GT(waited_ms, 0);
      std::lock_guard<std::mutex> lock(mu);
      order.push_back(i);
    });
    WaitForWaiting(match, i + 1);
  }
  // A request that comes now does not jump the queue, although the slot is about to be free.
  held.reset();
  for (std::thread& t : waiters) t.join();
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
  EXPECT_EQ(match.waiting(), 0);
}

TEST_F(MatchSlotsTest, AFullQueueRefusesAtOnceAndAWaitEndsAtItsLimit) {
  MatchService match(*store_, OneSlot(/*queue=*/1, /*max_wait_ms=*/1'000));
  auto held = match.TryAcquire(nullptr);
  ASSERT_TRUE(held.has_value());
  std::optional<bool> waiter_got;
  double waiter_ms = 0;
  std::thread waiter([&] { waiter_got = match.TryAcquire(&waiter_ms).has_value(); });
  WaitForWaiting(match, 1);
  double refused_ms = -1;
  EXPECT_FALSE(match.TryAcquire(&refused_ms).has_value()) << "the queue of 1 is full";
  EXPECT_EQ(refused_ms, 0) << "refused without waiting";
  EXPECT_EQ(match.waiting(), 1) << "the first waiter still waits";
  waiter.join();
  EXPECT_EQ(waiter_got, false);
  EXPECT_GE(waiter_ms, 1'000);
  held.reset();
  EXPECT_TRUE(match.TryAcquire(nullptr).has_value()) << "free again";
}

// The caches follow this process's changes at once through storage::ChangeEvents, with no sync
// thread running and no wait: a camera recalibrated, deleted; a model whose poses job
// finished, then deleted.
class MatchChangesTest : public MatchSlotsTest {
 protected:
  static constexpr storage::TimestampMs kNow = 1'800'000'000'000;

  MatchServiceOptions Options() const {
    MatchServiceOptions options;
    options.persist = false;
    return options;
  }

  storage::CameraRecord Camera(double mm_per_px, storage::TimestampMs updated_ms) const {
    storage::CameraRecord camera;
    camera.id = "cell-1";
    camera.name = "cell one";
    camera.calibration_json =
        R"({"mm_per_px": )" + std::to_string(mm_per_px) + R"(, "origin_px": [320, 240]})";
    camera.created_ms = kNow;
    camera.updated_ms = updated_ms;
    return camera;
  }

  // A model queued for its poses job, and the job's lease.
  std::pair<std::string, storage::Lease> QueuedModel() {
    storage::NewModel in;
    in.model.id = storage::NewId("m");
    in.model.name = "square";
    in.model.format = "stl";
    in.model.unit = "mm";
    in.model.options_json = "{}";
    in.model.sha256 = "sha-of-square";
    in.model.created_ms = kNow;
    in.original = "square";
    in.job.id = storage::NewId("j");
    in.job.type = storage::JobType::kPoses;
    in.job.model_id = in.model.id;
    in.job.created_ms = kNow;
    in.job.max_attempts = 1;
    EXPECT_TRUE(store_->CreateModel(in).ok());
    auto lease = store_->ClaimJob("worker", kNow, 10'000);
    EXPECT_TRUE(lease.ok() && lease->has_value());
    return {in.model.id, **lease};
  }

  // What a poses job stores for a part whose one pose shows a 10 x 10 mm square, with the
  // index built from it.
  storage::PosesJobResults SquareResults(const std::string& model_id) const {
    storage::PosesJobResults results;
    results.summary_json = "{}";
    results.job_result_json = "{}";
    storage::PoseRecord pose;
    pose.model_id = model_id;
    pose.probability = 1;
    pose.transform[0] = pose.transform[5] = pose.transform[10] = pose.transform[15] = 1;
    results.poses.push_back(pose);
    vision::PoseRenders in;
    in.px_per_mm = 4;
    in.origin_px = {30, 30};
    in.mask.width = in.mask.height = 60;
    in.mask.pixels.assign(60 * 60, 0);
    for (int v = 10; v < 50; ++v) {
      for (int u = 10; u < 50; ++u) in.mask.pixels[static_cast<size_t>(v * 60 + u)] = 255;
    }
    storage::RenderRecord mask;
    mask.model_id = model_id;
    mask.pose_index = 0;
    mask.kind = "mask";
    mask.png = *core::EncodePng(in.mask);
    mask.sha256 = core::Sha256Hex(mask.png);
    mask.width = mask.height = 60;
    mask.px_per_mm = 4;
    mask.origin_u = mask.origin_v = 30;
    results.renders.push_back(mask);
    const std::string source = storage::MatchIndexSourceSha256(results.renders);
    auto index = vision::BuildModelIndex(model_id, source, {in});
    EXPECT_TRUE(index.ok()) << index.status();
    storage::MatchIndexRecord record;
    record.model_id = model_id;
    record.format_version = vision::kIndexFormatVersion;
    record.source_sha256 = source;
    record.features = vision::SerializeModelIndex(*index);
    results.match_index = record;
    return results;
  }
};

TEST_F(MatchChangesTest, ARecalibratedCameraIsUsedByTheVeryNextLookup) {
  storage::ChangeEvents changes;
  MatchService match(*store_, Options(), &changes);
  ASSERT_TRUE(store_->CreateCamera(Camera(0.25, kNow)).ok());
  changes.CameraChanged("cell-1");
  auto before = match.Camera("cell-1");
  ASSERT_TRUE(before.ok()) << before.status();
  EXPECT_NEAR((*before)->camera.TableOfPixel({420, 240}).x(), 25, 1e-9);

  ASSERT_TRUE(store_->UpdateCamera(Camera(0.5, kNow + 1)).ok());
  changes.CameraChanged("cell-1");
  auto after = match.Camera("cell-1");
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_EQ((*after)->record.updated_ms, kNow + 1);
  EXPECT_NEAR((*after)->camera.TableOfPixel({420, 240}).x(), 50, 1e-9);

  // Without the event the cache keeps what it had until its poll.
  ASSERT_TRUE(store_->UpdateCamera(Camera(1.0, kNow + 2)).ok());
  EXPECT_EQ((*match.Camera("cell-1"))->record.updated_ms, kNow + 1);
  ASSERT_TRUE(match.SyncNow().ok());
  EXPECT_EQ((*match.Camera("cell-1"))->record.updated_ms, kNow + 2);

  ASSERT_TRUE(store_->DeleteCamera("cell-1").ok());
  changes.CameraChanged("cell-1");
  EXPECT_EQ(match.Camera("cell-1").status().code(), core::StatusCode::kNotFound);
}

TEST_F(MatchChangesTest, AModelWhosePosesJobFinishedIsIndexedAtOnceAndDroppedWhenDeleted) {
  storage::ChangeEvents changes;
  MatchService match(*store_, Options(), &changes);
  const auto [model_id, lease] = QueuedModel();
  EXPECT_EQ(match.ModelIndex(model_id).status().reason(), "model_not_ready");

  ASSERT_TRUE(store_->CompletePosesJob(lease, SquareResults(model_id), kNow + 1).ok());
  changes.ModelChanged(model_id);
  // In the snapshot that matches of every model use, from the index the job stored.
  const auto snapshot = match.Snapshot();
  ASSERT_EQ(snapshot->models.count(model_id), 1u);
  const vision::ModelIndex& index = *snapshot->models.at(model_id);
  ASSERT_EQ(index.poses.size(), 1u);
  EXPECT_NEAR(index.poses[0].area_mm2, 100, 1e-9);

  ASSERT_TRUE(store_->DeleteModel(model_id).ok());
  changes.ModelChanged(model_id);
  EXPECT_EQ(match.Snapshot()->models.count(model_id), 0u);
  EXPECT_EQ(match.ModelIndex(model_id).status().code(), core::StatusCode::kNotFound);
}

TEST_F(MatchChangesTest, AModelStoredWithoutAnIndexHasItBuiltFromItsRendersAndStored) {
  // A database from before the poses jobs built indexes: renders, no index.
  const auto [model_id, lease] = QueuedModel();
  storage::PosesJobResults results = SquareResults(model_id);
  const storage::MatchIndexRecord from_job = *results.match_index;
  results.match_index.reset();
  ASSERT_TRUE(store_->CompletePosesJob(lease, results, kNow + 1).ok());
  ASSERT_EQ(store_->GetMatchIndex(model_id).status().code(), core::StatusCode::kNotFound);

  MatchServiceOptions options = Options();
  options.persist = true;
  MatchService match(*store_, options);
  auto index = match.ModelIndex(model_id);
  ASSERT_TRUE(index.ok()) << index.status();
  ASSERT_EQ((*index)->poses.size(), 1u);
  EXPECT_NEAR((*index)->poses[0].area_mm2, 100, 1e-9);
  // Stored as the job would have stored it, so the next process loads it.
  auto stored = store_->GetMatchIndex(model_id);
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_EQ(stored->source_sha256, from_job.source_sha256);
  EXPECT_TRUE(stored->features == from_job.features);
}

TEST(ChangeEventsTest, ListenersHearEveryChangeUntilTheirSubscriptionEnds) {
  storage::ChangeEvents changes;
  std::vector<std::string> heard;
  {
    const auto subscription = changes.Subscribe([&heard](const storage::Change& c) {
      heard.push_back((c.kind == storage::ChangeKind::kCamera ? "camera " : "model ") + c.id);
    });
    changes.CameraChanged("cell-1");
    changes.ModelChanged("m_1");
  }
  changes.ModelChanged("m_2");
  EXPECT_EQ(heard, (std::vector<std::string>{"camera cell-1", "model m_1"}));
}

}  // namespace
}  // namespace posedb::matching
