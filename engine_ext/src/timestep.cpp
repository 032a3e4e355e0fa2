#include "engine_ext/timestep.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine_ext/mixing.hpp"

namespace ee {

TimestepRecord critical_timestep(const std::vector<double>& radii_m, const Material& mat,
                                 const std::vector<double>& wall_young_Pa, double N) {
  require(std::isfinite(N) && N > 4, "steps_per_cycle_N", N, "(4, inf) (the thesis requires N > 4; it used 15)");
  require(!radii_m.empty(), "radii_m", 0, "at least one particle");
  const auto [rmin_it, rmax_it] = std::minmax_element(radii_m.begin(), radii_m.end());
  const double rmin = *rmin_it, rmax = *rmax_it;
  const auto mass = [&](double r) { return mat.density_kg_m3 * 4.0 / 3.0 * M_PI * r * r * r; };
  const auto pair_ratio = [&](double r1, double r2) {
    const double kn = series_stiffness(body_stiffness(mat.young_Pa, 2 * r1), body_stiffness(mat.young_Pa, 2 * r2));
    return effective_mass(mass(r1), mass(r2)) / kn;
  };
  TimestepRecord rec;
  rec.steps_per_cycle_N = N;
  rec.min_mass_over_stiffness_s2 = std::min(pair_ratio(rmin, rmin), pair_ratio(rmin, rmax));
  rec.critical_contact = "particle-particle";
  for (const double young : wall_young_Pa) {
    const double kn = series_stiffness(body_stiffness(mat.young_Pa, 2 * rmin), body_stiffness(young, 2 * rmin));
    const double ratio = mass(rmin) / kn;
    if (ratio < rec.min_mass_over_stiffness_s2) {
      rec.min_mass_over_stiffness_s2 = ratio;
      rec.critical_contact = "particle-wall";
    }
  }
  rec.dt_s = M_PI / (2.0 * N) * std::sqrt(rec.min_mass_over_stiffness_s2);
  return rec;
}

double damped_step_spectral_radius(double a, double eta) {
  const double b = a * a + 3 * eta * a - 2.0, c = 1.0 - 4 * eta * a, d = eta * a;
  Mat3 companion;
  companion << -b, -c, -d, 1, 0, 0, 0, 1, 0;
  return Eigen::EigenSolver<Mat3>(companion, false).eigenvalues().cwiseAbs().maxCoeff();
}

double min_stable_steps_per_cycle(double eta) {
  // Bisection on a in (0, 2]: the largest stable a, then N = pi / (2 a).
  double lo = 1e-6, hi = 2.0;
  if (damped_step_spectral_radius(hi, eta) <= 1.0 + 1e-12) return M_PI / (2 * hi);
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (damped_step_spectral_radius(mid, eta) <= 1.0 + 1e-12 ? lo : hi) = mid;
  }
  return M_PI / (2 * lo);
}

}  // namespace ee
