#include "collision/broad_phase.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

namespace tumble {

namespace {

// The grid's cell is this many times the median box's largest side: a box of typical size spans
// at most two cells per axis, and a cell holds a few boxes (chosen so, not tuned; the pairs found
// do not depend on it).
constexpr double kCellPerMedianBox = 2.0;
// A box over more cells than this (a wall, a long static slab) is tested against every box
// instead of being entered in each of its cells.
constexpr std::int64_t kMaxCellsPerBox = 64;
// Cell coordinates are packed into one key, 21 bits per axis; a scene wider than 2²¹ cells on an
// axis falls back to testing every pair of the boxes that do not fit.
constexpr std::int64_t kAxisCells = std::int64_t{1} << 21;

}  // namespace

BroadPhase::BroadPhase(const std::vector<bool>& is_static) : is_static_(is_static) {}

std::vector<std::pair<int, int>> BroadPhase::overlapping_pairs(
    const std::vector<Eigen::AlignedBox3d>& boxes) {
  if (boxes.size() != is_static_.size())
    throw std::invalid_argument("broad phase: one box per body expected");
  std::vector<std::pair<int, int>> pairs;
  auto overlap = [&](int a, int b) {
    return !(is_static_[static_cast<size_t>(a)] && is_static_[static_cast<size_t>(b)]) &&
           boxes[static_cast<size_t>(a)].intersects(boxes[static_cast<size_t>(b)]);
  };
  auto test = [&](int a, int b) {
    if (overlap(a, b)) pairs.emplace_back(std::min(a, b), std::max(a, b));
  };

  // A box with a NaN corner (a body that left the world) intersects nothing, as every comparison
  // with NaN is false: it stays out. A box of infinite extent (a query of unbounded reach) is
  // large: tested against every box.
  std::vector<int> finite, unbounded;
  std::vector<double> sides;
  Eigen::Vector3d origin = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Eigen::AlignedBox3d& box = boxes[i];
    if (box.min().hasNaN() || box.max().hasNaN() || box.isEmpty()) continue;
    if (!box.min().allFinite() || !box.max().allFinite()) {
      unbounded.push_back(static_cast<int>(i));
      continue;
    }
    finite.push_back(static_cast<int>(i));
    sides.push_back(box.sizes().maxCoeff());
    origin = origin.cwiseMin(box.min());
  }
  double cell = 0.0;
  if (!sides.empty()) {
    std::nth_element(sides.begin(), sides.begin() + static_cast<std::ptrdiff_t>(sides.size() / 2),
                     sides.end());
    cell = kCellPerMedianBox * sides[sides.size() / 2];
  }

  // Every (cell key, box) of the boxes that fit, sorted by key: the boxes of one cell are then a
  // run. The others (large) are tested against every box.
  cells_.clear();
  large_ = unbounded;
  // A point's cell, in floating point: a box far larger than a cell must not overflow the
  // integers, so its range is checked before any cast.
  auto cell_of = [&](const Eigen::Vector3d& p) -> Eigen::Array3d {
    return ((p - origin) / cell).array().floor();
  };
  auto key = [](const Eigen::Array<std::int64_t, 3, 1>& c) {
    return (c.x() * kAxisCells + c.y()) * kAxisCells + c.z();
  };
  for (const int i : finite) {
    const Eigen::AlignedBox3d& box = boxes[static_cast<size_t>(i)];
    if (!(cell > 0.0)) {
      large_.push_back(i);
      continue;
    }
    const Eigen::Array3d low_cell = cell_of(box.min()), high_cell = cell_of(box.max());
    if ((high_cell >= static_cast<double>(kAxisCells)).any() ||
        (high_cell - low_cell + 1.0).prod() > static_cast<double>(kMaxCellsPerBox)) {
      large_.push_back(i);
      continue;
    }
    const Eigen::Array<std::int64_t, 3, 1> low = low_cell.cast<std::int64_t>();
    const Eigen::Array<std::int64_t, 3, 1> high = high_cell.cast<std::int64_t>();
    for (std::int64_t x = low.x(); x <= high.x(); ++x)
      for (std::int64_t y = low.y(); y <= high.y(); ++y)
        for (std::int64_t z = low.z(); z <= high.z(); ++z)
          cells_.push_back({key(Eigen::Array<std::int64_t, 3, 1>(x, y, z)), i});
  }
  std::sort(cells_.begin(), cells_.end(), [](const CellEntry& a, const CellEntry& b) {
    return a.key != b.key ? a.key < b.key : a.body < b.body;
  });
  // Within a cell every pair once; a pair that shares several cells is kept only in the cell of
  // the lowest corner of its boxes' intersection, which both boxes cover.
  for (size_t begin = 0; begin < cells_.size();) {
    size_t end = begin + 1;
    while (end < cells_.size() && cells_[end].key == cells_[begin].key) ++end;
    for (size_t p = begin; p < end; ++p)
      for (size_t q = p + 1; q < end; ++q) {
        const int a = cells_[p].body, b = cells_[q].body;
        if (!overlap(a, b)) continue;
        const Eigen::Vector3d corner =
            boxes[static_cast<size_t>(a)].min().cwiseMax(boxes[static_cast<size_t>(b)].min());
        if (key(cell_of(corner).cast<std::int64_t>()) == cells_[begin].key)
          pairs.emplace_back(std::min(a, b), std::max(a, b));
      }
    begin = end;
  }
  if (!large_.empty()) {
    std::vector<char> is_large(boxes.size(), 0);
    for (const int i : large_) is_large[static_cast<size_t>(i)] = 1;
    for (size_t p = 0; p < large_.size(); ++p) {
      for (const int j : finite)  // a large box against every box that fits
        if (is_large[static_cast<size_t>(j)] == 0) test(large_[p], j);
      for (size_t q = p + 1; q < large_.size(); ++q) test(large_[p], large_[q]);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

}  // namespace tumble
