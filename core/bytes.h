#pragma once

#include <bit>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

// Numbers and strings as bytes in explicit little-endian order, whatever the host's: the one
// binary codec, for persisted formats (the match index) and wire formats (the mesh-parser
// sandbox).
namespace posedb::core {

// What ByteWriter::Put and ByteReader::Get encode: an integer (not bool) or an IEEE-754 float or
// double, as sizeof(T) bytes, least significant first.
template <typename T>
concept LittleEndianNumber = (std::is_integral_v<T> && !std::is_same_v<T, bool>) ||
                             ((std::is_same_v<T, float> ||
                               std::is_same_v<T, double>)&&std::numeric_limits<T>::is_iec559);

namespace internal {

template <size_t kBytes>
struct UnsignedOfSize;
template <>
struct UnsignedOfSize<1> {
  using type = std::uint8_t;
};
template <>
struct UnsignedOfSize<2> {
  using type = std::uint16_t;
};
template <>
struct UnsignedOfSize<4> {
  using type = std::uint32_t;
};
template <>
struct UnsignedOfSize<8> {
  using type = std::uint64_t;
};

// The shifts say the byte order; compilers turn them into one plain store or load on a
// little-endian host and a byte swap on a big-endian one.
template <LittleEndianNumber T>
void StoreLittleEndian(T value, unsigned char* out) {
  using U = typename UnsignedOfSize<sizeof(T)>::type;
  const U bits = std::bit_cast<U>(value);
  for (size_t i = 0; i < sizeof(T); ++i) out[i] = static_cast<unsigned char>(bits >> (8 * i));
}

template <LittleEndianNumber T>
T LoadLittleEndian(const unsigned char* in) {
  using U = typename UnsignedOfSize<sizeof(T)>::type;
  U bits = 0;
  for (size_t i = 0; i < sizeof(T); ++i) bits = static_cast<U>(bits | U{in[i]} << (8 * i));
  return std::bit_cast<T>(bits);
}

}  // namespace internal

// Appends encoded values to a byte string. Thread-compatible.
class ByteWriter {
 public:
  ByteWriter() = default;
  // Reserves `expected_bytes` at once: a large message grown by doubling is copied twice over.
  explicit ByteWriter(size_t expected_bytes) { out_.reserve(expected_bytes); }

  // `value` as sizeof(T) little-endian bytes.
  template <LittleEndianNumber T>
  void Put(T value) {
    unsigned char bytes[sizeof(T)];
    internal::StoreLittleEndian(value, bytes);
    out_.append(reinterpret_cast<const char*>(bytes), sizeof(T));
  }

  // `count` values, each as Put writes it (one copy on a little-endian host).
  template <LittleEndianNumber T>
  void PutArray(const T* values, size_t count) {
    if constexpr (std::endian::native == std::endian::little) {
      out_.append(reinterpret_cast<const char*>(values), count * sizeof(T));
    } else {
      for (size_t i = 0; i < count; ++i) Put(values[i]);
    }
  }

  // The byte count as a uint32, then the bytes; `text` must be shorter than 4 GiB.
  void PutString(std::string_view text) {
    Put<std::uint32_t>(static_cast<std::uint32_t>(text.size()));
    out_.append(text);
  }

  // Bytes as they are (magic words, bit masks).
  void PutBytes(const void* data, size_t size) {
    out_.append(static_cast<const char*>(data), size);
  }

  size_t size() const { return out_.size(); }
  std::string& str() { return out_; }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

// Reads what ByteWriter wrote, borrowing `in`. A read past the end (or a string longer than
// its limit) sets failed() for good: that read and every later one return false or zero and
// leave their outputs unchanged. Thread-compatible.
class ByteReader {
 public:
  explicit ByteReader(std::string_view in) : in_(in) {}

  // A value as Put wrote it; false when fewer than sizeof(T) bytes remain.
  template <LittleEndianNumber T>
  bool Get(T* value) {
    const unsigned char* bytes = nullptr;
    if (!Take(sizeof(T), &bytes)) return false;
    *value = internal::LoadLittleEndian<T>(bytes);
    return true;
  }

  // A value as Put wrote it; T{} after a failure.
  template <LittleEndianNumber T>
  T Get() {
    T value{};
    Get(&value);
    return value;
  }

  // `count` values as PutArray wrote them; false when fewer bytes remain.
  template <LittleEndianNumber T>
  bool GetArray(T* values, size_t count) {
    if (count > remaining() / sizeof(T)) return Fail();
    const unsigned char* bytes = nullptr;
    if (!Take(count * sizeof(T), &bytes)) return false;
    if constexpr (std::endian::native == std::endian::little) {
      if (count > 0) std::memcpy(values, bytes, count * sizeof(T));
    } else {
      for (size_t i = 0; i < count; ++i) {
        values[i] = internal::LoadLittleEndian<T>(bytes + i * sizeof(T));
      }
    }
    return true;
  }

  // A string as PutString wrote it; false when it is cut short or longer than `max_size`.
  bool GetString(std::string* text, size_t max_size = std::numeric_limits<size_t>::max()) {
    std::uint32_t size = 0;
    if (!Get(&size)) return false;
    if (size > max_size) return Fail();
    const unsigned char* bytes = nullptr;
    if (!Take(size, &bytes)) return false;
    text->assign(reinterpret_cast<const char*>(bytes), size);
    return true;
  }

  // A string as PutString wrote it; empty after a failure.
  std::string GetString(size_t max_size = std::numeric_limits<size_t>::max()) {
    std::string text;
    GetString(&text, max_size);
    return text;
  }

  // `size` bytes as they are; false when fewer remain.
  bool GetBytes(void* data, size_t size) {
    const unsigned char* bytes = nullptr;
    if (!Take(size, &bytes)) return false;
    if (size > 0) std::memcpy(data, bytes, size);
    return true;
  }

  size_t remaining() const { return in_.size() - pos_; }
  // Every byte read, and no read failed.
  bool done() const { return !failed_ && pos_ == in_.size(); }
  bool failed() const { return failed_; }

 private:
  bool Fail() {
    failed_ = true;
    return false;
  }

  // Points `bytes` at the next `size` bytes and consumes them; false (and failed) when fewer
  // remain or a read failed before.
  bool Take(size_t size, const unsigned char** bytes) {
    if (failed_ || size > remaining()) return Fail();
    *bytes = reinterpret_cast<const unsigned char*>(in_.data()) + pos_;
    pos_ += size;
    return true;
  }

  std::string_view in_;
  size_t pos_ = 0;
  bool failed_ = false;
};

}  // namespace posedb::core
