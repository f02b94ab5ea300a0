// Writes the CAD test parts with OpenCASCADE itself (issue 20): `make_cad_parts DIR`. The
// build runs it once into build/tests/cad_parts (tests/support/CMakeLists.txt), so that no
// test executable links OCCT. The parts and their exact figures are in
// tests/support/cad_parts.h; every length here is in mm, and a file "in inches" is written in
// inches by OCCT's writers (which scale from mm).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <BRepAlgoAPI_Cut.hxx>
#include <BRepBuilderAPI_MakeFace.hxx>
#include <BRepBuilderAPI_MakePolygon.hxx>
#include <BRepBuilderAPI_Sewing.hxx>
#include <BRepMesh_IncrementalMesh.hxx>
#include <BRepPrimAPI_MakeBox.hxx>
#include <BRepPrimAPI_MakeCylinder.hxx>
#include <BRepPrimAPI_MakePrism.hxx>
#include <BRepTools.hxx>
#include <BRep_Builder.hxx>
#include <IGESControl_Controller.hxx>
#include <IGESControl_Writer.hxx>
#include <Interface_Static.hxx>
#include <Message.hxx>
#include <Message_Messenger.hxx>
#include <STEPControl_Writer.hxx>
#include <StlAPI_Writer.hxx>
#include <TopExp_Explorer.hxx>
#include <TopoDS.hxx>
#include <TopoDS_Compound.hxx>
#include <gp_Ax2.hxx>
#include <gp_Pnt.hxx>
#include <gp_Vec.hxx>

#include "tests/support/cad_parts.h"

namespace {

using namespace posedb::testing::cad_parts;  // NOLINT(google-build-using-namespace)

TopoDS_Shape Box() { return BRepPrimAPI_MakeBox(kBoxX, kBoxY, kBoxZ).Shape(); }

TopoDS_Shape Cylinder() {
  return BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), kCylinderRadius,
                                  kCylinderHeight)
      .Shape();
}

// An L profile in the x-z plane, extruded along y, with a hole through its base.
TopoDS_Shape LBracket() {
  BRepBuilderAPI_MakePolygon profile;
  profile.Add(gp_Pnt(0, 0, 0));
  profile.Add(gp_Pnt(kLLength, 0, 0));
  profile.Add(gp_Pnt(kLLength, 0, kLThickness));
  profile.Add(gp_Pnt(kLThickness, 0, kLThickness));
  profile.Add(gp_Pnt(kLThickness, 0, kLHeight));
  profile.Add(gp_Pnt(0, 0, kLHeight));
  profile.Close();
  const TopoDS_Face face = BRepBuilderAPI_MakeFace(profile.Wire());
  const TopoDS_Shape prism = BRepPrimAPI_MakePrism(face, gp_Vec(0, kLWidth, 0)).Shape();
  const TopoDS_Shape hole =
      BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(kLHoleX, kLHoleY, -1), gp_Dir(0, 0, 1)), kLHoleRadius,
                               kLThickness + 2)
          .Shape();
  return BRepAlgoAPI_Cut(prism, hole).Shape();
}

TopoDS_Shape TwoBoxes() {
  BRep_Builder builder;
  TopoDS_Compound both;
  builder.MakeCompound(both);
  builder.Add(both, Box());
  builder.Add(both, BRepPrimAPI_MakeBox(gp_Pnt(kAssemblyGap, 0, 0), kBoxX, kBoxY, kBoxZ).Shape());
  return both;
}

// The box without its top face, sewn into one open shell.
TopoDS_Shape OpenShell() {
  BRepBuilderAPI_Sewing sewing;
  int face = 0;
  for (TopExp_Explorer it(Box(), TopAbs_FACE); it.More(); it.Next(), ++face) {
    if (face != 5) sewing.Add(it.Current());
  }
  sewing.Perform();
  return sewing.SewedShape();
}

