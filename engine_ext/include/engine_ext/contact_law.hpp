// The thesis contact law as small pure functions, one per slot (normal, damping,
// tangential, rolling), in the manner of LAMMPS's GRANULAR sub-models. Every function
// takes explicit inputs and returns explicit outputs; the history is a typed struct
// carried between steps by carry_into_frame().
#pragma once
#include <algorithm>
#include <cmath>

#include "types.hpp"

namespace ee {

// ---- parameter mixing (thesis Eq. 3.7-3.11, 3.18) ---------------------------------

// Stiffness of one body: k = E * L with L the particle diameter (Eq. 3.8, 3.9).
inline double body_stiffness(double young_Pa, double diameter_m) { return young_Pa * diameter_m; }

// Series springs (Eq. 3.7).
inline double series_stiffness(double k1, double k2) { return k1 * k2 / (k1 + k2); }

// Effective mass (Eq. 3.11); a wall is passed as m2 = +inf.
inline double effective_mass(double m1, double m2) {
  return std::isinf(m2) ? m1 : m1 * m2 / (m1 + m2);
}

// Rolling radius from the two lever arms (Eq. 3.18): 1/R_r = 1/|r_1| + 1/|r_2|.
EE_HOT double rolling_radius(double lever1_m, double lever2_m) {
  return lever1_m * lever2_m / (lever1_m + lever2_m);
}
// Against a wall (|r_2| -> inf): R_r = |r_1|.
EE_HOT double rolling_radius(double lever_m) { return lever_m; }

// Dashpot coefficient c_n = 2 eta sqrt(m* k_n) (Eq. 3.10).
inline double dashpot_coefficient(double eta, double m_eff, double kn) {
  return 2.0 * eta * std::sqrt(m_eff * kn);
}

// ---- normal slot (Eq. 3.6, 3.10) -----------------------------------------------------

// F_n = max(0, k_n s_n + c_n ds_n/dt); never attractive, so the contact force ends when
// F_n returns to zero, possibly before the overlap does.
EE_HOT double normal_force(double kn, double cn, double overlap_m, double overlap_rate_m_per_s) {
  return std::max(0.0, kn * overlap_m + cn * overlap_rate_m_per_s);
}

// Overlap rate at the force evaluation time t_n, extrapolated to second order from the
// rates over the last two steps (t_n-1/2 and t_n-3/2). The plain leapfrog uses the lagged
// half-step rate, a first-order error of about eta*pi/(2N) in the damping force.
EE_HOT double overlap_rate_at_step(double rate_half_step, double rate_prev_half_step) {
  return 1.5 * rate_half_step - 0.5 * rate_prev_half_step;
}

// Weight of the dashpot force on the first step of a contact. The dashpot force jumps to
// c_n v when the contact begins, at t_c = t_n - s_n/v within the step; the leapfrog applies
// the force of step n over (t_n - dt/2, t_n + dt/2), so the first impulse is scaled to the
// true contact time t_n + dt/2 - t_c. Without it the restitution carries a first-order error
// that depends on when in a step the contact begins.
EE_HOT double contact_start_weight(double overlap_m, double overlap_rate_m_per_s, double dt_s) {
  if (overlap_rate_m_per_s <= 0.0) return 1.0;
  return std::min(1.5, 0.5 + overlap_m / (overlap_rate_m_per_s * dt_s));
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
struct FrameRotation {
  Vec3 axis;     // n_old x n_new (|axis| = sin theta)
  double c;      // cos theta
  double k;      // 1 / (1 + cos theta)
  Vec3 n;        // n_new
  double t, s;   // Cayley: t = phi/2, s = 2 / (1 + t^2)

  EE_HOT Vec3 apply(const Vec3& v) const {
    Vec3 r = c * v + axis.cross(v) + (k * axis.dot(v)) * axis;
    const Vec3 nxr = n.cross(r);
    r += s * (t * nxr + (t * t) * n.cross(nxr));
    // Both rotations are exact in exact arithmetic; one Newton step on the norm removes the
    // round-off so it cannot accumulate over millions of steps (no sqrt needed).
    const double v2 = v.squaredNorm();
    return v2 > 0.0 ? Vec3(r * (1.5 - 0.5 * r.squaredNorm() / v2)) : r;
  }
};

EE_HOT FrameRotation frame_rotation(const Vec3& n_old, const Vec3& n_new, double twist_angle) {
  FrameRotation R;
  R.axis = n_old.cross(n_new);
  R.c = n_old.dot(n_new);
  R.k = 1.0 / (1.0 + std::max(R.c, -0.999999));  // contacts never turn by ~180 deg in one step
  R.n = n_new;
  R.t = 0.5 * twist_angle;
  R.s = 2.0 / (1.0 + R.t * R.t);
  return R;
}

inline Vec3 carry_into_frame(const Vec3& v, const Vec3& n_old, const Vec3& n_new, double twist_angle) {
  return frame_rotation(n_old, n_new, twist_angle).apply(v);
}

// ---- tangential slot (Eq. 3.13-3.16) -------------------------------------------------

struct TangentialResult {
  Vec3 force;               // capped F_t on body 1, N; also the new stored value
  bool sliding;
  double dissipated_J;      // friction work this step (trapezoidal, see below)
};

// carried: previous F_t carried into the current frame. slip_increment: displacement of
// body 1's contact point relative to body 2's, in the tangent plane, this step.
// Sliding starts when |F_t,e| exceeds mu_s F_n and stops when it falls below mu_d F_n.
// Dissipation 0.5 (F_old + F_new).(F_trial - F_new)/k_t is the trapezoidal work of the
// applied forces over the step minus the change in stored energy, which is the same
// rule the leapfrog uses for kinetic energy, so the energy balance closes.
EE_HOT TangentialResult tangential_force(const Vec3& carried, const Vec3& slip_increment, double kt,
                                         double mu_static, double mu_dynamic, double fn, bool was_sliding) {
  const Vec3 trial = carried - kt * slip_increment;
  const double trial2 = trial.squaredNorm();
  const double limit_s = mu_static * fn, limit_d = mu_dynamic * fn;
  const bool sliding = was_sliding ? trial2 >= limit_d * limit_d : trial2 > limit_s * limit_s;
  if (!sliding) return {trial, false, 0.0};
  const double mag = std::sqrt(trial2);
  const Vec3 capped = mag > 0.0 ? Vec3(trial * (limit_d / mag)) : Vec3(Vec3::Zero());
  return {capped, true, 0.5 * (carried + capped).dot(trial - capped) / kt};
}

// ---- rolling slot (Eq. 3.17-3.21) ----------------------------------------------------

struct RollingResult {
  Vec3 moment;              // capped M_r on body 1, N m; also the new stored value
  bool at_limit;
  double dissipated_J;
};

// rel_rotation = (omega_1 - omega_2) dt, possibly without its twisting part.
// k_r = R_r^2 k_t; limit = mu_r R_r F_n.
EE_HOT RollingResult rolling_moment(const Vec3& carried, const Vec3& rel_rotation, double kr, double limit_Nm) {
  const Vec3 trial = carried - kr * rel_rotation;
  const double trial2 = trial.squaredNorm();
  if (trial2 <= limit_Nm * limit_Nm) return {trial, false, 0.0};
  const double mag = std::sqrt(trial2);
  const Vec3 capped = trial * (limit_Nm / mag);
  return {capped, true, 0.5 * (carried + capped).dot(trial - capped) / kr};
}

}  // namespace ee
