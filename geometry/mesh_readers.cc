#include "geometry/mesh_readers.h"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cstring>
#include <string>
#include <system_error>

namespace posedb::geometry {
namespace {

// PLY headers must end within this many bytes (as mesh_io.cc's check for assimp requires).
constexpr std::size_t kMaxPlyHeader = 1 << 16;

// Whitespace as isspace in the C locale, by table.
constexpr std::array<bool, 256> kSpace = [] {
  std::array<bool, 256> table{};
  for (unsigned char c : {' ', '\t', '\n', '\r', '\f', '\v'}) table[c] = true;
  return table;
}();

bool IsSpace(char c) { return kSpace[static_cast<unsigned char>(c)]; }

// Spaces within a line (OBJ's and PLY header's separators).
bool IsBlank(char c) { return c != '\n' && IsSpace(c); }

// Powers of ten that double holds exactly.
constexpr std::array<double, 23> kPowersOfTen = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                                 1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                                 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

// Eight ASCII digits at once (SWAR: SIMD within a register), as in fast_float (D. Lemire,
// "Number parsing at a gigabyte per second", 2021): the byte at the lowest address is the
// most significant digit, as a little-endian load puts it. An STL coordinate such as
// "19.9992592" is then two steps (2 and 7 digits) instead of nine.
constexpr std::uint64_t kEachByte = 0x0101010101010101ull;

// How many of the eight bytes of `word` (first byte lowest) are digits before the first
// other byte. A carry out of the + 6 can only start at a byte that is no digit, so it cannot
// change the answer for the digits before it.
int LeadingDigits(std::uint64_t word) {
  const std::uint64_t high = 0xF0 * kEachByte;
  const std::uint64_t nibbles = (word & high) | (((word + 6 * kEachByte) & high) >> 4);
  const std::uint64_t other = nibbles ^ (0x33 * kEachByte);  // zero bytes: '0' to '9'
  return other == 0 ? 8 : std::countr_zero(other) >> 3;
}

// The value of the first `count` (1 to 8) digit bytes of `word`.
std::uint64_t DigitsValue(std::uint64_t word, int count) {
  // Digits minus '0' borrow nothing; the bytes after them are shifted out, and the zeros
  // shifted in are leading zero digits.
  std::uint64_t v = (word - 0x30 * kEachByte) << (8 * (8 - count));
  v = v * 10 + (v >> 8);  // pairs of digits
  v = ((v & 0x000000FF000000FFull) * 0x000F424000000064ull +
       ((v >> 16) & 0x000000FF000000FFull) * 0x0000271000000001ull) >>
      32;
  return v & 0xFFFFFFFFu;
}

constexpr std::array<std::uint64_t, 9> kIntegerPowersOfTen = {
    1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000};

// Appends the run of digits at q to `significand` (wrapping past 19 digits, where the caller
// no longer uses it) and moves q past them; returns their count. One word covers the runs of
// up to seven digits that exporters write; longer runs go on a byte at a time. Inlined: the
// call would cost more than the digits.
[[gnu::always_inline]] inline int AccumulateDigits(const char*& q, const char* end,
                                                   std::uint64_t& significand) {
  int count = 0;
  if (std::endian::native == std::endian::little && end - q >= 8) {
    std::uint64_t word = 0;
    std::memcpy(&word, q, 8);
    count = LeadingDigits(word);
    if (count == 0) return 0;
    significand = significand * kIntegerPowersOfTen[count] + DigitsValue(word, count);
    q += count;
    if (count < 8) return count;
  }
  for (; q < end && *q >= '0' && *q <= '9'; ++q, ++count) {
    significand = significand * 10 + static_cast<unsigned>(*q - '0');
  }
  return count;
}

// The plain decimals exporters write ("-12.5", "3.25e-01"), correctly rounded to float
// without std::from_chars: Clinger's fast path (W. D. Clinger, "How to read floating point
// numbers accurately", PLDI 1990): a significand below 2^53 times or over an exact power of
// ten up to 10^22 is one correctly rounded double operation. Rounding that double to float
// is then exact unless the double lies exactly halfway between two floats (it cannot cross
// one, being the nearest double), so that case, long significands, large exponents and
// anything else (nan, inf, hex) go to std::from_chars. nullptr when there is no number.
const char* ParseFloat(const char* p, const char* end, float& out) {
  if (p < end && *p == '+' && p + 1 < end && *(p + 1) != '-') ++p;
  const char* const start = p;
  const bool negative = p < end && *p == '-';
  if (negative) ++p;
  std::uint64_t significand = 0;
  int digits = 0, exponent = 0;
  const char* q = p;
  digits += AccumulateDigits(q, end, significand);
  if (q < end && *q == '.') {
    const int fraction = AccumulateDigits(++q, end, significand);
    digits += fraction;
    exponent -= fraction;
  }
  bool fast = digits > 0 && digits <= 15;  // 10^15 < 2^53: no overflow, exact in double
  if (fast && q < end && (*q == 'e' || *q == 'E')) {
    const char* e = q + 1;
    const bool negative_exponent = e < end && *e == '-';
    if (e < end && (*e == '-' || *e == '+')) ++e;
    int value = 0;
    const char* digits_start = e;
    for (; e < end && *e >= '0' && *e <= '9' && value < 1000; ++e) value = value * 10 + (*e - '0');
    if (e == digits_start || (e < end && *e >= '0' && *e <= '9')) {
      fast = false;
    } else {
      exponent += negative_exponent ? -value : value;
      q = e;
    }
  }
  if (fast && exponent >= -22 && exponent <= 22) {
    double value = static_cast<double>(significand);
    value = exponent < 0 ? value / kPowersOfTen[-exponent] : value * kPowersOfTen[exponent];
    const std::uint64_t bits = std::bit_cast<std::uint64_t>(value);
    const bool halfway = (bits & 0x1FFFFFFFu) == 0x10000000u;
    // Within float's normal range (or zero), so that float's 24 bits are the double's top ones.
    if (!halfway && (value == 0 || (value >= 1e-37 && value <= 1e38))) {
      out = static_cast<float>(negative ? -value : value);
      return q;
    }
  }
  const auto [ptr, ec] = std::from_chars(start, end, out);
  return ec == std::errc() ? ptr : nullptr;
}

// A double rounded to float: what assimp does with PLY's double properties.
const char* ParseDoubleAsFloat(const char* p, const char* end, float& out) {
  if (p < end && *p == '+' && p + 1 < end && *(p + 1) != '-') ++p;
  double value = 0;
  const auto [ptr, ec] = std::from_chars(p, end, value);
  if (ec != std::errc()) return nullptr;
  out = static_cast<float>(value);
  return ptr;
}

const char* ParseInteger(const char* p, const char* end, long long& out) {
  if (p < end && *p == '+' && p + 1 < end && *(p + 1) != '-') ++p;
  const auto [ptr, ec] = std::from_chars(p, end, out);
  return ec == std::errc() ? ptr : nullptr;
}

// ---------------------------------------------------------------------------------------------
// STL

bool IsBinaryStlSize(std::string_view bytes) {
  if (bytes.size() < 84) return false;
  std::uint32_t facets = 0;
  std::memcpy(&facets, bytes.data() + 80, 4);
  return 84 + 50 * static_cast<std::uint64_t>(facets) == bytes.size();
}

float LittleEndianFloat(const char* p) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, p, 4);
  if constexpr (std::endian::native == std::endian::big) bits = __builtin_bswap32(bits);
  return std::bit_cast<float>(bits);
}

