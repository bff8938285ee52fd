// Responses and Delassus operator by groups (solver/delassus.hpp) against dense linear algebra:
// random block-sparse SPD systems of several components, random rows within a component, across
// two components and against the world.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <random>

#include "solver/delassus.hpp"

namespace tumble {
namespace {

struct RandomSystem {
  NewtonSystem system;
  CholmodSolver solver;
  std::vector<ConstraintRow> rows;
};

// `components` chains of `length` bodies each (body i coupled to i + 1 within a chain), an SPD
// Hessian of random blocks, and `count` random rows.
void make_system(RandomSystem& s, int components, int length, int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  std::uniform_int_distribution<int> body_of(0, components * length - 1);
  const int bodies = components * length;
  std::vector<int> blocks(static_cast<size_t>(bodies));
  for (int i = 0; i < bodies; ++i) blocks[static_cast<size_t>(i)] = i;
  std::vector<std::pair<int, int>> couplings;
  for (int c = 0; c < components; ++c)
    for (int k = 0; k + 1 < length; ++k) couplings.emplace_back(c * length + k, c * length + k + 1);
  s.system.build(blocks, couplings);
  auto random_spd = [&](int size, double diagonal) {
    Eigen::MatrixXd a(size, size);
    for (int i = 0; i < a.size(); ++i) a.data()[i] = normal(rng);
    return Eigen::MatrixXd(a * a.transpose() + diagonal * Eigen::MatrixXd::Identity(size, size));
  };
  for (int i = 0; i < bodies; ++i) {
    TermDerivatives t;
    t.bodies = {i, kWorld};
    t.hessian.topLeftCorner<6, 6>() = random_spd(6, 1.0);
    s.system.add(t);
  }
  for (const auto& [a, b] : couplings) {
    TermDerivatives t;
    t.bodies = {a, b};
    t.hessian = random_spd(12, 0.1);
    s.system.add(t);
  }
  s.solver.set_pattern(s.system.pattern());
  ASSERT_TRUE(s.solver.factorize(s.system.hessian_values()));
  for (int r = 0; r < count; ++r) {
    ConstraintRow row;
    for (int i = 0; i < 12; ++i) row.values[i] = normal(rng);
    // One body against the world, two of one component, or (row 2 only: it merges two groups)
    // two of any.
    const int kind = r == 2 ? 2 : r % 2;
    row.blocks[0] = body_of(rng);
    if (kind == 1) row.blocks[1] = (row.blocks[0] / length) * length + (r / 3) % length;
    if (kind == 2) row.blocks[1] = body_of(rng);
    if (row.blocks[0] == row.blocks[1]) row.blocks[1] = -1;
    if (row.blocks[1] < 0) row.values.tail<6>().setZero();
    if (r % 7 == 0 && row.blocks[1] < 0) {  // the world (or a fixed body) on side a
      std::swap(row.blocks[0], row.blocks[1]);
      row.values.tail<6>() = row.values.head<6>();
      row.values.head<6>().setZero();
    }
    s.rows.push_back(row);
  }
}

Eigen::VectorXd dense_row(const ConstraintRow& row, Eigen::Index n) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(n);
  for (int side = 0; side < 2; ++side)
    if (row.blocks[static_cast<size_t>(side)] >= 0)
      v.segment<6>(6 * row.blocks[static_cast<size_t>(side)]) += row.values.segment<6>(6 * side);
  return v;
}

class DelassusGroupsRandom : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(DelassusGroupsRandom, MatchTheDenseOperator) {
  RandomSystem s;
  // 200 rows over 6 components: more rows than one multi-column solve takes for the larger groups.
  make_system(s, 6, 5, 200, GetParam());
  const Eigen::MatrixXd H = s.system.dense_hessian();
  const Eigen::Index n = H.rows();
  const Eigen::LLT<Eigen::MatrixXd> llt(H);
  Eigen::MatrixXd A(static_cast<Eigen::Index>(s.rows.size()), n);
  for (size_t i = 0; i < s.rows.size(); ++i)
    A.row(static_cast<Eigen::Index>(i)) = dense_row(s.rows[i], n).transpose();
  const Eigen::MatrixXd Y = llt.solve(A.transpose());  // n × rows
  const Eigen::MatrixXd W = A * Y;