bool WriteStep(const TopoDS_Shape& shape, const std::string& path, const char* unit) {
  Interface_Static::SetCVal("write.step.unit", unit);
  STEPControl_Writer writer;
  if (writer.Transfer(shape, STEPControl_AsIs) != IFSelect_RetDone) return false;
  return writer.Write(path.c_str()) == IFSelect_RetDone;
}

bool WriteIges(const TopoDS_Shape& shape, const std::string& path, const char* unit) {
  IGESControl_Controller::Init();
  IGESControl_Writer writer(unit, /*modecr=*/1);  // 1: B-rep solids, not trimmed surfaces
  writer.AddShape(shape);
  writer.ComputeModel();
  return writer.Write(path.c_str());
}

bool WriteBrep(const TopoDS_Shape& shape, const std::string& path) {
  return BRepTools::Write(shape, path.c_str());
}

// A fine binary STL of the part (0.01 mm, 0.5 degrees), the reference the STEP read is
// compared with.
bool WriteFineStl(const TopoDS_Shape& shape, const std::string& path) {
  BRepMesh_IncrementalMesh mesh(shape, 0.01, false, 0.5 * M_PI / 180.0);
  StlAPI_Writer writer;
  writer.ASCIIMode() = false;
  return writer.Write(shape, path.c_str());
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

bool Spit(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_cad_parts DIR\n");
    return 2;
  }
  Message::DefaultMessenger()->ChangePrinters().Clear();
  const std::string dir = argv[1];
  const auto at = [&dir](const char* name) { return dir + "/" + name; };
  const TopoDS_Shape bracket = LBracket();
  bool ok =
      WriteStep(Box(), at(kBoxMmStep), "MM") && WriteStep(Box(), at(kBoxInStep), "INCH") &&
      WriteStep(Cylinder(), at(kCylinderMmStep), "MM") &&
      WriteStep(bracket, at(kBracketMmStep), "MM") &&
      WriteStep(bracket, at(kBracketInStep), "INCH") &&
      WriteIges(bracket, at(kBracketMmIges), "MM") &&
      WriteIges(bracket, at(kBracketInIges), "INCH") &&
      WriteIges(Cylinder(), at(kCylinderMmIges), "MM") && WriteBrep(bracket, at(kBracketBrep)) &&
      WriteStep(TwoBoxes(), at(kAssemblyStep), "MM") &&
      WriteStep(OpenShell(), at(kOpenShellStep), "MM") &&
      WriteFineStl(bracket, at(kBracketFineStl)) && WriteFineStl(Cylinder(), at(kCylinderFineStl));
  // A truncated file (the first half) and a corrupted one (a run of its data section
  // overwritten with bytes that are no STEP syntax).
  const std::string step = Slurp(at(kBracketMmStep));
  ok = ok && step.size() > 2000 && Spit(at(kTruncatedStep), step.substr(0, step.size() / 2));
  std::string corrupted = step;
  const std::size_t data = corrupted.find("DATA;");
  for (std::size_t i = data + 200; i < data + 1200 && i < corrupted.size(); ++i) {
    corrupted[i] = static_cast<char>("#(=)';,\x01\xff"[i % 9]);
  }
  ok = ok && data != std::string::npos && Spit(at(kCorruptedStep), corrupted);
  // The same for IGES: OCCT 7.6's IGES reader crashes (SIGSEGV) on this corrupted one, which
  // the parse sandbox must contain.
  const std::string iges = Slurp(at(kBracketMmIges));
  ok = ok && iges.size() > 10000 && Spit(at(kTruncatedIges), iges.substr(0, 5000));
  std::string broken = iges;
  for (std::size_t i = 8000; i < 9000; ++i) broken[i] = i % 2 == 0 ? '\0' : '\xff';
  ok = ok && Spit(at(kCorruptedIges), broken);
  if (!ok) {
    std::fprintf(stderr, "make_cad_parts: could not write the parts into %s\n", dir.c_str());
    return 1;
  }
  return Spit(at("stamp"), "ok\n") ? 0 : 1;
}
