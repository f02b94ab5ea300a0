#include "tests/support/test_paths.h"

#include "tests/support/cad_parts.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace posedb::testing {
namespace {

std::vector<std::string> SplitTabs(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream stream(line);
  while (std::getline(stream, field, '\t')) fields.push_back(field);
  if (!line.empty() && line.back() == '\t') fields.emplace_back();
  return fields;
}

int ParseCount(const std::string& text) {
  if (text.empty()) return -1;
  char* end = nullptr;
  const long value = std::strtol(text.c_str(), &end, 10);
  return (end != nullptr && *end == '\0') ? static_cast<int>(value) : -1;
}

}  // namespace

std::string MeshCorpusDir() { return POSEDB_TEST_DATA_DIR; }

std::string CorpusMesh(std::string_view relative_path) {
  return MeshCorpusDir() + "/meshes/" + std::string(relative_path);
}

std::string TestDataFile(std::string_view name) {
  return std::string(POSEDB_TEST_DATA_DIR) + "/" + std::string(name);
}

std::string PosedbBinary() { return POSEDB_BINARY; }

std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

void WriteFileBytes(const std::string& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path);
}

TempDir::TempDir() {
  const char* base = std::getenv("TMPDIR");
  std::string pattern = std::string(base != nullptr ? base : "/tmp") + "/posedb-test-XXXXXX";
  if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

std::vector<ManifestRow> ReadManifest() {
  std::ifstream in(MeshCorpusDir() + "/manifest.tsv");
  if (!in) throw std::runtime_error("manifest.tsv not found under " + MeshCorpusDir());
  std::vector<ManifestRow> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    const std::vector<std::string> f = SplitTabs(line);
    if (f.size() < 21) throw std::runtime_error("manifest.tsv: short row: " + line);
    ManifestRow row;
    row.path = f[0];
    row.group = f[1];
    row.format = f[2];
    row.role = f[3];
    row.status = f[5];
    row.vertices = ParseCount(f[6]);
    row.triangles = ParseCount(f[7]);
    row.degenerate = ParseCount(f[8]);
    row.boundary = ParseCount(f[9]);
    row.nonmanifold = ParseCount(f[10]);
    row.misoriented = ParseCount(f[11]);
    row.components = ParseCount(f[12]);
    row.hull_vertices = ParseCount(f[13]);
    row.closed = f[14];
    row.oriented = f[15];
    row.volume = f[16].empty() ? 0.0 : std::strtod(f[16].c_str(), nullptr);
    row.assimp = f[17];
    row.purpose = f[18];
    row.source = f[19];
    row.licence = f[20];
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<CuboidRollRow> ReadCuboidRollSeries() {
  std::ifstream in(TestDataFile("landing/cuboid_rolls.csv"));
  std::vector<CuboidRollRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'x') continue;  // comments, the header
    std::istringstream fields(line);
    CuboidRollRow row;
    char comma = 0;
    fields >> row.x_over_y >> comma >> row.measured;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace posedb::testing

namespace posedb::testing::cad_parts {

std::string CadPartsDir() { return POSEDB_CAD_PARTS_DIR; }
std::string CadPart(const std::string& name) { return CadPartsDir() + "/" + name; }

}  // namespace posedb::testing::cad_parts
