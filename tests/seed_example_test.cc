// SPDX-License-Identifier: MIT
//
// The problem statement's worked example (local-rotation-axis.txt) in our convention. The seed writes
// Maya-style row vectors with child-to-root products, T' = (J1 * J0)^-1 * T * (J1 * J0). A row-vector
// matrix written out row by row is, read into GLM's column-major storage, exactly our column-vector
// matrix (its transpose), and products reverse: the same change of basis is T' = W * T * W^-1 with
// W = J0' * J1' (root first). docs/math.md derives this.
#include <cmath>
#include <random>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>

#include <gtest/gtest.h>

namespace animera {
namespace {

const double kC = std::cos(3.14159265358979323846 / 4), kS = std::sin(3.14159265358979323846 / 4);

// The seed's matrices, row by row, as printed; glm::dmat4's constructor takes columns, so each printed
// row becomes a column: the column-vector form.
const glm::dmat4 kJ0(glm::dvec4(0, 1, 0, 0), glm::dvec4(1, 0, 0, 0), glm::dvec4(0, 0, 1, 0), glm::dvec4(1, 1, 0, 1));
const glm::dmat4 kJ1(glm::dvec4(kC, -kS, 0, 0), glm::dvec4(kS, kC, 0, 0), glm::dvec4(0, 0, 1, 0), glm::dvec4(0, 2, 0, 1));
const glm::dmat4 kT(glm::dvec4(1, 0, 0, 0), glm::dvec4(0, 1, 0, 0), glm::dvec4(0, 0, 1, 0), glm::dvec4(1, 0, 0, 1));

// Row-vector arithmetic exactly as the seed writes it, on plain row-major arrays, sharing nothing with GLM.
using RowMatrix = std::array<std::array<double, 4>, 4>;
RowMatrix Rows(const glm::dmat4& column_form) {
  RowMatrix r{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) r[i][j] = column_form[i][j];  // printed row i = GLM column i
  return r;
}
RowMatrix Multiply(const RowMatrix& a, const RowMatrix& b) {
  RowMatrix r{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) r[i][j] += a[i][k] * b[k][j];
  return r;
}
// Inverse of a rigid transform in row-vector form [R 0; t 1]: [R^T 0; -t R^T 1]. J0 has a mirror in its
// 3x3 part, which is still orthogonal, so the same formula holds.
RowMatrix RigidInverse(const RowMatrix& m) {
  RowMatrix r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[i][j] = m[j][i];
  for (int j = 0; j < 3; ++j) {
    for (int k = 0; k < 3; ++k) r[3][j] -= m[3][k] * r[k][j];
  }
  r[3][3] = 1;
  return r;
}

TEST(SeedExample, ChangeOfBasisInColumnVectorsGivesTranslationAlongMinusOnePlusOne) {
  const glm::dmat4 w = kJ0 * kJ1;  // J1's world transform, root first
  const glm::dmat4 t_world = w * kT * glm::inverse(w);
  // T' is a pure translation of length 1 in direction (-1, 1): (-cos 45, cos 45, 0).
  EXPECT_NEAR(t_world[3][0], -kC, 1e-12);
  EXPECT_NEAR(t_world[3][1], kC, 1e-12);
  EXPECT_NEAR(t_world[3][2], 0.0, 1e-12);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(t_world[i][j], i == j ? 1.0 : 0.0, 1e-12) << i << "," << j;
  // Applied to a point, it moves it by (-cos 45, cos 45, 0) wherever it is.
  const glm::dvec4 moved = t_world * glm::dvec4(5, -3, 2, 1);
  EXPECT_NEAR(moved.x, 5 - kC, 1e-12);
  EXPECT_NEAR(moved.y, -3 + kC, 1e-12);
}

TEST(SeedExample, RowVectorFormulaAsPrintedAgreesWithOurs) {
  const RowMatrix j1j0 = Multiply(Rows(kJ1), Rows(kJ0));  // child to root, as the seed writes it
  const RowMatrix seed = Multiply(Multiply(RigidInverse(j1j0), Rows(kT)), j1j0);
  const glm::dmat4 ours = (kJ0 * kJ1) * kT * glm::inverse(kJ0 * kJ1);
  // The seed's printed result, row by row...
  const RowMatrix printed = {{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {-kC, kC, 0, 1}}};
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) {
      EXPECT_NEAR(seed[i][j], printed[i][j], 1e-12) << i << "," << j;
      // ...is our column-vector matrix stored column by column.
      EXPECT_NEAR(seed[i][j], ours[i][j], 1e-12) << i << "," << j;
    }
  }
}

TEST(SeedExample, RowAndColumnFormsAgreeForRandomRigidTransforms) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3, 3);
  for (int trial = 0; trial < 100; ++trial) {
    auto random_rigid = [&] {
      glm::dmat4 m = glm::rotate(glm::dmat4(1.0), u(rng), glm::normalize(glm::dvec3(u(rng), u(rng), u(rng)) + 1e-3));
      m[3] = glm::dvec4(u(rng), u(rng), u(rng), 1);
      return m;
    };
    const glm::dmat4 parent = random_rigid(), child = random_rigid(), t = random_rigid();
    const RowMatrix rows = Multiply(Rows(child), Rows(parent));
    const RowMatrix seed = Multiply(Multiply(RigidInverse(rows), Rows(t)), rows);
    const glm::dmat4 ours = (parent * child) * t * glm::inverse(parent * child);
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) ASSERT_NEAR(seed[i][j], ours[i][j], 1e-9);
  }
}

}  // namespace
}  // namespace animera
