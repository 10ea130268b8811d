// Shared small types of the rsolc engine. Everything is SI.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <stdexcept>
#include <string>

namespace rsolc {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// A non-owning view of a row-major (rows x cols) double array, as handed
// over by NumPy without copying. A stride of 0 between rows broadcasts one
// row to all of them.
struct ConstMatrixView {
  const double* data = nullptr;
  std::size_t rows = 0;
  std::size_t cols = 0;
  std::size_t row_stride = 0;  // in doubles
  const double* row(std::size_t i) const { return data + i * row_stride; }
};

// Raised for inputs that break the engine's contract (bad shape, bad value).
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

inline void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidArgument(what);
}

}  // namespace rsolc
