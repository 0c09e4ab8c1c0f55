#include "model/lbs.h"

#include <cassert>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define SKINFIT_HAVE_X86 1
#endif

namespace skinfit {

namespace {

// The blended 3 x 4 matrix of vertex v.
Eigen::Matrix<double, 3, 4> BlendedMatrix(const std::vector<Eigen::Affine3d>& skinning, const SkinWeights& weights,
                                          int v) {
  Eigen::Matrix<double, 3, 4> m = Eigen::Matrix<double, 3, 4>::Zero();
  for (int k = 0; k < weights.max_influences(); ++k) {
    const double w = weights.weights(k, v);
    if (w == 0) continue;
    m.noalias() += w * skinning[weights.joints(k, v)].matrix().topRows<3>();
  }
  return m;
}

#if defined(__x86_64__) || defined(__i386__)
// Double-precision LBS with AVX2 + FMA: each joint's matrix as four padded
// columns [c0 c1 c2 t] (16 doubles); per vertex the weighted columns are
// summed, then applied to (x, y, z, 1).
__attribute__((target("avx2,fma"))) void SkinLbsAvx2(const std::vector<Eigen::Affine3d>& skinning,
                                                    const SkinWeights& weights, const Eigen::Matrix3Xd& rest,
                                                    Eigen::Matrix3Xd* out) {
  std::vector<double> cols(16 * skinning.size() + 4);
  for (size_t j = 0; j < skinning.size(); ++j) {
    const Eigen::Matrix4d& m = skinning[j].matrix();
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) cols[16 * j + 4 * c + r] = m(r, c);
      cols[16 * j + 4 * c + 3] = 0;
    }
  }
  const int k_max = weights.max_influences();
  const int v_count = static_cast<int>(rest.cols());
  double* o = out->data();
  for (int v = 0; v < v_count; ++v) {
    __m256d a0 = _mm256_setzero_pd(), a1 = a0, a2 = a0, a3 = a0;
    for (int k = 0; k < k_max; ++k) {
      const double w = weights.weights(k, v);
      if (w == 0) continue;
      const double* m = &cols[16 * static_cast<size_t>(weights.joints(k, v))];
      const __m256d wv = _mm256_set1_pd(w);
      a0 = _mm256_fmadd_pd(wv, _mm256_loadu_pd(m), a0);
      a1 = _mm256_fmadd_pd(wv, _mm256_loadu_pd(m + 4), a1);
      a2 = _mm256_fmadd_pd(wv, _mm256_loadu_pd(m + 8), a2);
      a3 = _mm256_fmadd_pd(wv, _mm256_loadu_pd(m + 12), a3);
    }
    const double* p = rest.data() + 3 * static_cast<size_t>(v);
    __m256d r = _mm256_fmadd_pd(a0, _mm256_set1_pd(p[0]), a3);
    r = _mm256_fmadd_pd(a1, _mm256_set1_pd(p[1]), r);
    r = _mm256_fmadd_pd(a2, _mm256_set1_pd(p[2]), r);
    alignas(32) double res[4];
    _mm256_store_pd(res, r);
    o[3 * static_cast<size_t>(v)] = res[0];
    o[3 * static_cast<size_t>(v) + 1] = res[1];
    o[3 * static_cast<size_t>(v) + 2] = res[2];
  }
}
#endif

}  // namespace

void SkinLbs(const std::vector<Eigen::Affine3d>& skinning, const SkinWeights& weights, const Eigen::Matrix3Xd& rest,
             Eigen::Matrix3Xd* out) {
  assert(weights.vertex_count() == rest.cols());
  out->resize(3, rest.cols());
#if defined(__x86_64__) || defined(__i386__)
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2 && out->data() != rest.data()) {
    SkinLbsAvx2(skinning, weights, rest, out);
    return;
  }
#endif
  for (int v = 0; v < rest.cols(); ++v) {
    const Eigen::Matrix<double, 3, 4> m = BlendedMatrix(skinning, weights, v);
    out->col(v) = m.leftCols<3>() * rest.col(v) + m.col(3);
  }
}

