// The thesis contact law as small pure functions, one per slot (normal, damping,
// tangential, rolling), in the manner of LAMMPS's GRANULAR sub-models. Every function
// takes explicit inputs and returns explicit outputs; the history is a typed struct
// carried between steps by carry_into_frame(). The slots the kernel calls are templates over
// the lane type R (lanes.hpp): double for one contact, Pack4 for four side by side; branches
// are selects, with std::min/max semantics kept, so every lane gets the double's bits.
#pragma once
#include <algorithm>
#include <cmath>

#include "lanes.hpp"
#include "types.hpp"

namespace ee {

// ---- rolling radius (thesis Eq. 3.18; the mixing formulas are in mixing.hpp) --------------

// Rolling radius from the two lever arms (Eq. 3.18): 1/R_r = 1/|r_1| + 1/|r_2|.
template <class R> EE_HOT R rolling_radius(R lever1_m, R lever2_m) {
  return lever1_m * lever2_m / (lever1_m + lever2_m);
}
// Against a wall (|r_2| -> inf): R_r = |r_1|.
EE_HOT double rolling_radius(double lever_m) { return lever_m; }

// ---- normal slot (Eq. 3.6, 3.10) -----------------------------------------------------

// F_n = max(0, k_n s_n + c_n ds_n/dt); never attractive, so the contact force ends when
// F_n returns to zero, possibly before the overlap does.
template <class R> EE_HOT R normal_force(R kn, R cn, R overlap_m, R overlap_rate_m_per_s) {
  return lane_max(splat(0.0, R()), kn * overlap_m + cn * overlap_rate_m_per_s);
}

// Overlap rate at the force evaluation time t_n, extrapolated to second order from the
// rates over the last two steps (t_n-1/2 and t_n-3/2). The plain leapfrog uses the lagged
// half-step rate, a first-order error of about eta*pi/(2N) in the damping force.
template <class R> EE_HOT R overlap_rate_at_step(R rate_half_step, R rate_prev_half_step) {
  return 1.5 * rate_half_step - 0.5 * rate_prev_half_step;
}

// Weight of the dashpot force on the first step of a contact. The dashpot force jumps to
// c_n v when the contact begins, at t_c = t_n - s_n/v within the step; the leapfrog applies
// the force of step n over (t_n - dt/2, t_n + dt/2), so the first impulse is scaled to the
// true contact time t_n + dt/2 - t_c. Without it the restitution carries a first-order error
// that depends on when in a step the contact begins.
template <class R> EE_HOT R contact_start_weight(R overlap_m, R overlap_rate_m_per_s, double dt_s) {
  return select(overlap_rate_m_per_s <= splat(0.0, R()), splat(1.0, R()),
                lane_min(splat(1.5, R()), 0.5 + overlap_m / (overlap_rate_m_per_s * dt_s)));
}

// ---- history ----------------------------------------------------------------------

// What a contact remembers between steps.
struct ContactHistory {
  Vec3 tangential_force = Vec3::Zero();  // elastic (capped) F_t on body 1, N
  Vec3 rolling_moment = Vec3::Zero();    // elastic (capped) M_r on body 1, N m
  double overlap_rate_prev = 0.0;        // ds_n/dt over the previous step, m/s
  double normal_force_prev_N = 0.0;      // F_n at the previous step (energy bookkeeping)
  bool active = false;                   // touching at the previous step
  bool sliding = false;                  // Coulomb state: mu_d applies while true
  bool at_rolling_limit = false;
};

// Carries history vectors from the old contact frame into the new one.
// The rotation is the minimal rotation taking n_old to n_new, followed by a rotation
// about n_new by twist_angle (the mean spin of the two bodies about the normal times dt,
// as in YADE's ScGeom). The first part is exact (Rodrigues); the twist uses the Cayley
// form with tan(phi/2) ~ phi/2, which is exactly orthogonal. So magnitudes are kept and a
// rigidly rotating loaded pair does no spurious work. One FrameRotation is built per
// contact and step, and applied to both the tangential force and the rolling moment.
template <class R> struct FrameRotation {
  V3<R> axis;    // n_old x n_new (|axis| = sin theta)
  R c;           // cos theta
  R k;           // 1 / (1 + cos theta)
  V3<R> n;       // n_new
  R t, s;        // Cayley: t = phi/2, s = 2 / (1 + t^2)

  EE_HOT V3<R> apply(const V3<R>& v) const {
    V3<R> r = c * v + cross(axis, v) + (k * dot(axis, v)) * axis;
    const V3<R> nxr = cross(n, r);
    r += s * (t * nxr + (t * t) * cross(n, nxr));
    // Both rotations are exact in exact arithmetic; one Newton step on the norm removes the
    // round-off so it cannot accumulate over millions of steps (no sqrt needed).
    const R v2 = squared_norm(v);
    return select(v2 > splat(0.0, R()), r * (1.5 - 0.5 * squared_norm(r) / v2), r);
  }
};

template <class R> EE_HOT FrameRotation<R> frame_rotation(const V3<R>& n_old, const V3<R>& n_new, R twist_angle) {
  FrameRotation<R> F;
  F.axis = cross(n_old, n_new);
  F.c = dot(n_old, n_new);
  F.k = 1.0 / (1.0 + lane_max(F.c, splat(-0.999999, R())));  // contacts never turn by ~180 deg in one step
  F.n = n_new;
  F.t = 0.5 * twist_angle;
  F.s = 2.0 / (1.0 + F.t * F.t);
  return F;
}

inline Vec3 carry_into_frame(const Vec3& v, const Vec3& n_old, const Vec3& n_new, double twist_angle) {
  return eigen(frame_rotation(v3(n_old), v3(n_new), twist_angle).apply(v3(v)));
}

// ---- tangential slot (Eq. 3.13-3.16) -------------------------------------------------

// ---- the capped spring (sliding, Eq. 3.15-3.16; rolling, Eq. 3.21) -------------------

// An incremental linear spring whose trial value is capped to the magnitude `cap` in the lanes
// `over` (the slot decides where: sliding with its static/dynamic hysteresis, rolling at its
// limit). Dissipation 0.5 (V_old + V_new).(V_trial - V_new)/k is the trapezoidal work of the
// applied loads over the step minus the change in stored energy, the rule the leapfrog uses
// for kinetic energy, so the energy balance closes.
template <class R> struct CappedSpring {
  V3<R> value;              // the spring's new value (force or moment), also the stored one
  R dissipated_J;
};
template <class R>
EE_HOT CappedSpring<R> capped_spring(const V3<R>& carried, const V3<R>& trial, R trial2, R k, R cap, MaskOf<R> over) {
  CappedSpring<R> out{trial, splat(0.0, R())};
  if (any(over)) {  // the cap only where some lane is over
    const R mag = lane_sqrt(trial2);
    const V3<R> capped = select(mag > splat(0.0, R()), trial * (cap / mag), zero3<R>());
    out.value = select(over, capped, trial);
    out.dissipated_J = select(over, 0.5 * dot(carried + capped, trial - capped) / k, out.dissipated_J);
  }
  return out;
}

template <class R> struct TangentialResult {
  V3<R> force;              // capped F_t on body 1, N; also the new stored value
  MaskOf<R> sliding;
  R dissipated_J;           // friction work this step (trapezoidal, see below)
};

// carried: previous F_t carried into the current frame. slip_increment: displacement of
// body 1's contact point relative to body 2's, in the tangent plane, this step.
// Sliding starts when |F_t,e| exceeds mu_s F_n and stops when it falls below mu_d F_n; the
// sliding force is capped at mu_d F_n (capped_spring).
template <class R>
EE_HOT TangentialResult<R> tangential_force(const V3<R>& carried, const V3<R>& slip_increment, R kt, double mu_static,
                                            double mu_dynamic, R fn, MaskOf<R> was_sliding) {
  const V3<R> trial = carried - kt * slip_increment;
  const R trial2 = squared_norm(trial);
  const R limit_s = mu_static * fn, limit_d = mu_dynamic * fn;
  const MaskOf<R> sliding = select(was_sliding, trial2 >= limit_d * limit_d, trial2 > limit_s * limit_s);
  const CappedSpring<R> c = capped_spring(carried, trial, trial2, kt, limit_d, sliding);
  return TangentialResult<R>{c.value, sliding, c.dissipated_J};
}

// The same for one contact in Eigen's vectors (the Python bindings and the unit tests).
struct TangentialOutcome {
  Vec3 force;
  bool sliding;
  double dissipated_J;
};
inline TangentialOutcome tangential_force(const Vec3& carried, const Vec3& slip_increment, double kt, double mu_static,
                                          double mu_dynamic, double fn, bool was_sliding) {
  const auto r = tangential_force(v3(carried), v3(slip_increment), kt, mu_static, mu_dynamic, fn, was_sliding);
  return {eigen(r.force), r.sliding, r.dissipated_J};
}

// ---- rolling slot (Eq. 3.17-3.21) ----------------------------------------------------

template <class R> struct RollingResult {
  V3<R> moment;             // capped M_r on body 1, N m; also the new stored value
  MaskOf<R> at_limit;
  R dissipated_J;
};

// rel_rotation = (omega_1 - omega_2) dt, possibly without its twisting part.
// k_r = R_r^2 k_t; limit = mu_r R_r F_n.
template <class R>
EE_HOT RollingResult<R> rolling_moment(const V3<R>& carried, const V3<R>& rel_rotation, R kr, R limit_Nm) {
  const V3<R> trial = carried - kr * rel_rotation;
  const R trial2 = squared_norm(trial);
  const MaskOf<R> at_limit = lane_not(trial2 <= limit_Nm * limit_Nm);
  const CappedSpring<R> c = capped_spring(carried, trial, trial2, kr, limit_Nm, at_limit);
  return RollingResult<R>{c.value, at_limit, c.dissipated_J};
}

struct RollingOutcome {
  Vec3 moment;
  bool at_limit;
  double dissipated_J;
};
inline RollingOutcome rolling_moment(const Vec3& carried, const Vec3& rel_rotation, double kr, double limit_Nm) {
  const auto r = rolling_moment(v3(carried), v3(rel_rotation), kr, limit_Nm);
  return {eigen(r.moment), r.at_limit, r.dissipated_J};
}

}  // namespace ee