std::optional<MeshSoup> ReadBinaryStl(std::string_view bytes, std::size_t max_triangles) {
  std::uint32_t facets = 0;
  std::memcpy(&facets, bytes.data() + 80, 4);
  if (facets == 0 || facets > max_triangles) return std::nullopt;
  MeshSoup soup;
  soup.positions.resize(3 * static_cast<std::size_t>(facets));
  const char* facet = bytes.data() + 84;
  for (std::size_t f = 0; f < facets; ++f, facet += 50) {
    // After the facet normal (12 bytes): three corners of three float32.
    for (int k = 0; k < 9; ++k) {
      soup.positions[3 * f + k / 3][k % 3] = LittleEndianFloat(facet + 12 + 4 * k);
    }
  }
  return soup;
}

// The spaces that indent an exporter's lines, a word at a time.
const char* AfterIndentation(const char* p, const char* end) {
  if (std::endian::native != std::endian::little) return p;
  while (end - p >= 8) {
    std::uint64_t text = 0;
    std::memcpy(&text, p, 8);
    const std::uint64_t other = text ^ (0x20 * kEachByte);  // zero bytes: spaces
    if (other != 0) return p + (std::countr_zero(other) >> 3);
    p += 8;
  }
  return p;
}

// The first byte from p that is no whitespace (or end). Inlined: called between every two
// tokens, mostly to skip one space.
[[gnu::always_inline]] inline const char* AfterSpace(const char* p, const char* end) {
  while (p < end && IsSpace(*p)) {
    if (*p++ == '\n') p = AfterIndentation(p, end);
  }
  return p;
}

