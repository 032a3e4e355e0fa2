#include "engine_ext/integrator.hpp"

#include <cmath>

namespace ee {

namespace {
// Cundall's non-viscous local damping: each force component is reduced by a fraction of
// its magnitude, against the velocity component.
inline Vec3 local_damping(const Vec3& f, const Vec3& v, double alpha) {
  Vec3 out = f;
  for (int a = 0; a < 3; ++a) out[a] -= alpha * std::abs(f[a]) * (v[a] > 0 ? 1.0 : (v[a] < 0 ? -1.0 : 0.0));
  return out;
}
}  // namespace

IntegrationSums integrate(Particles& P, const PeriodicCell& cell, const Mat3& F_since_build,
                          const std::vector<Vec3>& x_at_build, const Options& opt, double dt) {
  const long n = static_cast<long>(P.size());
  const Mat3& E = cell.particle_map();  // the affine field acts along periodic axes only
  const bool affine = !E.isIdentity(0.0);
  const bool gravity = !opt.gravity_m_per_s2.isZero(0.0);
  const double alpha = opt.local_damping;
  double max_d2 = 0.0, wg = 0.0, wd = 0.0;
  long bad = n;
#pragma omp parallel for schedule(static) reduction(max : max_d2) reduction(min : bad) reduction(+ : wg, wd)
  for (long p = 0; p < n; ++p) {
    Vec3 f = P.force[p], t = P.torque[p];
    if (alpha > 0.0) {
      // Damping acts on the velocity the step will produce (sign of the mean velocity).
      const Vec3 fd = local_damping(f, P.v[p] + 0.5 * dt * f * P.inv_mass[p], alpha);
      const Vec3 td = local_damping(t, P.w[p] + 0.5 * dt * t * P.inv_inertia[p], alpha);
      if (opt.energy) {
        const Vec3 v_mid = P.v[p] + 0.5 * dt * fd * P.inv_mass[p];
        const Vec3 w_mid = P.w[p] + 0.5 * dt * td * P.inv_inertia[p];
        wd += dt * ((f - fd).dot(v_mid) + (t - td).dot(w_mid));
      }
      f = fd;
      t = td;
    }
    if (gravity) f += P.mass_kg[p] * opt.gravity_m_per_s2;
    const Vec3 v_old = P.v[p];
    P.v[p] += dt * P.inv_mass[p] * f;
    P.w[p] += dt * P.inv_inertia[p] * t;
    if (gravity && opt.energy) wg += P.mass_kg[p] * opt.gravity_m_per_s2.dot(0.5 * (v_old + P.v[p])) * dt;
    P.x[p] = affine ? Vec3(E * P.x[p] + dt * P.v[p]) : Vec3(P.x[p] + dt * P.v[p]);
    const double d2 = (P.x[p] - F_since_build * x_at_build[p]).squaredNorm();
    max_d2 = d2 > max_d2 ? d2 : max_d2;
    if (!std::isfinite(d2 + P.w[p].squaredNorm())) bad = p < bad ? p : bad;
  }
  IntegrationSums out;
  out.max_fluct_disp2_m2 = max_d2;
  out.first_nonfinite = bad < n ? bad : -1;
  out.gravity_work_J = wg;
  out.damping_work_J = wd;
  return out;
}

}  // namespace ee
