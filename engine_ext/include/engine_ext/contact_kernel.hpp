// The contact kernel (the Law2 step, in YADE's terms): one function evaluates a contact from
// its geometry, its mixed constants and its history, for particle pairs and particle-wall
// contacts alike (as LAMMPS's granular_model::calculate_forces serves pairs and walls).
// The law itself is the slot functions of contact_law.hpp; geometry comes from the pair loop
// or from walls.hpp, constants from mixing.hpp. It is written in lanes (lanes.hpp): one contact
// (R = double) or four side by side (R = Pack4), the same operations either way. Slots are
// compile-time: ROLLING (rolling resistance), TWIST (keep the twisting part of omega_rel),
// ENERGY (bookkeeping); a slot that is off costs nothing.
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

// The same, and the history, for one lane group (R = Pack4: four contacts; lanes.hpp).
template <class R> struct ResultLanes {
  V3<R> force1, torque1, torque2;
  R dissipated_normal_J, dissipated_sliding_J, dissipated_rolling_J, boundary_work_J;
};
template <class R> struct HistoryLanes {
  V3<R> tangential_force, rolling_moment;
  R overlap_rate_prev, normal_force_prev_N;
  MaskOf<R> active, sliding, at_rolling_limit;
};

// Work put into the normal spring-dashpot over a step (trapezoidal, as the leapfrog
// integrates kinetic energy) minus the change of its stored energy 0.5 kn max(s,0)^2.
template <class R> inline R normal_dissipation(R kn, R fn_prev, R fn, R s_prev, R s) {
  const R sp = lane_max(s_prev, splat(0.0, R())), sn = lane_max(s, splat(0.0, R()));
  return 0.5 * (fn_prev + fn) * (s - s_prev) - 0.5 * kn * (sn * sn - sp * sp);
}

// A touching contact, for one lane group of contacts: its geometry, constants and history in
// lanes (R). f_prev: the force on body 1 of the previous step (boundary work). Each quantity is
// what the one-contact form below computes, bit for bit, in every lane.
template <bool ROLLING, bool TWIST, bool ENERGY, class R, class Geometry, class Constants>
inline ResultLanes<R> evaluate_lanes(const Geometry& g, const Constants& c, HistoryLanes<R>& h, const V3<R>& f_prev,
                                     double dt, double inv_dt) {
  using M = MaskOf<R>;
  ResultLanes<R> out;
  const R zero = splat(0.0, R());
  const R s = g.overlap_m(), s_prev = g.overlap_prev_m();
  const R rate = (s - s_prev) * inv_dt;
  R cn = c.cn;
  if (!all(h.active)) cn = select(h.active, cn, cn * contact_start_weight(s, rate, dt));
  const R fn = normal_force(R(c.kn), cn, s, overlap_rate_at_step(rate, select(h.active, h.overlap_rate_prev, rate)));

  // Tangential slot: contact-point displacement of body 1 relative to body 2, in the tangent plane.
  const V3<R> n = v3(g.n());
  const V3<R> w1 = v3(g.spin1()), w2 = v3(g.spin2());
  const R lever1 = g.lever1_m(), lever2 = g.lever2_m();
  V3<R> du = dt * cross(lever1 * w1 + lever2 * w2, n) - v3(g.dl_m());
  du -= dot(du, n) * n;
  const R twist = 0.5 * dt * dot(w1 + w2, n);  // mean spin about the normal
  const FrameRotation<R> rot = frame_rotation(v3(g.n_old()), n, twist);
  V3<R> ft_carried = zero3<R>();
  if (any(h.active)) {
    V3<R> f = rot.apply(h.tangential_force);
    f -= dot(f, n) * n;  // remove round-off out of the plane
    ft_carried = select(h.active, f, ft_carried);
  }
  const R kt = c.kt;
  TangentialResult<R> tr;
  if (c.no_slip) tr = TangentialResult<R>{ft_carried - kt * du, splat_mask(false, R()), zero};
  else tr = tangential_force(ft_carried, du, kt, c.mu_static, c.mu_dynamic, fn, h.sliding);
  const V3<R> n_x_ft = cross(n, tr.force);
  out.torque1 = lever1 * n_x_ft;
  out.torque2 = lever2 * n_x_ft;
  R rolling_dissipated = zero;
  M at_limit = splat_mask(false, R());
  if constexpr (ROLLING) {
    const R Rr = g.rolling_radius_m();
    const R kr = Rr * Rr * kt;  // Eq. 3.20
    V3<R> w_rel = w1 - w2;  // Eq. 3.19
    if constexpr (!TWIST) w_rel -= dot(w_rel, n) * n;
    V3<R> mr_carried = zero3<R>();
    if (any(h.active)) mr_carried = select(h.active, rot.apply(h.rolling_moment), mr_carried);
    R limit = c.mu_rolling * Rr * fn;
    if (c.no_roll) limit = splat(std::numeric_limits<double>::infinity(), R());
    const RollingResult<R> rr = rolling_moment(mr_carried, dt * w_rel, kr, limit);
    out.torque1 += rr.moment;
    out.torque2 -= rr.moment;
    h.rolling_moment = rr.moment;
    at_limit = rr.at_limit;
    rolling_dissipated = rr.dissipated_J;
  }
  out.force1 = tr.force - fn * n;

  if constexpr (ENERGY) {
    const R fn_prev = select(h.active, h.normal_force_prev_N, zero);
    out.dissipated_normal_J = normal_dissipation(R(c.kn), fn_prev, fn, s_prev, s);
    out.dissipated_sliding_J = tr.dissipated_J;
    out.dissipated_rolling_J = rolling_dissipated;
    // Work of the imposed motion on the contact: trapezoidal force times imposed displacement.
    out.boundary_work_J = 0.5 * dot(f_prev + out.force1, v3(g.imposed_dl_m()));
  }
  h.tangential_force = tr.force;
  h.sliding = tr.sliding;
  h.at_rolling_limit = at_limit;
  h.normal_force_prev_N = fn;
  h.overlap_rate_prev = rate;
  h.active = splat_mask(true, R());
  return out;
}