// An ASCII STL keyword (at most eight letters) as one word of its lower-case letters, first
// letter lowest, so that a token is matched in one comparison rather than a letter at a time.
struct StlKeyword {
  std::string_view text;
  std::uint64_t letters = 0;
  std::uint64_t mask = 0;  // 0xFF for each letter
  consteval explicit StlKeyword(std::string_view word) : text(word) {
    for (std::size_t i = 0; i < word.size(); ++i) {
      letters |= static_cast<std::uint64_t>(static_cast<unsigned char>(word[i])) << (8 * i);
      mask |= std::uint64_t{0xFF} << (8 * i);
    }
  }
};

constexpr StlKeyword kSolid("solid"), kFacet("facet"), kNormal("normal"), kOuter("outer"),
    kLoop("loop"), kVertex("vertex"), kEndloop("endloop"), kEndfacet("endfacet"),
    kEndsolid("endsolid");

// A cursor over whitespace-separated ASCII STL tokens.
class StlTokens {
 public:
  explicit StlTokens(std::string_view text) : p_(text.data()), end_(text.data() + text.size()) {}

  bool AtEnd() {
    SkipSpace();
    return p_ == end_;
  }
  // Whether the next token is `word` (lower case here, any case in the file); consumes it.
  bool Keyword(const StlKeyword& word) {
    SkipSpace();
    const std::size_t n = word.text.size();
    const auto left = static_cast<std::size_t>(end_ - p_);
    if (left < n) return false;
    if (std::endian::native == std::endian::little && left >= 8) {
      std::uint64_t text = 0;
      std::memcpy(&text, p_, 8);
      if (((text | 0x20 * kEachByte) & word.mask) != word.letters) return false;
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        if ((p_[i] | 0x20) != word.text[i]) return false;
      }
    }
    if (p_ + n < end_ && !IsSpace(p_[n])) return false;
    p_ += n;
    return true;
  }
  bool Float(float& out) {
    SkipSpace();
    const char* next = ParseFloat(p_, end_, out);
    if (next == nullptr || (next < end_ && !IsSpace(*next))) return false;
    p_ = next;
    return true;
  }
  // Skips one token; false at the end.
  bool SkipToken() {
    SkipSpace();
    if (p_ == end_) return false;
    while (p_ < end_ && !IsSpace(*p_)) ++p_;
    return true;
  }
  void SkipLine() {
    const void* newline = std::memchr(p_, '\n', static_cast<std::size_t>(end_ - p_));
    p_ = newline == nullptr ? end_ : static_cast<const char*>(newline) + 1;
  }

 private:
  void SkipSpace() { p_ = AfterSpace(p_, end_); }

  const char* p_;
  const char* end_;
};

