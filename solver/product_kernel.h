// C = A B for the weight fit's one pass over the targets (A: the stacked
// skinning matrices, 4J x 3E; B: a block of target columns, 3E x n), with a
// kernel chosen at run time: AVX-512 or AVX2 + FMA where the processor has
// them, a portable loop elsewhere. The build does not need -march: the wide kernel
// is compiled for its instruction set alone and only called where the
// processor reports it.
#ifndef SKINFIT_SOLVER_PRODUCT_KERNEL_H_
#define SKINFIT_SOLVER_PRODUCT_KERNEL_H_

namespace skinfit {

enum class ProductKernel { kAuto, kPortable, kAvx2, kAvx512 };

// True if `kernel` can run on this processor (kAuto and kPortable always).
bool ProductKernelSupported(ProductKernel kernel);

// What kAuto runs here: AVX-512, else AVX2 + FMA, else the portable loop.
ProductKernel AutoProductKernel();

// All matrices column-major with the given leading dimensions; m a multiple
// of 4. C (m x n) is overwritten. Every kernel sums each entry over k in the
// same order, so results do not depend on the kernel beyond the fused
// multiply-add's single rounding (an unsupported kernel runs the portable
// loop).
void MultiplyBlocks(const double* a, int lda, int m, int k, const double* b, int ldb, int n, double* c, int ldc,
                    ProductKernel kernel = ProductKernel::kAuto);

}  // namespace skinfit

#endif  // SKINFIT_SOLVER_PRODUCT_KERNEL_H_