  const DelassusGroups groups(s.system, s.solver, s.rows);
  std::vector<int> group_of(s.rows.size(), -1);
  for (size_t g = 0; g < groups.groups().size(); ++g)
    for (int r : groups.groups()[g].rows) {
      EXPECT_EQ(group_of[static_cast<size_t>(r)], -1) << "row " << r << " in two groups";
      group_of[static_cast<size_t>(r)] = static_cast<int>(g);
    }
  const double scale = W.cwiseAbs().maxCoeff();
  for (size_t i = 0; i < s.rows.size(); ++i) {
    ASSERT_GE(group_of[i], 0) << "row " << i << " in no group";
    for (size_t j = 0; j < s.rows.size(); ++j) {
      if (group_of[i] == group_of[j]) continue;
      // Rows of different groups do not interact: the dense operator has an exact zero.
      EXPECT_NEAR(W(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)), 0.0, 1e-12 * scale)
          << i << ", " << j;
    }
  }
  ASSERT_GT(groups.groups().size(), 1u);
  std::mt19937_64 rng(GetParam() + 100);
  std::normal_distribution<double> normal;
  Eigen::VectorXd x_all = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(s.rows.size()));
  Eigen::VectorXd summed = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd v = Eigen::VectorXd::NullaryExpr(n, [&] { return normal(rng); });
  for (const DelassusGroups::Group& group : groups.groups()) {
    const Eigen::Index m = static_cast<Eigen::Index>(group.rows.size());
    ASSERT_EQ(group.delassus.rows(), m);
    for (Eigen::Index s_ = 0; s_ < m; ++s_)
      for (Eigen::Index t = 0; t < m; ++t)
        EXPECT_NEAR(group.delassus(s_, t),
                    W(group.rows[static_cast<size_t>(s_)], group.rows[static_cast<size_t>(t)]),
                    1e-10 * scale);
    Eigen::VectorXd x(m);
    for (Eigen::Index t = 0; t < m; ++t) {
      x(t) = normal(rng);
      x_all(group.rows[static_cast<size_t>(t)]) = x(t);
    }
    groups.add_response(group, x, summed);
    const Eigen::VectorXd applied = groups.apply(group, v);
    for (Eigen::Index t = 0; t < m; ++t)
      EXPECT_NEAR(applied(t), A.row(group.rows[static_cast<size_t>(t)]).dot(v),
                  1e-12 * (1.0 + std::abs(applied(t))));
  }
  // Σ x_i H⁻¹ a_i over all groups is H⁻¹ Aᵀ x.
  const Eigen::VectorXd expected = Y * x_all;
  EXPECT_LT((summed - expected).cwiseAbs().maxCoeff(), 1e-10 * expected.cwiseAbs().maxCoeff());
}

INSTANTIATE_TEST_SUITE_P(Seeds, DelassusGroupsRandom, ::testing::Values(1, 2, 3));