std::optional<MeshSoup> ReadAsciiStl(std::string_view bytes, std::size_t max_triangles) {
  MeshSoup soup;
  // About 250 bytes per facet as exporters write them.
  soup.positions.reserve(3 * (bytes.size() / 200 + 1));
  StlTokens in(bytes);
  do {
    if (!in.Keyword(kSolid)) return std::nullopt;
    in.SkipLine();  // the solid's name
    while (in.Keyword(kFacet)) {
      // The normal is not used (nor checked: assimp does not either).
      if (!in.Keyword(kNormal) || !in.SkipToken() || !in.SkipToken() || !in.SkipToken()) {
        return std::nullopt;
      }
      if (!in.Keyword(kOuter) || !in.Keyword(kLoop)) return std::nullopt;
      for (int k = 0; k < 3; ++k) {
        std::array<float, 3>& p = soup.positions.emplace_back();
        if (!in.Keyword(kVertex) || !in.Float(p[0]) || !in.Float(p[1]) || !in.Float(p[2])) {
          return std::nullopt;
        }
      }
      // A fourth vertex (openscad's toomanyvertices.stl) fails here, as it must.
      if (!in.Keyword(kEndloop) || !in.Keyword(kEndfacet)) return std::nullopt;
      if (soup.positions.size() / 3 > max_triangles) return std::nullopt;
    }
    if (!in.Keyword(kEndsolid)) return std::nullopt;
    in.SkipLine();  // the solid's name again
  } while (!in.AtEnd());
  if (soup.positions.empty()) return std::nullopt;
  return soup;
}

bool LooksLikeAsciiStl(std::string_view bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && IsSpace(bytes[i])) ++i;
  if (bytes.size() - i < 5) return false;
  for (std::size_t k = 0; k < 5; ++k) {
    if ((bytes[i + k] | 0x20) != "solid"[k]) return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// OBJ

// The rest of an OBJ line from `p`: nothing but blanks and an optional comment.
bool AtLineEnd(const char*& p, const char* end) {
  while (p < end && IsBlank(*p)) ++p;
  return p == end || *p == '\n' || *p == '#';
}

const char* NextLine(const char* p, const char* end) {
  const void* newline = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
  return newline == nullptr ? end : static_cast<const char*>(newline) + 1;
}

// Whether the line at `p` starts with `word` followed by a blank or the line's end.
bool LineStartsWith(const char* p, const char* end, std::string_view word) {
  const std::size_t n = word.size();
  if (static_cast<std::size_t>(end - p) < n || std::memcmp(p, word.data(), n) != 0) return false;
  return p + n == end || IsBlank(p[n]) || p[n] == '\n';
}

std::optional<MeshSoup> ReadObjText(std::string_view bytes, std::size_t max_triangles) {
  MeshSoup soup;
  std::vector<long long> corners;
  const char* p = bytes.data();
  const char* const end = p + bytes.size();
  while (p < end) {
    while (p < end && IsSpace(*p)) ++p;
    if (p == end) break;
    if (LineStartsWith(p, end, "v")) {
      p += 1;
      std::array<float, 3>& v = soup.positions.emplace_back();
      for (float& x : v) {
        while (p < end && IsBlank(*p)) ++p;
        p = ParseFloat(p, end, x);
        if (p == nullptr || (p < end && !IsSpace(*p))) return std::nullopt;
      }
      // Optional vertex colours (r g b); a fourth coordinate (w) is left to assimp.
      if (!AtLineEnd(p, end)) {
        float rgb = 0;
        for (int k = 0; k < 3; ++k) {
          while (p < end && IsBlank(*p)) ++p;
          p = ParseFloat(p, end, rgb);
          if (p == nullptr || (p < end && !IsSpace(*p))) return std::nullopt;
        }
        if (!AtLineEnd(p, end)) return std::nullopt;
      }
    } else if (LineStartsWith(p, end, "f")) {
      p += 1;
      corners.clear();
      const long long defined = static_cast<long long>(soup.positions.size());
      while (!AtLineEnd(p, end)) {
        long long index = 0;
        p = ParseInteger(p, end, index);
        if (p == nullptr || index == 0) return std::nullopt;
        // The texture and normal indices of `i/t/n` and `i//n` are not used.
        if (p < end && *p == '/') {
          while (p < end && ((*p >= '0' && *p <= '9') || *p == '/' || *p == '-')) ++p;
        }
        if (p < end && !IsSpace(*p)) return std::nullopt;
        index = index < 0 ? defined + index : index - 1;
        if (index < 0 || index > UINT32_MAX) return std::nullopt;
        corners.push_back(index);
      }
      // Points and lines as faces are left to assimp, which reports them.
      if (corners.size() < 3) return std::nullopt;
      for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
        soup.triangles.push_back({static_cast<std::uint32_t>(corners[0]),
                                  static_cast<std::uint32_t>(corners[k]),
                                  static_cast<std::uint32_t>(corners[k + 1])});
      }
      if (soup.triangles.size() > max_triangles) return std::nullopt;
    } else if (*p == '#' || LineStartsWith(p, end, "vt") || LineStartsWith(p, end, "vn") ||
               LineStartsWith(p, end, "vp") || LineStartsWith(p, end, "g") ||
               LineStartsWith(p, end, "o") || LineStartsWith(p, end, "s") ||
               LineStartsWith(p, end, "usemtl") || LineStartsWith(p, end, "mtllib")) {
      // Not geometry; mtllib opens nothing here.
    } else {
      return std::nullopt;  // l, p, free-form surfaces, or not OBJ at all
    }
    p = NextLine(p, end);
  }
  if (soup.triangles.empty()) return std::nullopt;
  const std::uint32_t count = static_cast<std::uint32_t>(soup.positions.size());
  for (const auto& t : soup.triangles) {
    if (t[0] >= count || t[1] >= count || t[2] >= count) return std::nullopt;
  }
  return soup;
}

