#include "core/mutex.h"

#include <chrono>
#include <stdexcept>
#include <thread>

#include <gtest/gtest.h>

#include "core/thread_annotations.h"

namespace posedb::core {
namespace {

struct Counter {
  Mutex mu;
  CondVar changed;
  int value GUARDED_BY(mu) = 0;
};

// Whether `mu` is free now (taken and given back at once).
bool Free(Mutex& mu) {
  if (!mu.TryLock()) return false;
  mu.Unlock();
  return true;
}

TEST(MutexTest, AScopedLockCanBeReleasedAndTakenAgain) {
  Counter counter;
  MutexLock lock(counter.mu);
  counter.value = 1;
  lock.Unlock();
  {
    // Free now: another thread can take it.
    std::thread other([&counter] {
      MutexLock inner(counter.mu);
      ++counter.value;
    });
    other.join();
  }
  lock.Lock();
  EXPECT_EQ(counter.value, 2);
  std::thread other([&counter] { EXPECT_FALSE(Free(counter.mu)); });  // held by `lock`
  other.join();
}

TEST(MutexTest, ReleasedWhenTheScopeEndsAfterARelock) {
  Mutex mu;
  {
    MutexLock lock(mu);
    lock.Unlock();
    lock.Lock();
  }
  EXPECT_TRUE(Free(mu));
  {
    MutexLock lock(mu);
    lock.Unlock();
  }
  EXPECT_TRUE(Free(mu));
}

TEST(CondVarTest, WaitsUntilAnotherThreadChangesTheState) {
  Counter counter;
  std::thread writer([&counter] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    MutexLock lock(counter.mu);
    counter.value = 7;
    counter.changed.NotifyAll();
  });
  {
    MutexLock lock(counter.mu);
    counter.changed.Wait(counter.mu, [&]() REQUIRES(counter.mu) { return counter.value == 7; });
    EXPECT_EQ(counter.value, 7);
  }
  writer.join();
}

TEST(CondVarTest, WaitForGivesUpAfterTheTimeoutAndStillHoldsTheMutex) {
  Counter counter;
  MutexLock lock(counter.mu);
  EXPECT_FALSE(counter.changed.WaitFor(counter.mu, std::chrono::milliseconds(10),
                                       [&]() REQUIRES(counter.mu) { return counter.value > 0; }));
  counter.changed.WaitFor(counter.mu, std::chrono::milliseconds(1));  // nobody notifies
  EXPECT_EQ(counter.value, 0);
  // Still held: no other thread can take it.
  std::thread other([&counter] { EXPECT_FALSE(Free(counter.mu)); });
  other.join();
}

TEST(CondVarTest, APredicateThatThrowsLeavesTheMutexHeldByTheCaller) {
  Counter counter;
  MutexLock lock(counter.mu);
  EXPECT_THROW(counter.changed.Wait(counter.mu, []() -> bool { throw std::runtime_error("x"); }),
               std::runtime_error);
  std::thread other([&counter] { EXPECT_FALSE(Free(counter.mu)); });
  other.join();
  counter.value = 1;  // still ours
}

}  // namespace
}  // namespace posedb::core
