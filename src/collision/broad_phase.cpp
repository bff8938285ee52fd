#include "tumble/collision/broad_phase.hpp"

#include <btBulletCollisionCommon.h>

#include <algorithm>
#include <stdexcept>

namespace tumble {
namespace {

btVector3 to_bt(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

}  // namespace

struct BroadPhase::Impl {
  btDbvtBroadphase tree;
  std::vector<btBroadphaseProxy*> proxies;
  std::vector<int> ids;  // proxies' client objects point here
  std::vector<bool> is_static;
};

BroadPhase::BroadPhase(const std::vector<bool>& is_static) : impl_(std::make_unique<Impl>()) {
  const size_t n = is_static.size();
  impl_->is_static = is_static;
  impl_->ids.resize(n);
  impl_->proxies.resize(n);
  for (size_t i = 0; i < n; ++i) {
    impl_->ids[i] = static_cast<int>(i);
    const int group =
        is_static[i] ? btBroadphaseProxy::StaticFilter : btBroadphaseProxy::DefaultFilter;
    const int mask = is_static[i] ? btBroadphaseProxy::AllFilter ^ btBroadphaseProxy::StaticFilter
                                  : btBroadphaseProxy::AllFilter;
    // No dispatcher: the tree is used for pairs only, no collision algorithms are ever created.
    impl_->proxies[i] = impl_->tree.createProxy(btVector3(0, 0, 0), btVector3(0, 0, 0), 0,
                                                &impl_->ids[i], group, mask, nullptr);
  }
}

BroadPhase::~BroadPhase() {
  if (!impl_) return;
  for (btBroadphaseProxy* p : impl_->proxies) impl_->tree.destroyProxy(p, nullptr);
}
BroadPhase::BroadPhase(BroadPhase&&) noexcept = default;
BroadPhase& BroadPhase::operator=(BroadPhase&&) noexcept = default;

std::vector<std::pair<int, int>> BroadPhase::overlapping_pairs(
    const std::vector<Eigen::AlignedBox3d>& boxes) {
  if (boxes.size() != impl_->proxies.size())
    throw std::invalid_argument("broad phase: one box per body expected");
  for (size_t i = 0; i < boxes.size(); ++i)
    impl_->tree.setAabb(impl_->proxies[i], to_bt(boxes[i].min()), to_bt(boxes[i].max()), nullptr);
  impl_->tree.calculateOverlappingPairs(nullptr);
  const btBroadphasePairArray& found =
      impl_->tree.getOverlappingPairCache()->getOverlappingPairArray();
  std::vector<std::pair<int, int>> pairs;
  pairs.reserve(static_cast<size_t>(found.size()));
  for (int k = 0; k < found.size(); ++k) {
    int i = *static_cast<const int*>(found[k].m_pProxy0->m_clientObject);
    int j = *static_cast<const int*>(found[k].m_pProxy1->m_clientObject);
    if (i > j) std::swap(i, j);
    if (impl_->is_static[static_cast<size_t>(i)] && impl_->is_static[static_cast<size_t>(j)])
      continue;
    if (!boxes[static_cast<size_t>(i)].intersects(boxes[static_cast<size_t>(j)])) continue;
    pairs.emplace_back(i, j);
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

}  // namespace tumble
