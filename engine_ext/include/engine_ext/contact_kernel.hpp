// The contact kernel (the Law2 step, in YADE's terms): one function evaluates a contact from
// its geometry, its mixed constants and its history, for particle pairs and particle-wall
// contacts alike (as LAMMPS's granular_model::calculate_forces serves pairs and walls).
// The law itself is the slot functions of contact_law.hpp; geometry comes from the pair loop
// or from walls.hpp, constants from mixing.hpp. Slots are compile-time: ROLLING (rolling
// resistance), TWIST (keep the twisting part of omega_rel), ENERGY (bookkeeping); a slot
// that is off costs nothing.
#pragma once
#include <limits>

#include "contact_law.hpp"
#include "mixing.hpp"

namespace ee {

// Geometry of one contact over the last step. Body 1 is the particle (of a pair, particle i);
// body 2 is particle j or the wall. The kernel reads it through these accessors only, so a
// loop may hand it another type with the same accessors that computes each quantity where the
// kernel asks for it (the pair loop's PairGeometry does: its values are not kept live across
// the whole kernel, which on a 2-core x86 cost ~12 % in register spills).
struct ContactGeometry {
  Vec3 n_;                  // unit normal from body 1 towards body 2, now
  Vec3 n_old_;              // the same one step ago
  Vec3 dl_;                 // displacement over the step of body 2's surface relative to body 1's centre
  Vec3 imposed_dl_;         // the part of dl imposed by the boundary (affine field, wall motion)
  Vec3 spin1_, spin2_;      // angular velocities (rad/s); a wall's is 0
  double overlap_, overlap_prev_;
  double lever1_;           // centre of body 1 to the contact point
  double lever2_;           // centre of body 2 to the contact point; 0 for a wall (it takes no torque)
  double rolling_radius_;   // R_r = rolling_radius(|r_1|, |r_2|) (Eq. 3.18); |r_1| for a wall

