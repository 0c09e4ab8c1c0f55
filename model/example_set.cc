#include "model/example_set.h"

namespace skinfit {

std::vector<int> ExampleSet::TrainingIndices() const {
  std::vector<int> out;
  for (int e = 0; e < training; ++e) out.push_back(e);
  return out;
}

std::vector<int> ExampleSet::HoldoutIndices() const {
  std::vector<int> out;
  for (int e = training; e < size(); ++e) out.push_back(e);
  return out;
}

}  // namespace skinfit