void SkinLbsNormals(const std::vector<Eigen::Affine3d>& skinning, const SkinWeights& weights,
                    const Eigen::Matrix3Xd& rest_normals, Eigen::Matrix3Xd* out_normals) {
  assert(weights.vertex_count() == rest_normals.cols());
  out_normals->resize(3, rest_normals.cols());
  for (int v = 0; v < rest_normals.cols(); ++v) {
    const Eigen::Matrix3d a = BlendedMatrix(skinning, weights, v).leftCols<3>();
    // The cofactor matrix is det(A) * A^-T: the same direction as the inverse
    // transpose (up to the sign of det), without dividing by det.
    Eigen::Matrix3d cof;
    cof.col(0) = a.col(1).cross(a.col(2));
    cof.col(1) = a.col(2).cross(a.col(0));
    cof.col(2) = a.col(0).cross(a.col(1));
    Eigen::Vector3d n = cof * rest_normals.col(v);
    if (a.determinant() < 0) n = -n;
    const double len = n.norm();
    out_normals->col(v) = len > 0 ? Eigen::Vector3d(n / len) : n;
  }
}

void PackSkinningMatrices(const std::vector<Eigen::Affine3d>& skinning, std::vector<SkinMatrixF>* packed) {
  packed->resize(skinning.size());
  for (size_t j = 0; j < skinning.size(); ++j) {
    const Eigen::Matrix4d& m = skinning[j].matrix();
    float* p = (*packed)[j].m;
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) p[4 * c + r] = static_cast<float>(m(r, c));
      p[4 * c + 3] = c == 3 ? 1.0f : 0.0f;
    }
  }
}

LbsKernel AutoLbsKernel() {
  if (LbsKernelSupported(LbsKernel::kAvx2)) return LbsKernel::kAvx2;
  return LbsKernel::kPortable;
}

bool LbsJob::Validate() const {
  if (vertex_count < 0 || influences < 1 || influences > 8) return false;
  if (vertex_count == 0) return true;
  if (!matrices || matrix_count <= 0 || !joint_indices || !weights || !in_positions || !out_positions) {
    return false;
  }
  if ((in_normals == nullptr) != (out_normals == nullptr)) return false;
  return true;
}

