// Lanes: the scalar types the contact kernel is written in. The kernel (contact_kernel.hpp) and
// the law's slot functions (contact_law.hpp) are templates over one real type R:
//  - R = double: one contact at a time (walls, kernel_isa sse2, the Python bindings);
//  - R = Pack4: four contacts side by side, one per lane (the pair loop, pair_loop.cpp).
// Every operation on a Pack4 is the same IEEE operation on each lane as on a double (no fused
// multiply-add, no reassociation, the same order of terms), so a contact's forces are bitwise
// the same whichever way it is evaluated. Branches become selects: both sides are computed and
// each lane keeps its own, and std::min/max keep their exact semantics (which operand wins a
// tie or a NaN). Why lanes: one contact is a chain of dependent square roots and divisions
// (about 300 cycles), so one core sat waiting on latency; four independent chains fill it
// (docs/performance_history.md, "Four contacts per lane group").
#pragma once
#include <cmath>

#include "types.hpp"

namespace ee {

// Four doubles and four lane masks (all bits set = true), as GCC/clang vector extensions: the
// compiler emits SSE2 pairs on generic x86-64, and one AVX register where the target has it.
typedef double Pack4 __attribute__((vector_size(32)));
typedef long Mask4 __attribute__((vector_size(32)));
typedef double Pack8 __attribute__((vector_size(64)));
typedef long Mask8 __attribute__((vector_size(64)));

template <class R> struct LaneTraits;
template <> struct LaneTraits<double> {
  using Mask = bool;
  static constexpr int width = 1;
};
template <> struct LaneTraits<Pack4> {
  using Mask = Mask4;
  static constexpr int width = 4;
};
template <> struct LaneTraits<Pack8> {
  using Mask = Mask8;
  static constexpr int width = 8;
};
template <class R> using MaskOf = typename LaneTraits<R>::Mask;

// ---- scalar lanes ---------------------------------------------------------------------------
EE_HOT double splat(double v, double) { return v; }
EE_HOT bool splat_mask(bool v, double) { return v; }
EE_HOT double select(bool m, double a, double b) { return m ? a : b; }
EE_HOT bool select(bool m, bool a, bool b) { return m ? a : b; }
EE_HOT bool any(bool m) { return m; }
EE_HOT bool all(bool m) { return m; }
EE_HOT bool lane_not(bool m) { return !m; }
EE_HOT double lane_sqrt(double a) { return std::sqrt(a); }

// ---- four lanes -------------------------------------------------------------------------------
EE_HOT Pack4 splat(double v, Pack4) { return Pack4{v, v, v, v}; }
EE_HOT Mask4 splat_mask(bool v, Pack4) {
  const long b = v ? -1 : 0;
  return Mask4{b, b, b, b};
}
EE_HOT Pack4 select(Mask4 m, Pack4 a, Pack4 b) { return m ? a : b; }
EE_HOT Mask4 select(Mask4 m, Mask4 a, Mask4 b) { return m ? a : b; }
EE_HOT bool any(Mask4 m) { return (m[0] | m[1] | m[2] | m[3]) != 0; }
EE_HOT bool all(Mask4 m) { return (m[0] & m[1] & m[2] & m[3]) != 0; }
EE_HOT Mask4 lane_not(Mask4 m) { return ~m; }
EE_HOT Pack4 lane_sqrt(Pack4 a) {  // correctly rounded per lane, as std::sqrt
  return Pack4{std::sqrt(a[0]), std::sqrt(a[1]), std::sqrt(a[2]), std::sqrt(a[3])};
}

// ---- eight lanes ------------------------------------------------------------------------------
EE_HOT Pack8 splat(double v, Pack8) { return Pack8{v, v, v, v, v, v, v, v}; }
EE_HOT Mask8 splat_mask(bool v, Pack8) {
  const long b = v ? -1 : 0;
  return Mask8{b, b, b, b, b, b, b, b};
}
EE_HOT Pack8 select(Mask8 m, Pack8 a, Pack8 b) { return m ? a : b; }
EE_HOT Mask8 select(Mask8 m, Mask8 a, Mask8 b) { return m ? a : b; }
EE_HOT bool any(Mask8 m) { return (m[0] | m[1] | m[2] | m[3] | m[4] | m[5] | m[6] | m[7]) != 0; }
EE_HOT bool all(Mask8 m) { return (m[0] & m[1] & m[2] & m[3] & m[4] & m[5] & m[6] & m[7]) != 0; }
EE_HOT Mask8 lane_not(Mask8 m) { return ~m; }
EE_HOT Pack8 lane_sqrt(Pack8 a) {
  return Pack8{std::sqrt(a[0]), std::sqrt(a[1]), std::sqrt(a[2]), std::sqrt(a[3]),
               std::sqrt(a[4]), std::sqrt(a[5]), std::sqrt(a[6]), std::sqrt(a[7])};
}

// std::max(a, b) is (a < b) ? b : a, std::min(a, b) is (b < a) ? b : a: the same rule per lane.
template <class R> EE_HOT R lane_max(R a, R b) { return select(a < b, b, a); }
template <class R> EE_HOT R lane_min(R a, R b) { return select(b < a, b, a); }

// ---- three-vectors of lanes -------------------------------------------------------------------
// Component-wise, in the order Eigen evaluates a Vector3d: dot products and squared norms sum
// x, y, z left to right (checked against Eigen bit for bit by the fingerprints, bench/fingerprint.py).
template <class R> struct V3 {
  R x, y, z;
  V3& operator+=(const V3& o) { x += o.x; y += o.y; z += o.z; return *this; }
  V3& operator-=(const V3& o) { x -= o.x; y -= o.y; z -= o.z; return *this; }
};
template <class R> EE_HOT V3<R> operator+(const V3<R>& a, const V3<R>& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
template <class R> EE_HOT V3<R> operator-(const V3<R>& a, const V3<R>& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
template <class R> EE_HOT V3<R> operator-(const V3<R>& a) { return {-a.x, -a.y, -a.z}; }
template <class R, class S> EE_HOT V3<R> operator*(const S& s, const V3<R>& a) { return {s * a.x, s * a.y, s * a.z}; }
template <class R, class S> EE_HOT V3<R> operator*(const V3<R>& a, const S& s) { return {a.x * s, a.y * s, a.z * s}; }
template <class R, class S> EE_HOT V3<R> operator/(const V3<R>& a, const S& s) { return {a.x / s, a.y / s, a.z / s}; }
template <class R> EE_HOT R dot(const V3<R>& a, const V3<R>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <class R> EE_HOT R squared_norm(const V3<R>& a) { return a.x * a.x + a.y * a.y + a.z * a.z; }
template <class R> EE_HOT V3<R> cross(const V3<R>& a, const V3<R>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class R> EE_HOT V3<R> zero3() { const R z = splat(0.0, R()); return {z, z, z}; }
template <class R, class M> EE_HOT V3<R> select(const M& m, const V3<R>& a, const V3<R>& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}

// Between Eigen's Vec3 (the rest of the engine) and scalar lanes.
EE_HOT V3<double> v3(const Vec3& a) { return {a[0], a[1], a[2]}; }
template <class R> EE_HOT const V3<R>& v3(const V3<R>& a) { return a; }
EE_HOT Vec3 eigen(const V3<double>& a) { return Vec3(a.x, a.y, a.z); }

}  // namespace ee
