#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "geometry/mesh.h"

// Closed, outward-oriented test solids with known answers, in mm.
namespace posedb::testing {

// Axis-aligned box [0,sx] x [0,sy] x [0,sz].
geometry::TriangleMesh Box(double sx, double sy, double sz);

// Regular tetrahedron with the given edge length, centred at the origin.
geometry::TriangleMesh RegularTetrahedron(double edge);

// Cylinder of `segments` flat sides around the z axis, from z = 0 to z = height; the polygon's
// vertices lie on the circle of `radius`.
geometry::TriangleMesh Cylinder(double radius, double height, int segments);

// Prism: the simple polygon `profile_yz` (counter-clockwise in the y-z plane) extruded along x
// from 0 to `length`.
geometry::TriangleMesh ExtrudedProfile(const std::vector<Eigen::Vector2d>& profile_yz,
                                       double length);

// Turned part: the closed polygon `profile_rz` (radius r > 0, height z; either winding) revolved
// about the z axis in `segments` steps, as OpenSCAD's rotate_extrude makes it: profile size
// times `segments` vertices, twice that many triangles, outward normals.
geometry::TriangleMesh RevolvedProfile(const std::vector<Eigen::Vector2d>& profile_rz,
                                       int segments);

// A V-belt pulley 40 mm across and 12 mm tall with an 8 mm bore, a profile of 37 points (its
// groove a circular arc of 31) revolved in `segments` steps: 730 give 27,010 vertices, the
// OpenSCAD export of issue 18.
geometry::TriangleMesh Pulley(int segments);

// L bracket of two plates: a horizontal leg of `leg_y` along y and a vertical leg of `leg_z`
// along z, both `thickness` thick, `width` long along x. Profile corners (y, z): (0,0),
// (leg_y,0), (leg_y,t), (t,t), (t,leg_z), (0,leg_z).
geometry::TriangleMesh LBracket(double leg_y, double leg_z, double thickness, double width);

// Hexagonal nut: across-flats `across_flats`, height `thickness` along z (from 0), a round
// bore of `bore_diameter` with `bore_segments` sides (a multiple of 6). Corners at 0, 60, ...
// degrees, so the flats face 30, 90, ... degrees.
geometry::TriangleMesh HexNut(double across_flats, double thickness, double bore_diameter,
                              int bore_segments = 36);

// Box whose faces are subdivided into cells of about `cell_mm` and whose vertices are each
// moved by a uniform random offset in [-jitter_mm, jitter_mm]^3, like a 3D scan.
geometry::TriangleMesh ScannedBox(double sx, double sy, double sz, double cell_mm, double jitter_mm,
                                  std::uint32_t seed);

// UV sphere-like convex polyhedron: `rings` x `segments`, radius r, centred at the origin.
geometry::TriangleMesh UvSphere(double radius, int rings, int segments);

// The mesh with every vertex moved by X (p' = X * p).
geometry::TriangleMesh Transformed(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& X);

// The mesh with every triangle's winding reversed (inside out).
geometry::TriangleMesh Inverted(const geometry::TriangleMesh& mesh);

// Two meshes in one (disjoint vertex sets).
geometry::TriangleMesh Concatenated(const geometry::TriangleMesh& a,
                                    const geometry::TriangleMesh& b);

}  // namespace posedb::testing
