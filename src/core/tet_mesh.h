// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// The volume mesh handed to writers and the quality report.

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

namespace seistet {

/// Boundary tags of tet faces (SeisSol, PUML): 0 inside, 1 free surface, 5 absorbing.
inline constexpr std::uint8_t kInteriorFace = 0, kFreeSurface = 1, kAbsorbing = 5;
/// Local vertices of face f of a tet in the order of PUML files (TUM-I5/PUML2 Numbering.h; the
/// normal points out of a positively oriented tet). SeisSol's own order swaps faces 2 and 3.
inline constexpr int kPumlFaceVertices[4][3] = {{1, 0, 2}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}};

/// Conforming tetrahedral mesh. Coordinates are local (relative to `origin`, metres, x y z with
/// z = depth as in the model); add `origin` to get model coordinates.
struct TetMesh {
  std::array<double, 3> origin{0, 0, 0};
  std::vector<double> coords;         ///< 3 per vertex (x, y, z)
  std::vector<std::uint64_t> tets;    ///< 4 vertex indices per tet, positively oriented
  std::vector<std::int32_t> region;   ///< one per tet
  std::vector<float> velocity;        ///< one per tet: model velocity at the centroid, m/s
  std::vector<float> vs, rho;         ///< one per tet (or empty): S velocity m/s, density kg/m^3
  std::vector<float> target_size;     ///< one per tet: target edge length at the centroid, m
  /// One per tet (or empty): face f's tag (kFreeSurface, kAbsorbing, 0 inside) in bits
  /// 8f..8f+7, faces in kPumlFaceVertices order (PUML's "boundary" array).
  std::vector<std::int32_t> boundary;

  std::size_t vertex_count() const { return coords.size() / 3; }
  std::size_t tet_count() const { return tets.size() / 4; }

  /// (v1-v0)x(v2-v0).(v3-v0) / 6 of tet t, in floating point (orientation decisions use exact
  /// predicates instead).
  double signed_volume(std::size_t t) const {
    const std::uint64_t* v = &tets[4 * t];
    const double* a = &coords[3 * v[0]];
    double u[3][3];
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) u[c][k] = coords[3 * v[c + 1] + k] - a[k];
    }
    return (u[0][0] * (u[1][1] * u[2][2] - u[1][2] * u[2][1]) -
            u[0][1] * (u[1][0] * u[2][2] - u[1][2] * u[2][0]) +
            u[0][2] * (u[1][0] * u[2][1] - u[1][1] * u[2][0])) / 6.0;
  }
};

/// A tagged face of a mesh: a hull face on the free surface or an absorbing box face.
struct TaggedFace {
  std::uint64_t tet = 0;
  int face = 0;  ///< in kPumlFaceVertices order
  std::uint8_t tag = kInteriorFace;
  std::array<std::uint64_t, 3> vertices{};  ///< ordered so the normal points out of the tet
};

/// The faces whose TetMesh::boundary tag is not kInteriorFace, by tet and face.
inline std::vector<TaggedFace> tagged_faces(const TetMesh& mesh) {
  std::vector<TaggedFace> faces;
  for (std::uint64_t t = 0; t < mesh.boundary.size(); ++t) {
    for (int f = 0; f < 4; ++f) {
      const auto tag = static_cast<std::uint8_t>((mesh.boundary[t] >> (8 * f)) & 0xff);
      if (tag == kInteriorFace) continue;
      TaggedFace face{t, f, tag, {}};
      for (int k = 0; k < 3; ++k) face.vertices[k] = mesh.tets[4 * t + kPumlFaceVertices[f][k]];
      faces.push_back(face);
    }
  }
  return faces;
}

/// z up, depth negative (SeisSol, easi): each point's z (3 per point) negated.
inline void flip_z(std::vector<double>& xyz) {
  for (std::size_t i = 2; i < xyz.size(); i += 3) xyz[i] = -xyz[i];
}

/// Tets (4 corners each) and their PUML face tags (or none) after their points' z was flipped:
/// corners 0 and 1 swap, so each tet is positive again, and with them the tags of faces 2 and
/// 3 (in kPumlFaceVertices order face 2 becomes old face 3's corners and face 3 old face 2's;
/// faces 0 and 1 keep theirs).
template <typename Index>
void reorient_after_flip(std::vector<Index>& tets, std::vector<std::int32_t>& boundary) {
  for (std::size_t t = 0; t + 3 < tets.size(); t += 4) std::swap(tets[t], tets[t + 1]);
  for (std::int32_t& tags : boundary) {
    const auto u = static_cast<std::uint32_t>(tags);
    tags = static_cast<std::int32_t>((u & 0x0000ffffu) | ((u & 0x00ff0000u) << 8) |
                                     ((u & 0xff000000u) >> 8));
  }
}

/// The mesh in z-up coordinates (see flip_z), positively oriented, its tags on the same faces.
inline void to_z_up(TetMesh& mesh) {
  flip_z(mesh.coords);
  mesh.origin[2] = -mesh.origin[2];
  reorient_after_flip(mesh.tets, mesh.boundary);
}

}  // namespace seistet
