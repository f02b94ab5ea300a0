// Random bytes and hex from the kernel: lengths, the hex alphabet, uniqueness, and every byte
// value turning up.
#include "core/random.h"

#include <array>
#include <cstdint>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace posedb::core {
namespace {

TEST(RandomTest, HexHasTwoLowercaseDigitsPerByte) {
  for (size_t bytes : {0, 1, 8, 20, 33}) {
    const std::string hex = RandomHex(bytes);
    EXPECT_EQ(hex.size(), 2 * bytes);
    EXPECT_EQ(hex.find_first_not_of("0123456789abcdef"), std::string::npos) << hex;
  }
}

TEST(RandomTest, TenThousandIdsAreDistinct) {
  std::set<std::string> seen;
  for (int i = 0; i < 10000; ++i) seen.insert(RandomHex(8));
  EXPECT_EQ(seen.size(), 10000u);
}

TEST(RandomTest, ThreadsGetDistinctValues) {
  constexpr int kThreads = 4;
  constexpr int kEach = 1000;
  std::vector<std::vector<std::string>> results(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&results, t] {
      for (int i = 0; i < kEach; ++i) results[t].push_back(RandomHex(8));
    });
  }
  for (std::thread& thread : threads) thread.join();
  std::set<std::string> seen;
  for (const auto& result : results) seen.insert(result.begin(), result.end());
  EXPECT_EQ(seen.size(), static_cast<size_t>(kThreads * kEach));
}

// 64 KiB of uniform bytes miss one of the 256 values with probability about 256 * e^-256.
TEST(RandomTest, BytesCoverEveryValueAndEveryHexDigit) {
  std::vector<std::uint8_t> bytes(64 << 10);
  RandomBytes(bytes.data(), bytes.size());
  std::array<int, 256> counts{};
  for (std::uint8_t b : bytes) ++counts[b];
  for (int value = 0; value < 256; ++value) EXPECT_GT(counts[value], 0) << value;
  const std::string hex = RandomHex(4096);
  for (char digit : std::string("0123456789abcdef")) {
    EXPECT_NE(hex.find(digit), std::string::npos) << digit;
  }
}

TEST(RandomTest, LargeRequestsAreFilledCompletely) {
  // More than getrandom's 32 MiB a call would be slow here; 1 MiB still spans many pages.
  std::vector<std::uint8_t> bytes(1 << 20, 0);
  RandomBytes(bytes.data(), bytes.size());
  // The last 4 KiB all zero would mean the request was cut short.
  int nonzero = 0;
  for (size_t i = bytes.size() - 4096; i < bytes.size(); ++i) nonzero += bytes[i] != 0;
  EXPECT_GT(nonzero, 3500);
  RandomBytes(nullptr, 0);  // nothing to fill
}

}  // namespace
}  // namespace posedb::core
