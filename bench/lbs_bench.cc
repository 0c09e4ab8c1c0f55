// Throughput of the LBS evaluators: 100k vertices, 4 influences, one thread.
// The `ns_per_vertex` counter is the figure to compare with the targets
// (3.3 ns/vertex for positions, 4.3 with normals).
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "model/lbs.h"
#include "model/pose.h"

namespace skinfit {
namespace {

constexpr int kVertices = 100000;
constexpr int kJoints = 64;

struct Data {
  std::vector<SkinMatrixF> matrices;
  std::vector<Eigen::Affine3d> skinning;
  std::vector<uint16_t> joints;
  std::vector<float> weights, positions, normals, out_positions, out_normals;
  SkinWeights skin_weights;
  Eigen::Matrix3Xd rest;
};

Data MakeData(int k) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1, 1);
  std::uniform_int_distribution<int> pick(0, kJoints - 1);
  Data d;
  d.skinning.resize(kJoints);
  for (auto& m : d.skinning) {
    m = Eigen::Affine3d::Identity();
    m.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    m.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
  }
  PackSkinningMatrices(d.skinning, &d.matrices);
  d.joints.resize(static_cast<size_t>(kVertices) * k);
  d.weights.resize(d.joints.size());
  d.skin_weights.joints.resize(k, kVertices);
  d.skin_weights.weights.resize(k, kVertices);
  for (int v = 0; v < kVertices; ++v) {
    float sum = 0;
    for (int i = 0; i < k; ++i) sum += (d.weights[v * k + i] = 0.1f + std::abs(u(rng)));
    for (int i = 0; i < k; ++i) {
      d.weights[v * k + i] /= sum;
      d.joints[v * k + i] = static_cast<uint16_t>(pick(rng));
      d.skin_weights.joints(i, v) = d.joints[v * k + i];
      d.skin_weights.weights(i, v) = d.weights[v * k + i];
    }
  }
  d.positions.resize(3 * kVertices);
  d.normals.resize(3 * kVertices);
  for (float& x : d.positions) x = u(rng) * 10;
  for (float& x : d.normals) x = u(rng);
  d.out_positions.resize(3 * kVertices);
  d.out_normals.resize(3 * kVertices);
  d.rest = Eigen::Map<Eigen::Matrix3Xf>(d.positions.data(), 3, kVertices).cast<double>();
  return d;
}

void Report(benchmark::State& state) {
  state.SetItemsProcessed(state.iterations() * kVertices);
  state.counters["ns_per_vertex"] = benchmark::Counter(static_cast<double>(kVertices) * state.iterations(),
                                                       benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_LbsJob(benchmark::State& state, bool normals, LbsKernel kernel) {
  if (!LbsKernelSupported(kernel)) {
    state.SkipWithError("kernel not supported on this processor");
    return;
  }
  const int k = static_cast<int>(state.range(0));
  Data d = MakeData(k);
  LbsJob job;
  job.vertex_count = kVertices;
  job.influences = k;
  job.matrices = d.matrices.data();
  job.matrix_count = kJoints;
  job.joint_indices = d.joints.data();
  job.weights = d.weights.data();
  job.in_positions = d.positions.data();
  job.out_positions = d.out_positions.data();
  job.kernel = kernel;
  if (normals) {
    job.in_normals = d.normals.data();
    job.out_normals = d.out_normals.data();
  }
  for (auto _ : state) {
    job.Run();
    benchmark::DoNotOptimize(d.out_positions.data());
    benchmark::ClobberMemory();
  }
  Report(state);
}

// Auto is what users get; the others compare kernels in the same run.
void BM_LbsPositions(benchmark::State& s) { BM_LbsJob(s, false, LbsKernel::kAuto); }
void BM_LbsPositionsNormals(benchmark::State& s) { BM_LbsJob(s, true, LbsKernel::kAuto); }
void BM_LbsPositionsPortable(benchmark::State& s) { BM_LbsJob(s, false, LbsKernel::kPortable); }

// The memory floor: reads and writes the same bytes as BM_LbsPositions
// (positions, indices and weights in, positions out) with one add per
// vertex, so its time is the cost of the traffic alone.
void BM_StreamFloor(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  Data d = MakeData(k);
  for (auto _ : state) {
    const float* w = d.weights.data();
    const uint16_t* j = d.joints.data();
    const float* in = d.positions.data();
    float* out = d.out_positions.data();
    for (int v = 0; v < kVertices; ++v) {
      float s = 0;
      for (int i = 0; i < k; ++i) s += w[v * k + i] + j[v * k + i];
      for (int c = 0; c < 3; ++c) out[3 * v + c] = in[3 * v + c] + s;
    }
    benchmark::DoNotOptimize(d.out_positions.data());
    benchmark::ClobberMemory();
  }
  Report(state);
}

// The double-precision reference evaluator, for comparison.
void BM_LbsReferenceDouble(benchmark::State& state) {
  Data d = MakeData(static_cast<int>(state.range(0)));
  Eigen::Matrix3Xd out;
  for (auto _ : state) {
    SkinLbs(d.skinning, d.skin_weights, d.rest, &out);
    benchmark::DoNotOptimize(out.data());
  }
  Report(state);
}

BENCHMARK(BM_LbsPositions)->Arg(4)->Arg(1)->Arg(8)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LbsPositionsNormals)->Arg(4)->Arg(8)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StreamFloor)->Arg(4)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LbsPositionsPortable)->Arg(4)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LbsReferenceDouble)->Arg(4)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace skinfit
