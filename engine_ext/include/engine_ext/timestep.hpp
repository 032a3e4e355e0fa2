// Critical timestep of thesis Eq. 3.23: dt = pi / (2 N) sqrt(min m*/k_n).
#pragma once
#include <string>
#include <vector>

#include "scene.hpp"

namespace ee {

struct TimestepRecord {
  double dt_s = 0.0;
  double steps_per_cycle_N = 15.0;
  double min_mass_over_stiffness_s2 = 0.0;  // smallest m*/k_n that can occur
  std::string critical_contact;             // "particle-particle" or "particle-wall"
};

// m*/k_n over the pairs that can occur: for one material, m*/k_n of a pair of diameters
// d1 <= d2 is smallest at d2 = d1 or d2 -> inf (it is d1^2-like at both ends and larger in
// between), so the smallest and largest particles, and each wall (given by its E) with the
// smallest particle, cover every case.
TimestepRecord critical_timestep(const std::vector<double>& radii_m, const Material& mat,
                                 const std::vector<double>& wall_young_Pa, double steps_per_cycle_N);

// Stability of the explicit dashpot. For a contact oscillator with a = omega dt and damping
// ratio eta, the leapfrog with the extrapolated overlap rate has the characteristic polynomial
//   z^3 + (a^2 + 3 eta a - 2) z^2 + (1 - 4 eta a) z + eta a = 0;
// it is stable when every root has |z| <= 1. Returns the largest |z|.
double damped_step_spectral_radius(double a, double eta);

// Smallest N of Eq. 3.23 (a = pi/(2N) for the critical pair) that is stable at this eta.
// 1.11 at eta = 0; above the thesis's N > 4 once eta > ~1.2 (restitution below ~0.1).
double min_stable_steps_per_cycle(double eta);

}  // namespace ee
