#pragma once

#include <string>
#include <string_view>
#include <vector>

// Where the tests find their data and the posedb binary, and scratch directories.
namespace posedb::testing {

// tests/data: the curated third-party mesh corpus (meshes/, manifest.tsv) and small files.
std::string MeshCorpusDir();
// A file under tests/data/meshes, e.g. CorpusMesh("debian-cgal-data/corner.off").
std::string CorpusMesh(std::string_view relative_path);
// A file under tests/data.
std::string TestDataFile(std::string_view name);
// The built posedb executable.
std::string PosedbBinary();

std::string ReadFileBytes(const std::string& path);
void WriteFileBytes(const std::string& path, std::string_view bytes);

// A fresh directory under $TMPDIR, removed with its contents on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(std::string_view name) const { return path_ + "/" + std::string(name); }

 private:
  std::string path_;
};

// One row of tests/data/manifest.tsv: the expected facts about one file.
struct ManifestRow {
  std::string path;  // relative to the testdata folder: "meshes/..."
  std::string group;
  std::string format;
  std::string role;
  std::string status;  // "OK" or "ERROR"
  int vertices = -1;   // -1 where the manifest has no number
  int triangles = -1;
  int degenerate = -1;
  int boundary = -1;
  int nonmanifold = -1;
  int misoriented = -1;
  int components = -1;
  int hull_vertices = -1;
  std::string closed;  // "yes" / "no" / ""
  std::string oriented;
  double volume = 0;
  std::string assimp;  // "ok", "fail", "CRASH(-11)", ...
  std::string purpose;
  std::string source;
  std::string licence;
};

std::vector<ManifestRow> ReadManifest();

// One cuboid of the measured series in tests/data/landing/cuboid_rolls.csv: square cross
// section y x y, length x; the measured frequency of landing on a square face.
struct CuboidRollRow {
  double x_over_y = 0;
  double measured = 0;
};

std::vector<CuboidRollRow> ReadCuboidRollSeries();

}  // namespace posedb::testing
