#include "model/example_set.h"

namespace skinfit {

std::vector<int> ExampleSet::TrainingIndices() const {
  std::vector<int> out;
  for (int e = 0; e < training; ++e) out.push_back(e);
  return out;
}

namespace {

void Permute(ExampleSet* set, const std::vector<int>& from) {
  std::vector<Example> examples(from.size());
  Eigen::MatrixXd targets(set->targets.rows(), set->targets.cols());
  for (size_t i = 0; i < from.size(); ++i) {
    examples[i] = std::move(set->examples[from[i]]);
    targets.middleRows(3 * i, 3) = set->targets.middleRows(3 * from[i], 3);
  }
  set->examples = std::move(examples);
  set->targets = std::move(targets);
}

}  // namespace

std::vector<int> ExampleSet::MoveToEndOfTraining(const std::vector<int>& which) {
  std::vector<char> moved(size(), 0);
  for (int e : which)
    if (e >= 0 && e < training) moved[e] = 1;
  std::vector<int> from;
  for (int e = 0; e < training; ++e)
    if (!moved[e]) from.push_back(e);
  for (int e = 0; e < training; ++e)
    if (moved[e]) from.push_back(e);
  for (int e = training; e < size(); ++e) from.push_back(e);
  Permute(this, from);
  return from;
}

void ExampleSet::RestoreOrder(const std::vector<int>& permutation) {
  std::vector<int> inverse(permutation.size());
  for (size_t i = 0; i < permutation.size(); ++i) inverse[permutation[i]] = static_cast<int>(i);
  Permute(this, inverse);
}

std::vector<int> ExampleSet::HoldoutIndices() const {
  std::vector<int> out;
  for (int e = training; e < size(); ++e) out.push_back(e);
  return out;
}

}  // namespace skinfit