// ---------------------------------------------------------------------------------------------
// PLY

enum class PlyEncoding { kAscii, kLittleEndian, kBigEndian };

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::optional<PlyType> PlyTypeNamed(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType::kInt8;
  if (name == "uchar" || name == "uint8") return PlyType::kUint8;
  if (name == "short" || name == "int16") return PlyType::kInt16;
  if (name == "ushort" || name == "uint16") return PlyType::kUint16;
  if (name == "int" || name == "int32") return PlyType::kInt32;
  if (name == "uint" || name == "uint32") return PlyType::kUint32;
  if (name == "float" || name == "float32") return PlyType::kFloat32;
  if (name == "double" || name == "float64") return PlyType::kFloat64;
  return std::nullopt;
}

std::size_t PlySize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 1;
}

bool IsInteger(PlyType type) { return type != PlyType::kFloat32 && type != PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // the item type for a list
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

// Splits a header line into its blank-separated words.
std::vector<std::string_view> Words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsBlank(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !IsBlank(line[i])) ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::kAscii;
  std::vector<PlyElement> elements;
  std::size_t data_offset = 0;
};

std::optional<PlyHeader> ReadPlyHeader(std::string_view bytes) {
  PlyHeader header;
  std::size_t i = 0;
  bool first = true, has_format = false;
  while (true) {
    const std::size_t newline = bytes.find('\n', i);
    if (newline == std::string_view::npos || newline > kMaxPlyHeader) return std::nullopt;
    const std::vector<std::string_view> words = Words(bytes.substr(i, newline - i));
    i = newline + 1;
    if (first) {
      if (words.size() != 1 || words[0] != "ply") return std::nullopt;
      first = false;
      continue;
    }
    if (words.empty() || words[0] == "comment" || words[0] == "obj_info") continue;
    if (words[0] == "end_header" && words.size() == 1) break;
    if (words[0] == "format" && words.size() == 3 && words[2] == "1.0" && !has_format) {
      has_format = true;
      if (words[1] == "ascii") {
        header.encoding = PlyEncoding::kAscii;
      } else if (words[1] == "binary_little_endian") {
        header.encoding = PlyEncoding::kLittleEndian;
      } else if (words[1] == "binary_big_endian") {
        header.encoding = PlyEncoding::kBigEndian;
      } else {
        return std::nullopt;
      }
    } else if (words[0] == "element" && words.size() == 3) {
      PlyElement& element = header.elements.emplace_back();
      element.name = std::string(words[1]);
      const auto [ptr, ec] =
          std::from_chars(words[2].data(), words[2].data() + words[2].size(), element.count);
      if (ec != std::errc() || ptr != words[2].data() + words[2].size()) return std::nullopt;
      for (std::size_t e = 0; e + 1 < header.elements.size(); ++e) {
        if (header.elements[e].name == element.name) return std::nullopt;
      }
    } else if (words[0] == "property" && !header.elements.empty()) {
      PlyProperty property;
      if (words.size() == 3) {
        const std::optional<PlyType> type = PlyTypeNamed(words[1]);
        if (!type) return std::nullopt;
        property.type = *type;
        property.name = std::string(words[2]);
      } else if (words.size() == 5 && words[1] == "list") {
        const std::optional<PlyType> count_type = PlyTypeNamed(words[2]);
        const std::optional<PlyType> type = PlyTypeNamed(words[3]);
        if (!count_type || !type || !IsInteger(*count_type)) return std::nullopt;
        property.is_list = true;
        property.count_type = *count_type;
        property.type = *type;
        property.name = std::string(words[4]);
      } else {
        return std::nullopt;
      }
      header.elements.back().properties.push_back(std::move(property));
    } else {
      return std::nullopt;
    }
  }
  if (!has_format) return std::nullopt;
  header.data_offset = i;
  return header;
}