  const Vec3& n() const { return n_; }
  const Vec3& n_old() const { return n_old_; }
  const Vec3& dl_m() const { return dl_; }
  const Vec3& imposed_dl_m() const { return imposed_dl_; }
  const Vec3& spin1() const { return spin1_; }
  const Vec3& spin2() const { return spin2_; }
  double overlap_m() const { return overlap_; }
  double overlap_prev_m() const { return overlap_prev_; }
  double lever1_m() const { return lever1_; }
  double lever2_m() const { return lever2_; }
  double rolling_radius_m() const { return rolling_radius_; }
};

// What one evaluation returns (forces on body 1; the kernel never writes shared memory).
// Not zeroed on construction (it is made once per contact and step): the kernel sets the forces,
// and the energy terms only with ENERGY (add_energy reads them only then).
struct ContactResult {
  Vec3 force1;                   // total contact force on body 1 (body 2 gets -force1), N
  Vec3 torque1;                  // N m
  Vec3 torque2;                  // N m (unused for a wall)
  double dissipated_normal_J, dissipated_sliding_J, dissipated_rolling_J;
  double boundary_work_J;        // work of the imposed motion on the contact
};

// Work put into the normal spring-dashpot over a step (trapezoidal, as the leapfrog
// integrates kinetic energy) minus the change of its stored energy 0.5 kn max(s,0)^2.
inline double normal_dissipation(double kn, double fn_prev, double fn, double s_prev, double s) {
  const double sp = std::max(s_prev, 0.0), sn = std::max(s, 0.0);
  return 0.5 * (fn_prev + fn) * (s - s_prev) - 0.5 * kn * (sn * sn - sp * sp);
}

// A touching contact. f_prev: the force on body 1 of the previous step (boundary work).
template <bool ROLLING, bool TWIST, bool ENERGY, class Geometry, class Constants>
inline ContactResult evaluate_contact(const Geometry& g, const Constants& c, ContactHistory& h,
                                      const Vec3& f_prev, double dt, double inv_dt) {
  ContactResult out;
  const double s = g.overlap_m(), s_prev = g.overlap_prev_m();
  const double rate = (s - s_prev) * inv_dt;
  const double cn = h.active ? c.cn : c.cn * contact_start_weight(s, rate, dt);
  const double fn = normal_force(c.kn, cn, s, overlap_rate_at_step(rate, h.active ? h.overlap_rate_prev : rate));

  // Tangential slot: contact-point displacement of body 1 relative to body 2, in the tangent plane.
  const Vec3& n = g.n();
  const Vec3 w1 = g.spin1(), w2 = g.spin2();
  const double lever1 = g.lever1_m(), lever2 = g.lever2_m();
  Vec3 du = dt * (lever1 * w1 + lever2 * w2).cross(n) - g.dl_m();
  du -= du.dot(n) * n;
  const double twist = 0.5 * dt * (w1 + w2).dot(n);  // mean spin about the normal
  const FrameRotation rot = frame_rotation(g.n_old(), n, twist);
  Vec3 ft_carried = Vec3::Zero();
  if (h.active) {
    ft_carried = rot.apply(h.tangential_force);
    ft_carried -= ft_carried.dot(n) * n;  // remove round-off out of the plane
  }
  const TangentialResult tr = c.no_slip ? TangentialResult{Vec3(ft_carried - c.kt * du), false, 0.0}
                                        : tangential_force(ft_carried, du, c.kt, c.mu_static, c.mu_dynamic, fn,
                                                           h.sliding);
  const Vec3 n_x_ft = n.cross(tr.force);
  out.torque1 = lever1 * n_x_ft;
  out.torque2 = lever2 * n_x_ft;
  double rolling_dissipated = 0.0;
  bool at_limit = false;
  if constexpr (ROLLING) {
    const double Rr = g.rolling_radius_m();
    const double kr = Rr * Rr * c.kt;  // Eq. 3.20
    Vec3 w_rel = w1 - w2;  // Eq. 3.19
    if constexpr (!TWIST) w_rel -= w_rel.dot(n) * n;
    const Vec3 mr_carried = h.active ? rot.apply(h.rolling_moment) : Vec3(Vec3::Zero());
    const double limit = c.no_roll ? std::numeric_limits<double>::infinity() : c.mu_rolling * Rr * fn;
    const RollingResult rr = rolling_moment(mr_carried, dt * w_rel, kr, limit);
    out.torque1 += rr.moment;
    out.torque2 -= rr.moment;
    h.rolling_moment = rr.moment;
    at_limit = rr.at_limit;
    rolling_dissipated = rr.dissipated_J;
  }
  out.force1 = tr.force - fn * n;

  if constexpr (ENERGY) {
    const double fn_prev = h.active ? h.normal_force_prev_N : 0.0;
    out.dissipated_normal_J = normal_dissipation(c.kn, fn_prev, fn, s_prev, s);
    out.dissipated_sliding_J = tr.dissipated_J;
    out.dissipated_rolling_J = rolling_dissipated;
    // Work of the imposed motion on the contact: trapezoidal force times imposed displacement.
    out.boundary_work_J = 0.5 * (f_prev + out.force1).dot(g.imposed_dl_m());
  }
  h.tangential_force = tr.force;
  h.sliding = tr.sliding;
  h.at_rolling_limit = at_limit;
  h.normal_force_prev_N = fn;
  h.overlap_rate_prev = rate;
  h.active = true;
  return out;
}

// A contact that stopped touching this step. Its history is cleared; with ENERGY, the last
// stored elastic energy (tangential and rolling springs) counts as dissipated and the normal
// spring-dashpot's last step is closed. `geometry` is called only with ENERGY, so an opening
// costs nothing otherwise.
template <bool ROLLING, bool ENERGY, class Constants, class Geometry>
inline ContactResult end_contact(const Constants& c, ContactHistory& h, const Vec3& f_prev,
                                 Geometry&& geometry) {
  ContactResult out{Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), 0.0, 0.0, 0.0, 0.0};
  if (!h.active) return out;
  if constexpr (ENERGY) {
    const auto g = geometry();
    out.dissipated_normal_J = normal_dissipation(c.kn, h.normal_force_prev_N, 0.0, g.overlap_prev_m(), g.overlap_m());
    out.dissipated_sliding_J = 0.5 * h.tangential_force.squaredNorm() / c.kt;
    if (ROLLING) {
      const double Rr = g.rolling_radius_m();
      out.dissipated_rolling_J = 0.5 * h.rolling_moment.squaredNorm() / (Rr * Rr * c.kt);
    }
    out.boundary_work_J = 0.5 * f_prev.dot(g.imposed_dl_m());
  }
  h = ContactHistory();
  return out;
}

}  // namespace ee
