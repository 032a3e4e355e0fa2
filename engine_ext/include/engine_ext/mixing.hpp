// Parameter mixing (the Ip2 step, in YADE's terms): the constants of one contact from the
// two bodies it joins (thesis Eq. 3.7-3.11; limits of Eq. 3.15 and 3.21). One function for
// a particle pair, one for a particle and a wall. Geometry and history are not used here:
// the contact kernel takes these constants as given.
#pragma once
#include <cmath>

#include "contact_law.hpp"
#include "neighbor_search.hpp"
#include "scene.hpp"

namespace ee {

// ---- the formulas (thesis Eq. 3.7-3.11) ---------------------------------------------------

// Stiffness of one body: k = E * L with L the particle diameter (Eq. 3.8, 3.9).
inline double body_stiffness(double young_Pa, double diameter_m) { return young_Pa * diameter_m; }

// Series springs (Eq. 3.7).
inline double series_stiffness(double k1, double k2) { return k1 * k2 / (k1 + k2); }

// Effective mass (Eq. 3.11); a wall is passed as m2 = +inf.
inline double effective_mass(double m1, double m2) {
  return std::isinf(m2) ? m1 : m1 * m2 / (m1 + m2);
}

// Dashpot coefficient c_n = 2 eta sqrt(m* k_n) (Eq. 3.10).
inline double dashpot_coefficient(double eta, double m_eff, double kn) {
  return 2.0 * eta * std::sqrt(m_eff * kn);
}

// Constants of one contact, as the kernel uses them.
struct ContactConstants {
  double kn = 0.0;          // normal stiffness, N/m (Eq. 3.7)
  double cn = 0.0;          // dashpot coefficient, N s/m (Eq. 3.10)
  double kt = 0.0;          // tangential stiffness r_k k_n, N/m
  double mu_static = 0.0, mu_dynamic = 0.0;
  double mu_rolling = 0.0;  // M_r,lim = mu_rolling R_r F_n (Eq. 3.21)
  bool no_slip = false;     // the tangential spring is never capped (a rough wall)
  bool no_roll = false;     // the rolling spring is never capped
};

// Particle-particle: k_n,p = E d for each sphere (Eq. 3.8), in series; m* = m_i m_j/(m_i+m_j).
inline ContactConstants mix_pair(const Material& m, double eta, double radius_i_m, double mass_i_kg,
                                 double radius_j_m, double mass_j_kg) {
  ContactConstants c;
  c.kn = series_stiffness(body_stiffness(m.young_Pa, 2 * radius_i_m), body_stiffness(m.young_Pa, 2 * radius_j_m));
  c.cn = dashpot_coefficient(eta, effective_mass(mass_i_kg, mass_j_kg), c.kn);
  c.kt = m.stiffness_ratio * c.kn;
  c.mu_static = m.mu_static;
  c.mu_dynamic = m.mu_dynamic;
  c.mu_rolling = m.mu_rolling;
  return c;
}

// The constants of a pair as the pair loop hands them to the kernel: the same fields, with the
// wall-only flags fixed false at compile time (so the kernel's no-slip/no-roll branches vanish).
// In lanes (R, lanes.hpp): k_n, c_n, k_t per contact, the friction coefficients the material's.
template <class R> struct PairConstants {
  R kn, cn, kt;
  double mu_static, mu_dynamic, mu_rolling;
  static constexpr bool no_slip = false, no_roll = false;
};

// The pair list caches only what varies between pairs of one material (k_n, c_n); this
// rebuilds the rest exactly as mix_pair does (a unit test holds the two equal).
template <class R> EE_HOT PairConstants<R> cached_pair(R kn, R cn, const Material& m) {
  return PairConstants<R>{kn, cn, m.stiffness_ratio * kn, m.mu_static, m.mu_dynamic, m.mu_rolling};
}

// Particle-wall: k_n,b = E_b d with the particle's diameter (Eq. 3.9); m* = m (the wall is
// rigid and fixed by its controller). Friction, rolling friction and the no-slip/no-roll
// flags are the wall's own; the damping ratio is the particle material's.
inline ContactConstants mix_wall(const Material& m, double eta, double radius_m, double mass_kg, double wall_young_Pa,
                                 double wall_mu, double wall_mu_rolling, bool no_slip, bool no_roll) {
  ContactConstants c;
  c.kn = series_stiffness(body_stiffness(m.young_Pa, 2 * radius_m), body_stiffness(wall_young_Pa, 2 * radius_m));
  c.cn = dashpot_coefficient(eta, mass_kg, c.kn);
  c.kt = m.stiffness_ratio * c.kn;
  c.mu_static = wall_mu;
  c.mu_dynamic = wall_mu;
  c.mu_rolling = wall_mu_rolling;
  c.no_slip = no_slip;
  c.no_roll = no_roll;
  return c;
}

// (Re)sets the cached k_n, c_n of every pair from mix_pair (after a rebuild or a change of material).
void mix_pairs(PairList& pairs, const Particles& P, const Material& mat, double eta);

}  // namespace ee
