#include "matching/match_service.h"

#include <chrono>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "storage/sqlite_store.h"
#include "tests/support/test_paths.h"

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

}  // namespace
}  // namespace posedb::matching
