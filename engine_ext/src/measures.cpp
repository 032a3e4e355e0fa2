#include "engine_ext/measures.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine_ext/mixing.hpp"
#include "engine_ext/simulation.hpp"

namespace ee {

namespace {
std::vector<WallPlacement> placements(const Simulation& sim) {
  std::vector<WallPlacement> at;
  for (const auto& w : sim.walls) at.push_back(wall_placement(w, sim.cell));
  return at;
}
}  // namespace

ContactStats contact_stats(const Simulation& sim) {
  const auto& P = sim.P;
  const auto& pairs = sim.pairs;
  const Mat3& H = sim.cell.H();
  ContactStats st;
  st.n_particles = static_cast<long>(P.size());
  st.contacts_per_particle.assign(P.size(), 0);
  long sliding = 0, rolling = 0;
  double overlap_sum = 0.0, fn_sum = 0.0;
  for (size_t p = 0; p < pairs.size(); ++p) {
    const ContactHistory& h = pairs.history[p];
    if (!h.active || h.normal_force_prev_N <= 0.0) continue;
    const int i = pairs.i[p], j = pairs.j[p];
    const Vec3 l = P.x[j] + H * pairs.image[p].cast<double>() - P.x[i];
    const double dist = l.norm();
    const Vec3 n = l / dist;
    ++st.n_contacts;
    ++st.contacts_per_particle[i];
    ++st.contacts_per_particle[j];
    sliding += h.sliding;
    rolling += h.at_rolling_limit;
    st.fabric += n * n.transpose();
    const double ratio = (P.radius_m[i] + P.radius_m[j] - dist) / (P.radius_m[i] + P.radius_m[j]);
    overlap_sum += ratio;
    st.max_overlap_ratio = std::max(st.max_overlap_ratio, ratio);
    fn_sum += h.normal_force_prev_N;
  }
  for (int c : st.contacts_per_particle) { st.n0 += (c == 0); st.n1 += (c == 1); }
  if (st.n_contacts > 0) {
    st.fabric /= static_cast<double>(st.n_contacts);
    st.sliding_fraction = static_cast<double>(sliding) / st.n_contacts;
    st.rolling_limit_fraction = static_cast<double>(rolling) / st.n_contacts;
    st.mean_overlap_ratio = overlap_sum / st.n_contacts;
    st.mean_normal_force_N = fn_sum / st.n_contacts;
  }
  st.Z = st.n_particles > 0 ? 2.0 * st.n_contacts / st.n_particles : 0.0;
  const long stable = st.n_particles - st.n0 - st.n1;
  st.Zm = stable > 0 ? static_cast<double>(2 * st.n_contacts - st.n1) / stable : 0.0;
  return st;
}

double unbalanced_force_ratio(const Simulation& sim) {
  const auto& P = sim.P;
  double net = 0.0;
  const Vec3& g = sim.options.gravity_m_per_s2;
  if (g.isZero(0.0)) {
    for (size_t p = 0; p < P.size(); ++p) net += P.force[p].norm();
  } else {  // at rest under gravity the contacts carry the weight
    for (size_t p = 0; p < P.size(); ++p) net += (P.force[p] + P.mass_kg[p] * g).norm();
  }
  double contact = 0.0;
  long nc = 0;
  for (size_t p = 0; p < sim.pairs.size(); ++p)
    if (sim.pairs.history[p].active && sim.pairs.history[p].normal_force_prev_N > 0) {
      contact += sim.pairs.force_on_i[p].norm();
      ++nc;
    }
  if (nc == 0 || contact <= 0.0) return 1.0;  // no load-bearing network: fully unbalanced
  return (net / static_cast<double>(P.size())) / (contact / static_cast<double>(nc));
}

Vec3 affine_stiffness(const Simulation& sim) {
  const auto& P = sim.P;
  const Mat3& H = sim.cell.H();
  Vec3 K = Vec3::Zero();
  for (size_t p = 0; p < sim.pairs.size(); ++p) {
    const ContactHistory& h = sim.pairs.history[p];
    if (!h.active || h.normal_force_prev_N <= 0) continue;
    const Vec3 l = P.x[sim.pairs.j[p]] + H * sim.pairs.image[p].cast<double>() - P.x[sim.pairs.i[p]];
    const Vec3 l2 = l.cwiseProduct(l);
    K += sim.pairs.kn[p] * l2.cwiseProduct(l2) / l.squaredNorm();
  }
  return K / sim.volume_m3();
}

EnergyState energy_state(const Simulation& sim) {
  const auto& P = sim.P;
  EnergyState e;
  for (size_t p = 0; p < P.size(); ++p)
    e.kinetic_J += 0.5 * P.mass_kg[p] * P.v[p].squaredNorm() + 0.5 * P.inertia_kg_m2[p] * P.w[p].squaredNorm();
  const Mat3& H = sim.cell.H();
  const double rk = sim.material.stiffness_ratio;
  for (size_t p = 0; p < sim.pairs.size(); ++p) {
    // Every overlapping pair stores 0.5 kn s^2, also before its first force evaluation
    // (a specimen loaded with overlaps starts with that energy).
    const ContactHistory& h = sim.pairs.history[p];
    const int i = sim.pairs.i[p], j = sim.pairs.j[p];
    const double dist = (P.x[j] + H * sim.pairs.image[p].cast<double>() - P.x[i]).norm();
    const double s = P.radius_m[i] + P.radius_m[j] - dist;
    if (s <= 0) continue;
    const double kn = sim.pairs.kn[p], kt = rk * kn;
    e.elastic_normal_J += 0.5 * kn * s * s;
    e.elastic_tangential_J += 0.5 * h.tangential_force.squaredNorm() / kt;
    if (sim.options.rolling) {
      const double Rr = rolling_radius(P.radius_m[i] - 0.5 * s, P.radius_m[j] - 0.5 * s);
      e.elastic_rolling_J += 0.5 * h.rolling_moment.squaredNorm() / (Rr * Rr * kt);
    }
  }
  const auto& wc = sim.wall_contacts;
  const std::vector<WallPlacement> at = placements(sim);
  for (size_t q = 0; q < wc.size(); ++q) {
    const ContactHistory& h = wc.history[q];
    if (!h.active) continue;
    const int p = wc.particle[q];
    const Wall& w = sim.walls[wc.wall[q]].wall;
    const double r = P.radius_m[p];
    const double s = wall_overlap_m(w, at[wc.wall[q]], P.x[p], r);
    if (s <= 0) continue;
    const ContactConstants c = mix_wall(sim.material, sim.damping_ratio, r, P.mass_kg[p], w.young_Pa, w.mu,
                                        w.mu_rolling, w.no_slip, w.no_roll);
    const double Rr = rolling_radius(r - 0.5 * s);
    e.elastic_normal_J += 0.5 * c.kn * s * s;
    e.elastic_tangential_J += 0.5 * h.tangential_force.squaredNorm() / c.kt;
    if (sim.options.rolling) e.elastic_rolling_J += 0.5 * h.rolling_moment.squaredNorm() / (Rr * Rr * c.kt);
  }
  e.elastic_J = e.elastic_normal_J + e.elastic_tangential_J + e.elastic_rolling_J;
  return e;
}

namespace {

bool in_region(const Simulation& sim, const Region& reg, const Vec3& x) {
  Vec3 u = reg.fractional ? Vec3(sim.cell.H_inv() * x) : x;
  if (reg.fractional)
    for (int a = 0; a < 3; ++a)
      if (sim.cell.periodic()[a]) u[a] -= std::floor(u[a]);  // positions drift out of [0, 1) between rebuilds
  for (int a = 0; a < 3; ++a)
    if (u[a] < reg.lo[a] || u[a] >= reg.hi[a]) return false;
  return true;
}

}  // namespace

RegionStress region_stress(const Simulation& sim, const Region& reg) {
  for (int a = 0; a < 3; ++a)
    require(reg.lo[a] < reg.hi[a] && std::isfinite(reg.lo[a]) && std::isfinite(reg.hi[a]), "region.hi",
            reg.hi[a], "(lo, inf) and finite, on each axis");
  const auto& P = sim.P;
  const Mat3& H = sim.cell.H();
  std::vector<char> inside(P.size());
  RegionStress out;
  for (size_t p = 0; p < P.size(); ++p) {
    inside[p] = in_region(sim, reg, P.x[p]);
    out.n_particles += inside[p];
  }
  const Vec3 ext = reg.hi - reg.lo;
  out.volume_m3 = ext.prod() * (reg.fractional ? sim.cell.volume_m3() : 1.0);
  Mat3 sum = Mat3::Zero();
  const auto& pr = sim.pairs;
  for (size_t p = 0; p < pr.size(); ++p) {
    const ContactHistory& h = pr.history[p];
    if (!h.active) continue;
    const int i = pr.i[p], j = pr.j[p];
    if (!inside[i] && !inside[j]) continue;
    const Vec3 l = P.x[j] + H * pr.image[p].cast<double>() - P.x[i];
    const double dist = l.norm();
    const double s = P.radius_m[i] + P.radius_m[j] - dist;
    const Vec3 n = l / dist;
    // Particle i's arm to the contact point is (r_i - s/2) n; particle j's is -(r_j - s/2) n
    // and it feels -f: the two shares add up to f (x) l.
    if (inside[i]) sum -= pr.force_on_i[p] * ((P.radius_m[i] - 0.5 * s) * n).transpose();
    if (inside[j]) sum -= pr.force_on_i[p] * ((P.radius_m[j] - 0.5 * s) * n).transpose();
  }
  const auto& wc = sim.wall_contacts;
  const std::vector<WallPlacement> at = placements(sim);
  for (size_t q = 0; q < wc.size(); ++q) {
    const int p = wc.particle[q];
    if (!wc.history[q].active || !inside[p]) continue;
    const Vec3 arm = wall_contact_arm_m(sim.walls[wc.wall[q]].wall, at[wc.wall[q]], P.x[p], P.radius_m[p]);
    sum -= wc.force_on_particle[q] * arm.transpose();
  }
  out.stress_Pa = sum / out.volume_m3;
  return out;
}

Mat3 boundary_stress(const Simulation& sim) {
  const auto& per = sim.cell.periodic();
  if (per[0] || per[1] || per[2])
    throw InputError("boundary_stress: needs a closed box of walls (no periodic axis); use stress_Pa or region_stress");
  Mat3 sum = Mat3::Zero();
  const auto& wc = sim.wall_contacts;
  const auto& P = sim.P;
  const std::vector<WallPlacement> at = placements(sim);
  for (size_t q = 0; q < wc.size(); ++q) {
    if (!wc.history[q].active) continue;
    const int p = wc.particle[q];
    const Vec3 arm = wall_contact_arm_m(sim.walls[wc.wall[q]].wall, at[wc.wall[q]], P.x[p], P.radius_m[p]);
    sum -= wc.force_on_particle[q] * (P.x[p] + arm).transpose();
  }
  const Mat3 s = sum / sim.volume_m3();
  return 0.5 * (s + s.transpose());
}

std::vector<WallStress> wall_stresses(const Simulation& sim) {
  std::vector<WallStress> out;
  for (const auto& w : sim.walls) {
    const double A = w.area_m2;
    out.push_back({A > 0 ? w.normal_force_N / A : std::nan(""), A, w.force_on_wall_N});
  }
  return out;
}

}  // namespace ee
