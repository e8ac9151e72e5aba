// softmarch/core/io/formats.h — readers and writers for every file format softmarch uses.
// Readers throw InputError (file:line and what was expected) on bad input and never return a
// partial result; writers write to a temporary file and rename it, so nothing is left half-written.
#pragma once

#include <string>
#include <vector>

#include "core/image.h"
#include "core/math.h"
#include "core/mesh.h"

namespace softmarch::io {

// .xyz: one point per line, "x y z" (a further "nx ny nz" is accepted and ignored), '#' comments.
std::vector<Vec3d> read_xyz(const std::string& path);
void write_xyz(const std::string& path, const std::vector<Vec3d>& points);

// Surface meshes: OFF, OBJ, PLY (ASCII and binary), STL (ASCII and binary), chosen by extension,
// read through CGAL's polygon-soup readers (a well-kept library, not a hand-written parser).
// Polygons with more than three corners are fan-triangulated. The result is validated.
Mesh read_surface(const std::string& path);
void write_off(const std::string& path, const Mesh& mesh);
void write_obj(const std::string& path, const Mesh& mesh);

// TetGen: BASE.node and BASE.ele (and BASE.face when present). Input may be 0- or 1-based (taken
// from the first index in .node, as TetGen does); output is always 0-based.
TetMesh read_tetgen(const std::string& base_or_node_path);
void write_tetgen(const std::string& base, const TetMesh& mesh);
// PATH (a TetGen .ele, 0-based, no attributes) alone: tets indexing a point file kept elsewhere.
void write_ele(const std::string& path, const std::vector<std::array<int, 4>>& tets);  // BASE.node, BASE.ele, BASE.face

// Legacy VTK (ASCII, version 2.0): tets as an unstructured grid, triangles as polydata.
void write_vtk(const std::string& path, const TetMesh& mesh);
void write_vtk(const std::string& path, const Mesh& mesh);

// PNG through libpng: 8-bit, 1 (grey), 3 (RGB) or 4 (RGBA) channels; floats in [0, 1] are
// clamped and rounded to the nearest of 256 levels (no gamma conversion: values are written as is).
void write_png(const std::string& path, const Image& image);
Image read_png(const std::string& path);

// PFM (portable float map): "Pf" one channel or "PF" three, little-endian, rows stored bottom to
// top as the format requires (Image keeps rows top to bottom; the writer and reader flip).
// +inf and NaN are stored as is (depth maps use +inf for a miss).
void write_pfm(const std::string& path, const Image& image);
Image read_pfm(const std::string& path);

// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
void write_file_atomic(const std::string& path, const std::string& bytes);

}  // namespace softmarch::io
