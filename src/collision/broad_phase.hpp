// Candidate pairs from bounding boxes: a uniform grid (cells of twice the median box), then the
// exact box test. Until 2026-12-25 a sort and sweep along one axis, which tests O(N^1.5) pairs
// for bodies spread over a plane (a pile of 10,000 boxes: 600 candidates per box).
//
// The result is a function of this query's boxes only (no history): every pair whose closed
// boxes intersect. Bullet's dynamic AABB tree (btDbvtBroadphase) used before gave the same pairs
// after filtering, but it creates all n² pairs when its proxies are added (all at one point),
// keeps stale pairs in its cache for many queries (each one then visits them all) and updates
// its tree and pair cache on every query: it dominated the contact queries of large scenes
// (docs/performance.md).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <utility>
#include <vector>

namespace tumble {

class BroadPhase {
 public:
  explicit BroadPhase(const std::vector<bool>& is_static);

  // Pairs (i, j), i < j, not both static, whose boxes overlap; ascending. One box per body.
  std::vector<std::pair<int, int>> overlapping_pairs(const std::vector<Eigen::AlignedBox3d>& boxes);

 private:
  struct CellEntry {
    std::int64_t key;  // the cell's packed coordinates
    int body;
  };
  std::vector<bool> is_static_;
  std::vector<CellEntry> cells_;  // kept to reuse their storage
  std::vector<int> large_;
};

}  // namespace tumble
