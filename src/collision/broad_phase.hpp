// Candidate pairs from bounding boxes: sort and sweep along one axis, then the exact box test.
//
// The result is a function of this query's boxes only (no history): every pair whose closed
// boxes intersect. Bullet's dynamic AABB tree (btDbvtBroadphase) used before gave the same pairs
// after filtering, but it creates all n² pairs when its proxies are added (all at one point),
// keeps stale pairs in its cache for many queries (each one then visits them all) and updates
// its tree and pair cache on every query: it dominated the contact queries of large scenes
// (docs/performance.md).
#pragma once

#include <Eigen/Geometry>
#include <utility>
#include <vector>

namespace tumble {

class BroadPhase {
 public:
  explicit BroadPhase(const std::vector<bool>& is_static);

  // Pairs (i, j), i < j, not both static, whose boxes overlap; ascending. One box per body.
  std::vector<std::pair<int, int>> overlapping_pairs(const std::vector<Eigen::AlignedBox3d>& boxes);

 private:
  struct Entry {
    Eigen::AlignedBox3d box;
    int body;
    bool is_static;
  };
  std::vector<bool> is_static_;
  std::vector<Entry> sorted_;  // the boxes in sweep order, kept to reuse its storage
};

}  // namespace tumble