// Reads values of one encoding from the data section; every read is bounds-checked.
class PlyValues {
 public:
  PlyValues(std::string_view data, PlyEncoding encoding)
      : p_(data.data()), end_(data.data() + data.size()), encoding_(encoding) {}

  // A coordinate (float or double, rounded to float).
  bool Coordinate(PlyType type, float& out) {
    if (encoding_ == PlyEncoding::kAscii) {
      SkipSpace();
      const char* next =
          type == PlyType::kFloat64 ? ParseDoubleAsFloat(p_, end_, out) : ParseFloat(p_, end_, out);
      return Advance(next);
    }
    if (type == PlyType::kFloat32) {
      std::uint32_t bits = 0;
      if (!Binary(bits)) return false;
      out = std::bit_cast<float>(bits);
      return true;
    }
    std::uint64_t bits = 0;
    if (!Binary(bits)) return false;
    out = static_cast<float>(std::bit_cast<double>(bits));
    return true;
  }

  // An integer value (count or index); false when it is not an integer.
  bool Integer(PlyType type, long long& out) {
    if (encoding_ == PlyEncoding::kAscii) {
      SkipSpace();
      return Advance(ParseInteger(p_, end_, out));
    }
    switch (type) {
      case PlyType::kInt8:
        return BinaryAs<std::int8_t, std::uint8_t>(out);
      case PlyType::kUint8:
        return BinaryAs<std::uint8_t, std::uint8_t>(out);
      case PlyType::kInt16:
        return BinaryAs<std::int16_t, std::uint16_t>(out);
      case PlyType::kUint16:
        return BinaryAs<std::uint16_t, std::uint16_t>(out);
      case PlyType::kInt32:
        return BinaryAs<std::int32_t, std::uint32_t>(out);
      case PlyType::kUint32:
        return BinaryAs<std::uint32_t, std::uint32_t>(out);
      case PlyType::kFloat32:
      case PlyType::kFloat64:
        return false;
    }
    return false;
  }

