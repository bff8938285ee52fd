// Candidate pairs from bounding boxes: Bullet's dynamic AABB tree (btDbvtBroadphase), with every
// body a proxy whose box is reset on each query.
//
// The tree keeps enlarged ("fat") boxes and removes stale pairs lazily, so the pairs it reports
// depend on its history. They are a superset of the truly overlapping ones; filtering them by
// the exact boxes of this query and sorting them makes the result a function of the boxes only.
// Pairs of two static bodies are excluded by collision filter groups.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <utility>
#include <vector>

namespace tumble {

class BroadPhase {
 public:
  explicit BroadPhase(const std::vector<bool>& is_static);
  ~BroadPhase();
  BroadPhase(BroadPhase&&) noexcept;
  BroadPhase& operator=(BroadPhase&&) noexcept;

  // Pairs (i, j), i < j, not both static, whose boxes overlap; ascending. One box per body.
  std::vector<std::pair<int, int>> overlapping_pairs(const std::vector<Eigen::AlignedBox3d>& boxes);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tumble
