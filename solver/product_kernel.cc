#include "solver/product_kernel.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define SKINFIT_HAVE_X86 1
#endif

namespace skinfit {

namespace {

void RunPortable(const double* a, int lda, int m, int k, const double* b, int ldb, int n, double* c, int ldc) {
  for (int j = 0; j < n; ++j) {
    double* cj = c + static_cast<long>(j) * ldc;
    for (int i = 0; i < m; ++i) cj[i] = 0;
    const double* bj = b + static_cast<long>(j) * ldb;
    for (int p = 0; p < k; ++p) {
      const double* ap = a + static_cast<long>(p) * lda;
      const double bp = bj[p];
      for (int i = 0; i < m; ++i) cj[i] += ap[i] * bp;
    }
  }
}

#ifdef SKINFIT_HAVE_X86
// A tile of 4R rows x C columns held in R x C registers over the whole k.
template <int R, int C>
__attribute__((target("avx2,fma"))) inline void TileAvx2(const double* a, int lda, int k, const double* b, int ldb,
                                                         double* c, int ldc) {
  __m256d acc[R][C];
  for (int r = 0; r < R; ++r)
    for (int q = 0; q < C; ++q) acc[r][q] = _mm256_setzero_pd();
  for (int p = 0; p < k; ++p) {
    const double* ap = a + static_cast<long>(p) * lda;
    __m256d av[R];
    for (int r = 0; r < R; ++r) av[r] = _mm256_loadu_pd(ap + 4 * r);
    for (int q = 0; q < C; ++q) {
      const __m256d bv = _mm256_broadcast_sd(b + static_cast<long>(q) * ldb + p);
      for (int r = 0; r < R; ++r) acc[r][q] = _mm256_fmadd_pd(av[r], bv, acc[r][q]);
    }
  }
  for (int q = 0; q < C; ++q)
    for (int r = 0; r < R; ++r) _mm256_storeu_pd(c + static_cast<long>(q) * ldc + 4 * r, acc[r][q]);
}

// The main tile, 16 x 3, with its twelve accumulators named so that they
// stay in registers (the compiler keeps an array of them in memory).
__attribute__((target("avx2,fma"))) void Tile16x3Avx2(const double* a, int lda, int k, const double* b, int ldb,
                                                     double* c, int ldc) {
  __m256d c00 = _mm256_setzero_pd(), c10 = c00, c20 = c00, c30 = c00;
  __m256d c01 = c00, c11 = c00, c21 = c00, c31 = c00;
  __m256d c02 = c00, c12 = c00, c22 = c00, c32 = c00;
  const double* b0 = b;
  const double* b1 = b + ldb;
  const double* b2 = b + 2 * static_cast<long>(ldb);
  for (int p = 0; p < k; ++p) {
    const double* ap = a + static_cast<long>(p) * lda;
    const __m256d a0 = _mm256_loadu_pd(ap), a1 = _mm256_loadu_pd(ap + 4), a2 = _mm256_loadu_pd(ap + 8),
                  a3 = _mm256_loadu_pd(ap + 12);
    __m256d bv = _mm256_broadcast_sd(b0 + p);
    c00 = _mm256_fmadd_pd(a0, bv, c00);
    c10 = _mm256_fmadd_pd(a1, bv, c10);
    c20 = _mm256_fmadd_pd(a2, bv, c20);
    c30 = _mm256_fmadd_pd(a3, bv, c30);
    bv = _mm256_broadcast_sd(b1 + p);
    c01 = _mm256_fmadd_pd(a0, bv, c01);
    c11 = _mm256_fmadd_pd(a1, bv, c11);
    c21 = _mm256_fmadd_pd(a2, bv, c21);
    c31 = _mm256_fmadd_pd(a3, bv, c31);
    bv = _mm256_broadcast_sd(b2 + p);
    c02 = _mm256_fmadd_pd(a0, bv, c02);
    c12 = _mm256_fmadd_pd(a1, bv, c12);
    c22 = _mm256_fmadd_pd(a2, bv, c22);
    c32 = _mm256_fmadd_pd(a3, bv, c32);
  }
  double* d0 = c;
  double* d1 = c + ldc;
  double* d2 = c + 2 * static_cast<long>(ldc);
  _mm256_storeu_pd(d0, c00);
  _mm256_storeu_pd(d0 + 4, c10);
  _mm256_storeu_pd(d0 + 8, c20);
  _mm256_storeu_pd(d0 + 12, c30);
  _mm256_storeu_pd(d1, c01);
  _mm256_storeu_pd(d1 + 4, c11);
  _mm256_storeu_pd(d1 + 8, c21);
  _mm256_storeu_pd(d1 + 12, c31);
  _mm256_storeu_pd(d2, c02);
  _mm256_storeu_pd(d2 + 4, c12);
  _mm256_storeu_pd(d2 + 8, c22);
  _mm256_storeu_pd(d2 + 12, c32);
}

template <int R>
__attribute__((target("avx2,fma"))) void RowPanelAvx2(const double* a, int lda, int k, const double* b, int ldb,
                                                      int n, double* c, int ldc) {
  int j = 0;
  for (; j + 3 <= n; j += 3) {
    if (R == 4) {
      Tile16x3Avx2(a, lda, k, b + static_cast<long>(j) * ldb, ldb, c + static_cast<long>(j) * ldc, ldc);
    } else {
      TileAvx2<R, 3>(a, lda, k, b + static_cast<long>(j) * ldb, ldb, c + static_cast<long>(j) * ldc, ldc);
    }
  }
  for (; j < n; ++j) TileAvx2<R, 1>(a, lda, k, b + static_cast<long>(j) * ldb, ldb, c + static_cast<long>(j) * ldc, ldc);
}

// 16 x 6 in twelve 512-bit accumulators.
__attribute__((target("avx512f"))) void Tile16x6Avx512(const double* a, int lda, int k, const double* b, int ldb,
                                                      double* c, int ldc) {
  __m512d c00 = _mm512_setzero_pd(), c10 = c00, c01 = c00, c11 = c00, c02 = c00, c12 = c00;
  __m512d c03 = c00, c13 = c00, c04 = c00, c14 = c00, c05 = c00, c15 = c00;
  const long sb = ldb;
  for (int p = 0; p < k; ++p) {
    const double* ap = a + static_cast<long>(p) * lda;
    const __m512d a0 = _mm512_loadu_pd(ap), a1 = _mm512_loadu_pd(ap + 8);
    const double* bp = b + p;
    __m512d bv = _mm512_set1_pd(bp[0]);
    c00 = _mm512_fmadd_pd(a0, bv, c00);
    c10 = _mm512_fmadd_pd(a1, bv, c10);
    bv = _mm512_set1_pd(bp[sb]);
    c01 = _mm512_fmadd_pd(a0, bv, c01);
    c11 = _mm512_fmadd_pd(a1, bv, c11);
    bv = _mm512_set1_pd(bp[2 * sb]);
    c02 = _mm512_fmadd_pd(a0, bv, c02);
    c12 = _mm512_fmadd_pd(a1, bv, c12);
    bv = _mm512_set1_pd(bp[3 * sb]);
    c03 = _mm512_fmadd_pd(a0, bv, c03);
    c13 = _mm512_fmadd_pd(a1, bv, c13);
    bv = _mm512_set1_pd(bp[4 * sb]);
    c04 = _mm512_fmadd_pd(a0, bv, c04);
    c14 = _mm512_fmadd_pd(a1, bv, c14);
    bv = _mm512_set1_pd(bp[5 * sb]);
    c05 = _mm512_fmadd_pd(a0, bv, c05);
    c15 = _mm512_fmadd_pd(a1, bv, c15);
  }
  const long sc = ldc;
  _mm512_storeu_pd(c, c00);
  _mm512_storeu_pd(c + 8, c10);
  _mm512_storeu_pd(c + sc, c01);
  _mm512_storeu_pd(c + sc + 8, c11);
  _mm512_storeu_pd(c + 2 * sc, c02);
  _mm512_storeu_pd(c + 2 * sc + 8, c12);
  _mm512_storeu_pd(c + 3 * sc, c03);
  _mm512_storeu_pd(c + 3 * sc + 8, c13);
  _mm512_storeu_pd(c + 4 * sc, c04);
  _mm512_storeu_pd(c + 4 * sc + 8, c14);
  _mm512_storeu_pd(c + 5 * sc, c05);
  _mm512_storeu_pd(c + 5 * sc + 8, c15);
}

// Row panels of 16 (the A panel, 16 x k, stays in the first-level cache
// while the columns stream past it), then the last 4, 8 or 12 rows.
__attribute__((target("avx2,fma"))) void RunAvx2(const double* a, int lda, int m, int k, const double* b, int ldb,
                                                 int n, double* c, int ldc) {
  int i = 0;
  for (; i + 16 <= m; i += 16) RowPanelAvx2<4>(a + i, lda, k, b, ldb, n, c + i, ldc);
  switch ((m - i) / 4) {
    case 3:
      RowPanelAvx2<3>(a + i, lda, k, b, ldb, n, c + i, ldc);
      break;
    case 2:
      RowPanelAvx2<2>(a + i, lda, k, b, ldb, n, c + i, ldc);
      break;
    case 1:
      RowPanelAvx2<1>(a + i, lda, k, b, ldb, n, c + i, ldc);
      break;
    default:
      break;
  }
}
// The same with 16 x 6 AVX-512 tiles where they fit; the edges by AVX2.
__attribute__((target("avx512f,avx2,fma"))) void RunAvx512(const double* a, int lda, int m, int k, const double* b,
                                                          int ldb, int n, double* c, int ldc) {
  int i = 0;
  const int n6 = n - n % 6;
  for (; i + 16 <= m; i += 16) {
    for (int j = 0; j < n6; j += 6) {
      Tile16x6Avx512(a + i, lda, k, b + static_cast<long>(j) * ldb, ldb, c + i + static_cast<long>(j) * ldc, ldc);
    }
  }
  if (n6 < n) RunAvx2(a, lda, i, k, b + static_cast<long>(n6) * ldb, ldb, n - n6, c + static_cast<long>(n6) * ldc, ldc);
  if (i < m) RunAvx2(a + i, lda, m - i, k, b, ldb, n, c + i, ldc);
}
#endif

}  // namespace

bool ProductKernelSupported(ProductKernel kernel) {
#ifdef SKINFIT_HAVE_X86
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  static const bool avx512 = avx2 && __builtin_cpu_supports("avx512f");
  switch (kernel) {
    case ProductKernel::kAvx2:
      return avx2;
    case ProductKernel::kAvx512:
      return avx512;
    default:
      return true;
  }
#else
  return kernel == ProductKernel::kAuto || kernel == ProductKernel::kPortable;
#endif
}

ProductKernel AutoProductKernel() {
  if (ProductKernelSupported(ProductKernel::kAvx512)) return ProductKernel::kAvx512;
  if (ProductKernelSupported(ProductKernel::kAvx2)) return ProductKernel::kAvx2;
  return ProductKernel::kPortable;
}

void MultiplyBlocks(const double* a, int lda, int m, int k, const double* b, int ldb, int n, double* c, int ldc,
                    ProductKernel kernel) {
  if (kernel == ProductKernel::kAuto) kernel = AutoProductKernel();
  if (!ProductKernelSupported(kernel)) kernel = ProductKernel::kPortable;
#ifdef SKINFIT_HAVE_X86
  if (kernel == ProductKernel::kAvx512) {
    RunAvx512(a, lda, m, k, b, ldb, n, c, ldc);
    return;
  }
  if (kernel == ProductKernel::kAvx2) {
    RunAvx2(a, lda, m, k, b, ldb, n, c, ldc);
    return;
  }
#endif
  RunPortable(a, lda, m, k, b, ldb, n, c, ldc);
}

}  // namespace skinfit