  // Skips one value of `type`.
  bool Skip(PlyType type) {
    if (encoding_ == PlyEncoding::kAscii) {
      SkipSpace();
      const char* start = p_;
      while (p_ < end_ && !IsSpace(*p_)) ++p_;
      return p_ > start;
    }
    const std::size_t size = PlySize(type);
    if (static_cast<std::size_t>(end_ - p_) < size) return false;
    p_ += size;
    return true;
  }

  // Whether only whitespace (ascii) remains; binary files may carry trailing bytes.
  bool Finished() {
    if (encoding_ != PlyEncoding::kAscii) return true;
    SkipSpace();
    return p_ == end_;
  }

 private:
  void SkipSpace() { p_ = AfterSpace(p_, end_); }
  bool Advance(const char* next) {
    if (next == nullptr || (next < end_ && !IsSpace(*next))) return false;
    p_ = next;
    return true;
  }
  template <typename Bits>
  bool Binary(Bits& bits) {
    if (static_cast<std::size_t>(end_ - p_) < sizeof(Bits)) return false;
    std::memcpy(&bits, p_, sizeof(Bits));
    p_ += sizeof(Bits);
    const bool swap =
        (encoding_ == PlyEncoding::kBigEndian) != (std::endian::native == std::endian::big);
    if (swap && sizeof(Bits) > 1) {
      if constexpr (sizeof(Bits) == 2) bits = __builtin_bswap16(bits);
      if constexpr (sizeof(Bits) == 4) bits = __builtin_bswap32(bits);
      if constexpr (sizeof(Bits) == 8) bits = __builtin_bswap64(bits);
    }
    return true;
  }
  template <typename Value, typename Bits>
  bool BinaryAs(long long& out) {
    Bits bits = 0;
    if (!Binary(bits)) return false;
    out = static_cast<Value>(bits);
    return true;
  }

  const char* p_;
  const char* end_;
  PlyEncoding encoding_;
};

bool SkipProperty(PlyValues& in, const PlyProperty& property) {
  if (!property.is_list) return in.Skip(property.type);
  long long count = 0;
  if (!in.Integer(property.count_type, count) || count < 0) return false;
  for (long long k = 0; k < count; ++k) {
    if (!in.Skip(property.type)) return false;
  }
  return true;
}

bool ReadVertices(PlyValues& in, const PlyElement& element, std::size_t bytes, MeshSoup& soup) {
  int axis_of[3] = {-1, -1, -1};  // property index of x, y, z
  for (std::size_t k = 0; k < element.properties.size(); ++k) {
    const PlyProperty& property = element.properties[k];
    const int axis = property.name == "x"   ? 0
                     : property.name == "y" ? 1
                     : property.name == "z" ? 2
                                            : -1;
    if (axis < 0) continue;
    if (property.is_list || IsInteger(property.type) || axis_of[axis] >= 0) return false;
    axis_of[axis] = static_cast<int>(k);
  }
  if (axis_of[0] < 0 || axis_of[1] < 0 || axis_of[2] < 0) return false;
  // Every vertex takes at least a byte: a larger count is a lie, refused before allocating.
  if (element.count > bytes) return false;
  soup.positions.resize(element.count);
  for (std::array<float, 3>& p : soup.positions) {
    for (std::size_t k = 0; k < element.properties.size(); ++k) {
      const PlyProperty& property = element.properties[k];
      const int axis = static_cast<int>(k) == axis_of[0]   ? 0
                       : static_cast<int>(k) == axis_of[1] ? 1
                       : static_cast<int>(k) == axis_of[2] ? 2
                                                           : -1;
      const bool ok =
          axis >= 0 ? in.Coordinate(property.type, p[axis]) : SkipProperty(in, property);
      if (!ok) return false;
    }
  }
  return true;
}

