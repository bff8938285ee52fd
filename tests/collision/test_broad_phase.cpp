// The broad phase (collision/broad_phase.hpp) against every pair tested, on random boxes of mixed
// sizes: many alike, a few large static ones (walls), touching and degenerate ones.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "collision/broad_phase.hpp"

namespace tumble {
namespace {

std::vector<std::pair<int, int>> every_pair(const std::vector<Eigen::AlignedBox3d>& boxes,
                                            const std::vector<bool>& is_static) {
  std::vector<std::pair<int, int>> out;
  for (int a = 0; a < static_cast<int>(boxes.size()); ++a)
    for (int b = a + 1; b < static_cast<int>(boxes.size()); ++b)
      if (!(is_static[static_cast<size_t>(a)] && is_static[static_cast<size_t>(b)]) &&
          boxes[static_cast<size_t>(a)].intersects(boxes[static_cast<size_t>(b)]))
        out.emplace_back(a, b);
  return out;
}

TEST(BroadPhase, FindsExactlyTheIntersectingPairsOnRandomBoxes) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  size_t total = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int n = 5 + trial * 12;
    const double spread = 0.5 + 0.1 * trial;  // m: from crowded to sparse
    std::vector<Eigen::AlignedBox3d> boxes;
    std::vector<bool> is_static;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d centre(spread * unit(rng), spread * unit(rng), 0.3 * unit(rng));
      // Mostly alike (0.05-0.2 m), one in ten up to 2 m, and, in odd trials, four walls.
      Eigen::Vector3d half = Eigen::Vector3d::Constant(0.025 + 0.075 * unit(rng));
      if (i % 10 == 3) half *= 10.0 * unit(rng);
      if (i % 17 == 5) half.setZero();                // a point
      if (i == 7 && trial % 3 == 0) half.x() = 1e30;  // finite, far wider than the grid
      boxes.emplace_back(centre - half, centre + half);
      is_static.push_back(i % 13 == 0);
    }
    if (trial % 2 == 1)
      for (int w = 0; w < 4; ++w) {
        const double at = w % 2 == 0 ? -0.1 : spread + 0.1;
        Eigen::Vector3d low(-0.2, -0.2, 0.0), high(spread + 0.2, spread + 0.2, 1.0);
        (w < 2 ? low.x() : low.y()) = at - 0.05;
        (w < 2 ? high.x() : high.y()) = at + 0.05;
        boxes.emplace_back(low, high);
        is_static.push_back(true);
      }
    if (trial % 5 == 2) {  // a body that left the world
      boxes.emplace_back(Eigen::Vector3d::Constant(std::nan("")), Eigen::Vector3d::Zero());
      is_static.push_back(false);
    }
    if (trial % 7 == 4) {  // two boxes that touch along a face
      boxes.emplace_back(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.1, 0.1, 0.1));
      boxes.emplace_back(Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0.2, 0.1, 0.1));
      is_static.insert(is_static.end(), {false, false});
    }
    const double inf = std::numeric_limits<double>::infinity();
    if (trial % 6 == 1) {  // a query of unbounded reach around one body
      boxes.emplace_back(Eigen::Vector3d(-inf, 0.1, -inf), Eigen::Vector3d(0.2, inf, inf));
      is_static.push_back(false);
    }
    if (trial == 39)  // every box grown without bound (CollisionWorld::min_distance with reach ∞)
      for (Eigen::AlignedBox3d& box : boxes)
        if (!box.min().hasNaN())
          box =
              Eigen::AlignedBox3d(Eigen::Vector3d::Constant(-inf), Eigen::Vector3d::Constant(inf));
    BroadPhase broad_phase(is_static);
    const auto found = broad_phase.overlapping_pairs(boxes);
    const auto expected = every_pair(boxes, is_static);
    EXPECT_EQ(found, expected) << "trial " << trial << ", " << boxes.size() << " boxes";
    EXPECT_EQ(broad_phase.overlapping_pairs(boxes), expected) << "the same query again";
    total += expected.size();
  }
  std::printf("%zu intersecting pairs over 40 trials\n", total);
  EXPECT_GT(total, 1000u);
}

}  // namespace
}  // namespace tumble