// With a row bound just below the largest group, that group keeps its rows but is not formed,
// and every other group is formed exactly as without the bound.
TEST(DelassusGroups, AGroupAboveTheBoundIsNotFormed) {
  RandomSystem s;
  make_system(s, 6, 5, 200, 2);
  const DelassusGroups all(s.system, s.solver, s.rows);
  size_t largest = 0;
  for (const DelassusGroups::Group& group : all.groups())
    largest = std::max(largest, group.rows.size());
  const DelassusGroups bounded(s.system, s.solver, s.rows, largest - 1);
  ASSERT_EQ(bounded.groups().size(), all.groups().size());
  int formed = 0, not_formed = 0;
  for (size_t g = 0; g < all.groups().size(); ++g) {
    const DelassusGroups::Group& a = all.groups()[g];
    const DelassusGroups::Group& b = bounded.groups()[g];
    EXPECT_TRUE(a.dense);
    EXPECT_EQ(a.rows, b.rows);
    EXPECT_EQ(a.blocks, b.blocks);
    if (a.rows.size() > largest - 1) {
      ++not_formed;
      EXPECT_FALSE(b.dense);
      EXPECT_EQ(b.response.size(), 0);
      EXPECT_EQ(b.delassus.size(), 0);
    } else {
      ++formed;
      EXPECT_TRUE(b.dense);
      // The same solves, in fewer columns per multi-column solve: equal to rounding.
      EXPECT_LE((a.delassus - b.delassus).cwiseAbs().maxCoeff(),
                1e-12 * a.delassus.cwiseAbs().maxCoeff())
          << "group " << g;
      EXPECT_LE((a.response - b.response).cwiseAbs().maxCoeff(),
                1e-12 * a.response.cwiseAbs().maxCoeff())
          << "group " << g;
    }
  }
  EXPECT_GE(not_formed, 1);
  EXPECT_GE(formed, 1);
  // At the bound itself every group is formed; with skip_all one group above it forms none.
  const DelassusGroups at_bound(s.system, s.solver, s.rows, largest);
  for (const DelassusGroups::Group& group : at_bound.groups()) EXPECT_TRUE(group.dense);
  const DelassusGroups none(s.system, s.solver, s.rows, largest - 1,
                            DelassusGroups::OverBound::skip_all);
  for (const DelassusGroups::Group& group : none.groups()) {
    EXPECT_FALSE(group.dense);
    EXPECT_EQ(group.response.size(), 0);
  }
}

// Responses kept in a cache are used again, also where a new row merges their groups, and only
// the rows it lacks are solved: the result is the uncached one to rounding (the solves run in
// other columns of other multi-column solves).
TEST(DelassusGroups, ACacheServesItsRowsWhereNewRowsMergeTheirGroups) {
  int merged = 0;  // seeds where row 2 joins two groups of the first construction
  for (std::uint64_t seed : {1, 2, 3}) {
    RandomSystem s;
    make_system(s, 6, 5, 200, seed);
    const DelassusGroups uncached(s.system, s.solver, s.rows);
    // First every row but 2 (the one that can join two components), each keyed by its index.
    std::vector<ConstraintRow> first;
    std::vector<size_t> first_keys;
    for (size_t i = 0; i < s.rows.size(); ++i) {
      if (i == 2) continue;
      first.push_back(s.rows[i]);
      first_keys.push_back(i);
    }
    ResponseCache cache;
    const DelassusGroups before(s.system, s.solver, first, kMaxDenseGroupRows,
                                DelassusGroups::OverBound::skip_group, {&cache, &first_keys});
    EXPECT_EQ(before.solved_rows(), first.size());
    if (before.groups().size() == uncached.groups().size() + 1) ++merged;
    std::vector<size_t> keys(s.rows.size());
    for (size_t i = 0; i < keys.size(); ++i) keys[i] = i;
    const DelassusGroups after(s.system, s.solver, s.rows, kMaxDenseGroupRows,
                               DelassusGroups::OverBound::skip_group, {&cache, &keys});
    EXPECT_EQ(after.solved_rows(), 1u) << "seed " << seed;
    ASSERT_EQ(after.groups().size(), uncached.groups().size());
    for (size_t g = 0; g < after.groups().size(); ++g) {
      const DelassusGroups::Group& a = uncached.groups()[g];
      const DelassusGroups::Group& b = after.groups()[g];
      ASSERT_EQ(a.rows, b.rows);
      ASSERT_EQ(a.blocks, b.blocks);
      EXPECT_LE((a.response - b.response).cwiseAbs().maxCoeff(),
                1e-12 * a.response.cwiseAbs().maxCoeff())
          << "seed " << seed << ", group " << g;
      EXPECT_LE((a.delassus - b.delassus).cwiseAbs().maxCoeff(),
                1e-12 * a.delassus.cwiseAbs().maxCoeff())
          << "seed " << seed << ", group " << g;
    }
  }
  EXPECT_GE(merged, 1);
}

TEST(DelassusGroups, NoRowsNoGroups) {
  RandomSystem s;
  make_system(s, 2, 3, 0, 4);
  const DelassusGroups groups(s.system, s.solver, s.rows);
  EXPECT_TRUE(groups.groups().empty());
}

}  // namespace
}  // namespace tumble
