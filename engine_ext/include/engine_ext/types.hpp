// Basic numeric types shared by every engine_ext file.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products
#include <cstdint>
#include <stdexcept>
#include <string>

// Inlining in the hot contact loops. The loops are flattened (everything they call is inlined
// into them by the IPA inliner); the small slot functions are forced inline everywhere. Forcing
// the whole contact kernel inline instead (early inlining) made GCC 12 spill registers: 9-12 %
// more instructions than the same code written in the loop (callgrind, docs/performance.md).
// EE_INLINE_LAMBDA: a lambda that a lane loop's target function calls. Not inlined, GCC left
// what it calls out of line, compiled for generic x86-64 (rolling off: 1.6x slower).
#if defined(__GNUC__)
#define EE_HOT inline __attribute__((always_inline))
#define EE_FLATTEN __attribute__((flatten))
#define EE_INLINE_LAMBDA __attribute__((always_inline))
#define EE_PREFETCH(addr) __builtin_prefetch(addr)
#else
#define EE_HOT inline
#define EE_FLATTEN
#define EE_INLINE_LAMBDA
#define EE_PREFETCH(addr) ((void)0)
#endif

namespace ee {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec3i = Eigen::Matrix<int, 3, 1>;

// Raised for bad user input; the Python layer maps it to ValueError.
struct InputError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// Raised when a run goes numerically unstable; maps to engine_ext.InstabilityError.
struct InstabilityError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Throws InputError("<name> = <value>: <allowed>") unless ok.
inline void require(bool ok, const std::string& name, double value, const std::string& allowed) {
  if (!ok) throw InputError(name + " = " + std::to_string(value) + " is out of range: " + allowed);
}

}  // namespace ee
