// SPDX-License-Identifier: AGPL-3.0-or-later
#pragma once
// Test fixture: the boundary squares of the lattice cube [0, n]^3.

#include <array>
#include <utility>

namespace seistet::testing {

/// Calls emit(axis, side, corners) for every unit square on the six faces of the lattice cube
/// [0, n]^3: `corners` are its 4 lattice points counter-clockwise seen from outside the cube,
/// `axis` and `side` (0 low, 1 high) name the face.
template <typename Emit>
void for_each_cube_face_square(int n, Emit emit) {
  for (int axis = 0; axis < 3; ++axis) {
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;  // e_a x e_b = e_axis
    for (int side = 0; side < 2; ++side) {
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          constexpr int kCorner[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
          std::array<std::array<int, 3>, 4> q;
          for (int c = 0; c < 4; ++c) {
            q[c][axis] = side * n;
            q[c][a] = i + kCorner[c][0];
            q[c][b] = j + kCorner[c][1];
          }
          if (side == 0) std::swap(q[1], q[3]);  // counter-clockwise seen from outside
          emit(axis, side, q);
        }
      }
    }
  }
}

}  // namespace seistet::testing
