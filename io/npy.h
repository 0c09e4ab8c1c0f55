// NumPy .npy arrays of target positions: the binary target format for
// pipelines that write many examples (one file for a whole example set, no
// text to parse). Version 1.0, 2.0 or 3.0 headers; dtype little-endian
// float32 ('<f4') or float64 ('<f8'); C order; shape (V, 3) for one
// target or (N, V, 3) for N of them, picked by index. numpy writes it with
//   numpy.save("targets.npy", positions.astype(numpy.float32))
#ifndef SKINFIT_IO_NPY_H_
#define SKINFIT_IO_NPY_H_

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "model/status.h"

namespace skinfit {

struct NpyArray {
  std::vector<long long> shape;
  bool float32 = false;
  std::string bytes;  // the whole file
  size_t data_offset = 0;

  // Targets in the array: 1 for (V, 3), N for (N, V, 3).
  long long targets() const { return shape.size() == 3 ? shape[0] : 1; }
  long long vertices() const { return shape.size() == 3 ? shape[1] : shape[0]; }
};

// Parses a .npy file's bytes (`path` names it in errors: magic, version,
// header, dtype, order, shape, size, non-finite values are refused).
Status ParseNpy(std::string bytes, const std::string& path, NpyArray* out);

// Reads a .npy file.
Status ReadNpy(const std::string& path, NpyArray* out);

// Target `index` of the array as 3 x V positions (every value finite, else
// the error names the target and vertex).
Status NpyTarget(const NpyArray& array, const std::string& path, long long index, Eigen::Matrix3Xd* positions);

// The bytes of a .npy file holding 3 x V positions per target (float32 or
// float64; shape (V, 3) for one, (N, V, 3) for several).
std::string FormatNpy(const std::vector<Eigen::Matrix3Xd>& targets, bool float32, bool stacked);

}  // namespace skinfit

#endif  // SKINFIT_IO_NPY_H_
