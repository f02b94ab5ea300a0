#include "tests/support/stl_writer.h"

#include <cstdint>
#include <cstring>
#include <sstream>

#include <Eigen/Geometry>

#include "tests/support/test_paths.h"

namespace posedb::testing {
namespace {

void AppendFloat(std::string& out, double value) {
  const float f = static_cast<float>(value);
  char bytes[4];
  std::memcpy(bytes, &f, 4);
  out.append(bytes, 4);
}

Eigen::Vector3d FacetNormal(const geometry::TriangleMesh& mesh, const geometry::Triangle& t) {
  const Eigen::Vector3d n =
      (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
  return n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
}

}  // namespace

std::string EncodeBinaryStl(const geometry::TriangleMesh& mesh) {
  std::string out(80, ' ');
  out.replace(0, 18, "posedb test mesh  ");
  const auto count = static_cast<std::uint32_t>(mesh.triangles.size());
  char count_bytes[4];
  std::memcpy(count_bytes, &count, 4);
  out.append(count_bytes, 4);
  for (const geometry::Triangle& t : mesh.triangles) {
    const Eigen::Vector3d n = FacetNormal(mesh, t);
    for (int k = 0; k < 3; ++k) AppendFloat(out, n[k]);
    for (int corner = 0; corner < 3; ++corner) {
      for (int k = 0; k < 3; ++k) AppendFloat(out, mesh.vertices[t[corner]][k]);
    }
    out.append(2, '\0');
  }
  return out;
}

std::string EncodeAsciiStl(const geometry::TriangleMesh& mesh, const std::string& name) {
  std::ostringstream out;
  out.precision(9);
  out << "solid " << name << "\n";
  for (const geometry::Triangle& t : mesh.triangles) {
    const Eigen::Vector3d n = FacetNormal(mesh, t);
    out << "  facet normal " << n.x() << " " << n.y() << " " << n.z() << "\n    outer loop\n";
    for (int corner = 0; corner < 3; ++corner) {
      const Eigen::Vector3d& p = mesh.vertices[t[corner]];
      out << "      vertex " << p.x() << " " << p.y() << " " << p.z() << "\n";
    }
    out << "    endloop\n  endfacet\n";
  }
  out << "endsolid " << name << "\n";
  return out.str();
}

void WriteBinaryStl(const std::string& path, const geometry::TriangleMesh& mesh) {
  WriteFileBytes(path, EncodeBinaryStl(mesh));
}

void WriteAsciiStl(const std::string& path, const geometry::TriangleMesh& mesh) {
  WriteFileBytes(path, EncodeAsciiStl(mesh));
}

}  // namespace posedb::testing
