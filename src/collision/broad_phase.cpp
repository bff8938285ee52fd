#include "collision/broad_phase.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tumble {

BroadPhase::BroadPhase(const std::vector<bool>& is_static) : is_static_(is_static) {}

std::vector<std::pair<int, int>> BroadPhase::overlapping_pairs(
    const std::vector<Eigen::AlignedBox3d>& boxes) {
  if (boxes.size() != is_static_.size())
    throw std::invalid_argument("broad phase: one box per body expected");
  // Sweep along the axis over which the box centres spread most: it separates the most boxes.
  Eigen::AlignedBox3d centres;
  for (const Eigen::AlignedBox3d& box : boxes)
    if (box.center().allFinite()) centres.extend(box.center());
  int axis = 0;
  if (!centres.isEmpty()) centres.sizes().maxCoeff(&axis);

  // The boxes in sweep order, copied so that the inner loop reads memory in sequence. A box with
  // a NaN lower end on the axis intersects nothing (every comparison with NaN is false) and would
  // break the ordering, so it stays out of the sweep.
  sorted_.clear();
  for (size_t i = 0; i < boxes.size(); ++i)
    if (!std::isnan(boxes[i].min()[axis]))
      sorted_.push_back({boxes[i], static_cast<int>(i), static_cast<bool>(is_static_[i])});
  std::sort(sorted_.begin(), sorted_.end(),
            [&](const Entry& a, const Entry& b) { return a.box.min()[axis] < b.box.min()[axis]; });

  std::vector<std::pair<int, int>> pairs;
  for (auto a = sorted_.begin(); a != sorted_.end(); ++a) {
    const double high = a->box.max()[axis];
    // Boxes later in the order start at or after box a; once one starts beyond its end, all do.
    for (auto b = a + 1; b != sorted_.end() && b->box.min()[axis] <= high; ++b) {
      if (a->is_static && b->is_static) continue;
      if (!a->box.intersects(b->box)) continue;
      pairs.emplace_back(std::min(a->body, b->body), std::max(a->body, b->body));
    }
  }
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

}  // namespace tumble
