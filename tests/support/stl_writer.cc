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

std::string EncodeObj(const geometry::TriangleMesh& mesh) {
  std::ostringstream out;
  out.precision(9);
  out << "# posedb test mesh\n";
  for (const Eigen::Vector3d& p : mesh.vertices) {
    out << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
  }
  for (const geometry::Triangle& t : mesh.triangles) {
    out << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  }
  return out.str();
}

std::string EncodePly(const geometry::TriangleMesh& mesh, PlyEncoding encoding) {
  std::ostringstream out;
  out.precision(9);
  out << "ply\nformat " << (encoding == PlyEncoding::kAscii ? "ascii" : "binary_little_endian")
      << " 1.0\ncomment posedb test mesh\nelement vertex " << mesh.vertices.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nelement face "
      << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  if (encoding == PlyEncoding::kAscii) {
    for (const Eigen::Vector3d& p : mesh.vertices) {
      out << p.x() << " " << p.y() << " " << p.z() << "\n";
    }
    for (const geometry::Triangle& t : mesh.triangles) {
      out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
    }
    return out.str();
  }
  std::string bytes = out.str();
  for (const Eigen::Vector3d& p : mesh.vertices) {
    for (int k = 0; k < 3; ++k) AppendFloat(bytes, p[k]);
  }
  for (const geometry::Triangle& t : mesh.triangles) {
    bytes.push_back(3);
    for (int v : t) {
      const auto index = static_cast<std::int32_t>(v);
      char index_bytes[4];
      std::memcpy(index_bytes, &index, 4);
      bytes.append(index_bytes, 4);
    }
  }
  return bytes;
}

void WriteBinaryStl(const std::string& path, const geometry::TriangleMesh& mesh) {
  WriteFileBytes(path, EncodeBinaryStl(mesh));
}

void WriteAsciiStl(const std::string& path, const geometry::TriangleMesh& mesh) {
  WriteFileBytes(path, EncodeAsciiStl(mesh));
}

}  // namespace posedb::testing