namespace {

// Portable kernel: the same arithmetic as the AVX2 one, in scalar floats.
template <int K, bool kNormals>
void RunPortable(const LbsJob& job) {
  for (int v = 0; v < job.vertex_count; ++v) {
    const uint16_t* ji = job.joint_indices + static_cast<size_t>(v) * K;
    const float* wi = job.weights + static_cast<size_t>(v) * K;
    float m[16];
    const float* m0 = job.matrices[ji[0]].m;
    for (int i = 0; i < 16; ++i) m[i] = wi[0] * m0[i];
    for (int k = 1; k < K; ++k) {
      const float* mk = job.matrices[ji[k]].m;
      for (int i = 0; i < 16; ++i) m[i] += wi[k] * mk[i];
    }
    const float* p = job.in_positions + 3 * static_cast<size_t>(v);
    const float x = p[0], y = p[1], z = p[2];
    float* o = job.out_positions + 3 * static_cast<size_t>(v);
    for (int r = 0; r < 3; ++r) o[r] = m[r] * x + m[4 + r] * y + m[8 + r] * z + m[12 + r];
    if (kNormals) {
      const float* n = job.in_normals + 3 * static_cast<size_t>(v);
      const float nx = n[0], ny = n[1], nz = n[2];
      float* on = job.out_normals + 3 * static_cast<size_t>(v);
      for (int r = 0; r < 3; ++r) on[r] = m[r] * nx + m[4 + r] * ny + m[8 + r] * nz;
    }
  }
}

#ifdef SKINFIT_HAVE_X86
// out = [c0|c1] * [x..|y..] + [c2|c3] * [z..|w..], halves added, where w
// comes from `w_lane` (1 for positions, 0 for normals). Stores exactly three
// floats, so out may alias in.
__attribute__((target("avx2,fma"))) inline void TransformAvx2(__m256 a01, __m256 a23, const float* in, __m256 w_lane,
                                                              float* out) {
  const __m256 xy = _mm256_blend_ps(_mm256_broadcast_ss(in), _mm256_broadcast_ss(in + 1), 0xF0);
  const __m256 zw = _mm256_blend_ps(_mm256_broadcast_ss(in + 2), w_lane, 0xF0);
  const __m256 s = _mm256_fmadd_ps(a23, zw, _mm256_mul_ps(a01, xy));
  const __m128 r = _mm_add_ps(_mm256_castps256_ps128(s), _mm256_extractf128_ps(s, 1));
  _mm_storel_pi(reinterpret_cast<__m64*>(out), r);
  _mm_store_ss(out + 2, _mm_movehl_ps(r, r));
}

// Each matrix is two 256-bit registers, [c0 | c1] and [c2 | c3]. The blend is
// 2 FMAs per influence; the transform multiplies [c0|c1] by [x..|y..] and
// [c2|c3] by [z..|1..] and adds the two halves.
template <int K, bool kNormals>
__attribute__((target("avx2,fma"))) void RunAvx2(const LbsJob& job) {
  const float* mats = job.matrices[0].m;
  const __m256 ones = _mm256_set1_ps(1.0f);
  const __m256 zeros = _mm256_setzero_ps();
  for (int v = 0; v < job.vertex_count; ++v) {
    const uint16_t* ji = job.joint_indices + static_cast<size_t>(v) * K;
    const float* wi = job.weights + static_cast<size_t>(v) * K;
    __m256 w = _mm256_broadcast_ss(wi);
    const float* mk = mats + 16 * static_cast<size_t>(ji[0]);
    __m256 a01 = _mm256_mul_ps(w, _mm256_load_ps(mk));
    __m256 a23 = _mm256_mul_ps(w, _mm256_load_ps(mk + 8));
    for (int k = 1; k < K; ++k) {
      w = _mm256_broadcast_ss(wi + k);
      mk = mats + 16 * static_cast<size_t>(ji[k]);
      a01 = _mm256_fmadd_ps(w, _mm256_load_ps(mk), a01);
      a23 = _mm256_fmadd_ps(w, _mm256_load_ps(mk + 8), a23);
    }
    const size_t at = 3 * static_cast<size_t>(v);
    TransformAvx2(a01, a23, job.in_positions + at, ones, job.out_positions + at);
    if (kNormals) TransformAvx2(a01, a23, job.in_normals + at, zeros, job.out_normals + at);
  }
}

#endif

template <int K>
void Dispatch(const LbsJob& job, LbsKernel kernel) {
  const bool normals = job.in_normals != nullptr;
#ifdef SKINFIT_HAVE_X86
  if (kernel == LbsKernel::kAvx2) {
    normals ? RunAvx2<K, true>(job) : RunAvx2<K, false>(job);
    return;
  }
#endif
  normals ? RunPortable<K, true>(job) : RunPortable<K, false>(job);
}

}  // namespace

bool LbsKernelSupported(LbsKernel kernel) {
#ifdef SKINFIT_HAVE_X86
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  switch (kernel) {
    case LbsKernel::kAuto:
    case LbsKernel::kPortable:
      return true;
    case LbsKernel::kAvx2:
      return avx2;
  }
  return false;
#else
  return kernel == LbsKernel::kAuto || kernel == LbsKernel::kPortable;
#endif
}

bool LbsJob::Run() const {
  if (!Validate() || !LbsKernelSupported(kernel)) return false;
  if (vertex_count == 0) return true;
  const LbsKernel k = kernel == LbsKernel::kAuto ? AutoLbsKernel() : kernel;
  switch (influences) {
    case 1:
      Dispatch<1>(*this, k);
      break;
    case 2:
      Dispatch<2>(*this, k);
      break;
    case 3:
      Dispatch<3>(*this, k);
      break;
    case 4:
      Dispatch<4>(*this, k);
      break;
    case 5:
      Dispatch<5>(*this, k);
      break;
    case 6:
      Dispatch<6>(*this, k);
      break;
    case 7:
      Dispatch<7>(*this, k);
      break;
    case 8:
      Dispatch<8>(*this, k);
      break;
  }
  return true;
}

}  // namespace skinfit