bool ReadFaces(PlyValues& in, const PlyElement& element, std::size_t bytes,
               std::size_t max_triangles, MeshSoup& soup) {
  int indices = -1;
  for (std::size_t k = 0; k < element.properties.size(); ++k) {
    const PlyProperty& property = element.properties[k];
    if (property.name != "vertex_indices" && property.name != "vertex_index") continue;
    if (!property.is_list || !IsInteger(property.type) || indices >= 0) return false;
    indices = static_cast<int>(k);
  }
  if (indices < 0 || element.count > bytes) return false;
  soup.triangles.reserve(element.count);
  std::vector<long long> corners;
  for (std::uint64_t f = 0; f < element.count; ++f) {
    for (std::size_t k = 0; k < element.properties.size(); ++k) {
      const PlyProperty& property = element.properties[k];
      if (static_cast<int>(k) != indices) {
        if (!SkipProperty(in, property)) return false;
        continue;
      }
      long long count = 0;
      if (!in.Integer(property.count_type, count) || count < 3 ||
          static_cast<std::uint64_t>(count) > bytes) {
        return false;  // points and lines as faces are left to assimp
      }
      corners.resize(static_cast<std::size_t>(count));
      for (long long& index : corners) {
        if (!in.Integer(property.type, index) || index < 0 || index > UINT32_MAX) return false;
      }
      for (std::size_t c = 1; c + 1 < corners.size(); ++c) {
        soup.triangles.push_back({static_cast<std::uint32_t>(corners[0]),
                                  static_cast<std::uint32_t>(corners[c]),
                                  static_cast<std::uint32_t>(corners[c + 1])});
      }
      if (soup.triangles.size() > max_triangles) return false;
    }
  }
  return true;
}

std::optional<MeshSoup> ReadPlyData(std::string_view bytes, std::size_t max_triangles) {
  const std::optional<PlyHeader> header = ReadPlyHeader(bytes);
  if (!header) return std::nullopt;
  PlyValues in(bytes.substr(header->data_offset), header->encoding);
  MeshSoup soup;
  bool has_vertices = false, has_faces = false;
  for (const PlyElement& element : header->elements) {
    if (element.name == "vertex") {
      if (!ReadVertices(in, element, bytes.size(), soup)) return std::nullopt;
      has_vertices = true;
    } else if (element.name == "face") {
      if (!ReadFaces(in, element, bytes.size(), max_triangles, soup)) return std::nullopt;
      has_faces = true;
    } else {
      // Tristrips would be triangles that these readers leave to assimp.
      if (element.name == "tristrips" || element.count > bytes.size()) return std::nullopt;
      for (std::uint64_t i = 0; i < element.count; ++i) {
        for (const PlyProperty& property : element.properties) {
          if (!SkipProperty(in, property)) return std::nullopt;
        }
      }
    }
  }
  if (!has_vertices || !has_faces || soup.triangles.empty() || !in.Finished()) {
    return std::nullopt;
  }
  const std::uint32_t count = static_cast<std::uint32_t>(soup.positions.size());
  for (const auto& t : soup.triangles) {
    if (t[0] >= count || t[1] >= count || t[2] >= count) return std::nullopt;
  }
  return soup;
}

}  // namespace

std::optional<MeshSoup> ReadStlSoup(std::string_view bytes, std::size_t max_triangles) {
  // The size decides first, as in assimp: a binary header may start with "solid" too.
  if (IsBinaryStlSize(bytes)) return ReadBinaryStl(bytes, max_triangles);
  if (LooksLikeAsciiStl(bytes)) return ReadAsciiStl(bytes, max_triangles);
  return std::nullopt;
}

std::optional<MeshSoup> ReadObjSoup(std::string_view bytes, std::size_t max_triangles) {
  return ReadObjText(bytes, max_triangles);
}

std::optional<MeshSoup> ReadPlySoup(std::string_view bytes, std::size_t max_triangles) {
  return ReadPlyData(bytes, max_triangles);
}

}  // namespace posedb::geometry
