#include "tumble/energy/energy_terms.hpp"

#include "math/parallel.hpp"

namespace tumble {

double EnergyTerms::value(const Poses& poses) const {
  double total = 0.0;  // in term order, whatever the thread count
  for_each_list([&](const auto& list, const std::vector<char>*) {
    total = parallel_sum(
        list.size(), [&](size_t i) { return list[i].value(poses); }, total);
  });
  return total;
}

}  // namespace tumble