// One touching contact, its history in the typed struct (walls, and pairs with energy on).
template <bool ROLLING, bool TWIST, bool ENERGY, class Geometry, class Constants>
inline ContactResult evaluate_contact(const Geometry& g, const Constants& c, ContactHistory& h,
                                      const Vec3& f_prev, double dt, double inv_dt) {
  HistoryLanes<double> hl{v3(h.tangential_force), v3(h.rolling_moment), h.overlap_rate_prev, h.normal_force_prev_N,
                          h.active, h.sliding, h.at_rolling_limit};
  const ResultLanes<double> r = evaluate_lanes<ROLLING, TWIST, ENERGY, double>(g, c, hl, v3(f_prev), dt, inv_dt);
  h.tangential_force = eigen(hl.tangential_force);
  if constexpr (ROLLING) h.rolling_moment = eigen(hl.rolling_moment);
  h.overlap_rate_prev = hl.overlap_rate_prev;
  h.normal_force_prev_N = hl.normal_force_prev_N;
  h.active = hl.active;
  h.sliding = hl.sliding;
  h.at_rolling_limit = hl.at_rolling_limit;
  ContactResult out;
  out.force1 = eigen(r.force1);
  out.torque1 = eigen(r.torque1);
  out.torque2 = eigen(r.torque2);
  if constexpr (ENERGY) {
    out.dissipated_normal_J = r.dissipated_normal_J;
    out.dissipated_sliding_J = r.dissipated_sliding_J;
    out.dissipated_rolling_J = r.dissipated_rolling_J;
    out.boundary_work_J = r.boundary_work_J;
  }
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
    out.dissipated_normal_J = normal_dissipation(c.kn, h.normal_force_prev_N, 0.0, double(g.overlap_prev_m()),
                                                 double(g.overlap_m()));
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
