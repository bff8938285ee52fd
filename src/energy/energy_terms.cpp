#include "tumble/energy/energy_terms.hpp"

#include "math/parallel.hpp"

namespace tumble {

double EnergyTerms::value(const Poses& poses) const {
  double total = 0.0;
  std::vector<double> values;
  for_each_list([&](const auto& list, const std::vector<char>*) {
    values.resize(list.size());
    parallel_for(list.size(), [&](size_t i) { values[i] = list[i].value(poses); });
    for (double v : values) total += v;  // in term order, whatever the thread count
  });
  return total;
}

}  // namespace tumble
