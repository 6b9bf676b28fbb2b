// Room centres from wall planes (paper eqs. 3 and 5), one definition for the
// renderer's ground truth, the SLAM's room nodes and their factors (templated on the
// scalar so Ceres can differentiate them).
//
// Walls are planes n.x + d = 0 with unit n pointing into the room (DESIGN.md), so a
// point x inside has positive distance s(x) = n.x + d to every wall. Two opposite walls
// a, b (n_a ~ -n_b) have the mid-plane s_a(x) = s_b(x):
//
//     (n_a - n_b).x + (d_a - d_b) = 0,
//
// the bisector of the two planes, exact also when they are not quite parallel.
//
//  - Two-wall room (corridor), eq. 3: the centre is the anchor point c (the mean of the
//    room's marker centres) projected onto the mid-plane along its normal: the midpoint
//    between the walls, placed along the corridor at the markers. The paper writes it
//    as eta = k + (c - (c.k^) k^) with k the mid-plane's point closest to the origin
//    (printed with k^ in place of k, a misprint); the projection is the same point for
//    any orientation and needs no sign case (the paper's |d_x1| > |d_x2| condition).
//  - Four-wall room, eq. 5: the crossing of the two mid-planes is a line (vertical for
//    vertical walls); the centre is its point closest to c. Eq. 5's q_x + q_y is that
//    point only for walls aligned with the world axes and c on the plane z = 0; this
//    form assumes neither.
#pragma once

#include <array>

#include <Eigen/Core>

namespace mhslam {

// Mid-plane of walls a and b: m.x + delta = 0 (m not unit, |m| ~ 2).
template <typename T>
void MidPlane(const Eigen::Matrix<T, 3, 1>& n_a, const T& d_a, const Eigen::Matrix<T, 3, 1>& n_b, const T& d_b,
              Eigen::Matrix<T, 3, 1>* m, T* delta) {
  *m = n_a - n_b;
  *delta = d_a - d_b;
}

template <typename T>
Eigen::Matrix<T, 3, 1> TwoWallRoomCentre(const Eigen::Matrix<T, 3, 1>& n_a, const T& d_a,
                                         const Eigen::Matrix<T, 3, 1>& n_b, const T& d_b,
                                         const Eigen::Matrix<T, 3, 1>& c) {
  Eigen::Matrix<T, 3, 1> m;
  T delta;
  MidPlane(n_a, d_a, n_b, d_b, &m, &delta);
  return c - ((m.dot(c) + delta) / m.squaredNorm()) * m;
}

// Walls a, b are one opposite pair, e, f the other (not parallel to the first).
template <typename T>
Eigen::Matrix<T, 3, 1> FourWallRoomCentre(const Eigen::Matrix<T, 3, 1>& n_a, const T& d_a,
                                          const Eigen::Matrix<T, 3, 1>& n_b, const T& d_b,
                                          const Eigen::Matrix<T, 3, 1>& n_e, const T& d_e,
                                          const Eigen::Matrix<T, 3, 1>& n_f, const T& d_f,
                                          const Eigen::Matrix<T, 3, 1>& c) {
  Eigen::Matrix<T, 3, 1> m1, m2;
  T delta1, delta2;
  MidPlane(n_a, d_a, n_b, d_b, &m1, &delta1);
  MidPlane(n_e, d_e, n_f, d_f, &m2, &delta2);
  // x = c - A lambda with A = [m1 m2] and A^T x + delta = 0:
  // (A^T A) lambda = A^T c + delta, a 2x2 system solved in closed form.
  const T g11 = m1.squaredNorm(), g12 = m1.dot(m2), g22 = m2.squaredNorm();
  const T r1 = m1.dot(c) + delta1, r2 = m2.dot(c) + delta2;
  const T det = g11 * g22 - g12 * g12;
  const T l1 = (g22 * r1 - g12 * r2) / det;
  const T l2 = (g11 * r2 - g12 * r1) / det;
  return c - l1 * m1 - l2 * m2;
}

// Four walls (by their inward normals) as two opposite pairs: the first wall and the
// one facing it most, then the other two; returns their indices {a, b, e, f}.
inline std::array<int, 4> FourWallPairs(const std::array<Eigen::Vector3d, 4>& normals) {
  int opposite = 1;
  for (int i = 2; i < 4; ++i) {
    if (normals[static_cast<size_t>(i)].dot(normals[0]) < normals[static_cast<size_t>(opposite)].dot(normals[0])) {
      opposite = i;
    }
  }
  std::array<int, 4> pairs{0, opposite, 0, 0};
  int k = 2;
  for (int i = 1; i < 4; ++i) {
    if (i != opposite) pairs[static_cast<size_t>(k++)] = i;
  }
  return pairs;
}

}  // namespace mhslam
