// A sphere on a wall through the one contact kernel: restitution (Eq. 3.12), Coulomb sliding
// and no-slip, the rolling limit and no-roll, and the energy balance with a moving wall.
#include <gtest/gtest.h>

#include <cmath>

#include "engine_ext/measures.hpp"
#include "engine_ext/mixing.hpp"
#include "engine_ext/simulation.hpp"

using namespace ee;

namespace {

constexpr double kR = 1e-3, kL = 0.02, kG = 9.81;

Material material(double eps, double mu = 0.5, double mu_r = 0.3) {
  Material m;
  m.young_Pa = 1e8; m.density_kg_m3 = 2650; m.restitution = eps; m.mu_static = m.mu_dynamic = mu; m.mu_rolling = mu_r;
  return m;
}

Wall floor_wall(double mu = 0.0, double mu_r = 0.0, bool no_slip = false, bool no_roll = false) {
  Wall w;
  w.shape = WallShape::plane; w.point_m = Vec3::Zero(); w.normal = Vec3::UnitZ();
  w.young_Pa = 1e8; w.mu = mu; w.mu_rolling = mu_r; w.no_slip = no_slip; w.no_roll = no_roll;
  return w;
}

Simulation one_sphere(const Material& m, const Wall& w, double z, double N, const Options& opt = Options()) {
  return Simulation({Vec3(0.5 * kL, 0.5 * kL, z)}, {kR}, Mat3::Identity() * kL, {true, true, false}, m, opt, {w}, N, -1);
}

// Rebound speed / approach speed of a head-on impact; the contact starts at step 3 + phase.
double wall_restitution(double eps, double N, double phase) {
  const Material m = material(eps);
  const double v0 = 0.1;
  const double dt = one_sphere(m, floor_wall(), 2 * kR, N).dt_s;
  Simulation s = one_sphere(m, floor_wall(), kR + (3 + phase) * dt * v0, N);
  s.P.v[0] = Vec3(0, 0, -v0);
  bool touched = false;
  for (int k = 0; k < 200000; ++k) {
    s.step();
    const bool touching = std::abs(s.walls[0].normal_force_N) > 0;
    touched |= touching;
    if (touched && !touching) return s.P.v[0].z() / v0;
  }
  return -1;
}

// Lets a sphere come to rest on the wall under gravity (the dashpot damps the bounce).
void settle(Simulation& s, int steps = 20000) {
  Options o = s.options;
  o.gravity_m_per_s2 = Vec3(0, 0, -kG);
  s.options = o;
  for (int k = 0; k < steps; ++k) s.step();
}

const ContactHistory& wall_history(const Simulation& s) {
  for (size_t q = 0; q < s.wall_contacts.size(); ++q)
    if (s.wall_contacts.history[q].active) return s.wall_contacts.history[q];
  static ContactHistory none;
  return none;
}

}  // namespace

TEST(Walls, CachedPairConstantsEqualMixPair) {
  const Material m = material(0.3);
  const ContactConstants a = mix_pair(m, 0.4, 1e-3, 2e-5, 2e-3, 9e-5);
  const PairConstants b = cached_pair(a.kn, a.cn, m);
  EXPECT_EQ(a.kn, b.kn); EXPECT_EQ(a.cn, b.cn); EXPECT_EQ(a.kt, b.kt);
  EXPECT_EQ(a.mu_static, b.mu_static); EXPECT_EQ(a.mu_dynamic, b.mu_dynamic); EXPECT_EQ(a.mu_rolling, b.mu_rolling);
}

TEST(Walls, RestitutionMatchesEq312AtN15AndN100) {
  // Phase-averaged over the contact start within a step. Tolerances: the second-order scheme's
  // error at N = 15 (1.1 % at eps = 0.05, far less above) and at N = 100 (~N^-2 smaller).
  for (double eps : {0.05, 0.3, 0.7, 0.9}) {
    for (double N : {15.0, 100.0}) {
      double sum = 0;
      const double phases[] = {0.1, 0.3, 0.5, 0.7, 0.9};
      for (double ph : phases) sum += wall_restitution(eps, N, ph);
      const double err = std::abs(sum / 5 - eps) / eps;
      EXPECT_LT(err, N == 15.0 ? 0.015 : 0.0005) << "eps " << eps << " N " << N;
    }
  }
}

TEST(Walls, SlidingAtMuThenRollingAtFiveSevenths) {
  // A sphere launched along a rough floor without spin slides with |F_t| = mu F_n until it
  // rolls; then v = 5/7 v0 (no rolling resistance): the classic result for a uniform sphere.
  const double mu = 0.5, v0 = 0.05;
  Simulation s = one_sphere(material(0.3, 0.5, 0.0), floor_wall(mu, 0.0), kR, 15);
  settle(s);
  s.P.v[0] = Vec3(v0, 0, 0);
  s.P.w[0].setZero();
  int sliding_steps = 0;
  for (int k = 0; k < 20000; ++k) {
    s.step();
    const ContactHistory& h = wall_history(s);
    if (h.sliding) {
      ++sliding_steps;
      EXPECT_NEAR(h.tangential_force.norm() / (mu * h.normal_force_prev_N), 1.0, 1e-12);
    }
  }
  const double t_slide = 2 * v0 / (7 * mu * kG);  // analytic sliding time
  EXPECT_NEAR(sliding_steps * s.dt_s / t_slide, 1.0, 0.02);
  EXPECT_NEAR(s.P.v[0].x() / v0, 5.0 / 7.0, 0.005);
  EXPECT_NEAR(s.P.w[0].y() * kR / s.P.v[0].x(), 1.0, 0.01);  // rolling: omega_y r = v_x
}

TEST(Walls, NoSlipNeverSlides) {
  // The same launch on a no-slip floor: the tangential force exceeds mu F_n yet no sliding, and
  // the sphere rolls at once (its contact point stays within the elastic spring's reach).
  const double v0 = 0.05;
  Simulation s = one_sphere(material(0.3, 0.5, 0.0), floor_wall(0.5, 0.0, true, false), kR, 15);
  settle(s);
  s.P.v[0] = Vec3(v0, 0, 0);
  s.P.w[0].setZero();
  double max_ratio = 0, max_slip = 0;
  for (int k = 0; k < 5000; ++k) {
    s.step();
    const ContactHistory& h = wall_history(s);
    EXPECT_FALSE(h.sliding);
    max_ratio = std::max(max_ratio, h.tangential_force.norm() / h.normal_force_prev_N);
    const ContactConstants c = mix_wall(s.material, s.damping_ratio, kR, s.P.mass_kg[0], 1e8, 0.5, 0, true, false);
    max_slip = std::max(max_slip, h.tangential_force.norm() / c.kt);
  }
  EXPECT_GT(max_ratio, 0.5);              // beyond Coulomb: it would have slid on a mu = 0.5 floor
  EXPECT_LT(max_slip, 0.05 * kR);         // elastic only
  EXPECT_NEAR(s.energy.dissipated_sliding_J, 0.0, 0.0);
}

TEST(Walls, RollingLimitThenNoRoll) {
  // A sphere spinning about a horizontal axis on a frictionless floor: the rolling moment caps at
  // mu_r R_r F_n (R_r = |r| for a wall) and stops the spin in omega0 I / M_lim.
  const double mu_r = 0.3, w0 = 100.0;
  for (bool no_roll : {false, true}) {
    Simulation s = one_sphere(material(0.3, 0.0, 0.0), floor_wall(0.0, mu_r, false, no_roll), kR, 15);
    settle(s);
    s.P.w[0] = Vec3(0, w0, 0);
    const double I = s.P.inertia_kg_m2[0];
    const double M_lim = mu_r * kR * s.P.mass_kg[0] * kG;  // R_r ~ r (overlap ~1e-3 r)
    int limit_steps = 0;
    double max_M = 0;
    for (int k = 0; k < 30000; ++k) {
      s.step();
      const ContactHistory& h = wall_history(s);
      const double s_n = kR - s.P.x[0].z();
      const double Rr = kR - 0.5 * s_n;
      if (h.at_rolling_limit) {
        ++limit_steps;
        EXPECT_NEAR(h.rolling_moment.norm() / (mu_r * Rr * h.normal_force_prev_N), 1.0, 1e-12);
      }
      max_M = std::max(max_M, h.rolling_moment.norm());
    }
    if (!no_roll) {
      EXPECT_NEAR(limit_steps * s.dt_s / (w0 * I / M_lim), 1.0, 0.02);
      EXPECT_LT(std::abs(s.P.w[0].y()), 0.01 * w0);
    } else {
      EXPECT_EQ(limit_steps, 0);
      EXPECT_GT(max_M, 10 * M_lim);  // the spring holds far beyond the limit
      EXPECT_NEAR(s.energy.dissipated_rolling_J, 0.0, 0.0);
    }
  }
}

TEST(Walls, EnergyBalanceWithMovingWall) {
  // 27 spheres between a floor and a rough top wall that presses down, then lifts off (contacts
  // open with stored tangential and rolling energy). Kinetic + elastic + dissipated - boundary
  // work closes to 0.5 % of the boundary work, as for pairs (tests/test_engine.py).
  Material m = material(0.3, 0.5, 0.3);
  Options o;
  o.energy = true;
  std::vector<Vec3> x;
  std::vector<double> r;
  const double a = 2.4 * kR;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) {
        x.push_back(Vec3((i + 0.5 + 0.1 * ((j + k) % 2)) * a, (j + 0.5) * a, (k + 0.5) * a + 0.05 * kR * i));
        r.push_back(kR * (0.9 + 0.05 * ((i + j + k) % 3)));
      }
  Wall bottom = floor_wall(0.5, 0.2), top = floor_wall(0.5, 0.2);
  top.point_m = Vec3(0, 0, 3 * a + 0.2 * kR);
  top.normal = -Vec3::UnitZ();
  Simulation s(x, r, Mat3::Identity() * 3 * a, {true, true, false}, m, o, {bottom, top}, 15, -1);
  s.set_wall_control(1, WallVelocity{Vec3(0.002, 0.001, -0.05)});
  const auto residual = [&] {
    const EnergyState e = energy_state(s);
    const auto& t = s.energy;
    return e.kinetic_J + e.elastic_J + t.dissipated_normal_J + t.dissipated_sliding_J + t.dissipated_rolling_J -
           t.boundary_work_J - t.gravity_work_J;
  };
  for (int k = 0; k < 12000; ++k) s.step();
  const double W_in = s.energy.boundary_work_J;
  EXPECT_GT(W_in, 0.0);
  EXPECT_LT(std::abs(residual()), 0.005 * W_in);
  s.set_wall_control(1, WallVelocity{Vec3(0, 0, 0.2)});
  for (int k = 0; k < 12000; ++k) s.step();
  EXPECT_LT(s.walls[1].normal_force_N, 1e-12);  // lifted off
  EXPECT_GT(s.energy.dissipated_rolling_J, 0.0);
  EXPECT_LT(std::abs(residual()), 0.005 * std::abs(s.energy.boundary_work_J) + 0.005 * W_in);
}

TEST(Walls, StoredRollingEnergyCountsAsDissipatedWhenAWallContactOpens) {
  // A sphere rocking on a no-roll floor keeps its spin energy in the rolling spring half of the
  // time; the floor then drops away. The spring's energy at that moment must move into the
  // dissipated total (the defect of the earlier separate wall pass), so the balance still closes.
  Options o;
  o.energy = true;
  Simulation s = one_sphere(material(0.3, 0.0, 0.0), floor_wall(0.0, 0.0, false, true), kR, 15, o);
  settle(s);
  s.P.w[0] = Vec3(0, 5.0, 0);
  const auto residual = [&] {
    const EnergyState e = energy_state(s);
    const auto& t = s.energy;
    return e.kinetic_J + e.elastic_J + t.dissipated_normal_J + t.dissipated_sliding_J + t.dissipated_rolling_J -
           t.boundary_work_J - t.gravity_work_J;
  };
  const double E_rot = 0.5 * s.P.inertia_kg_m2[0] * 25.0;
  // The leapfrog's kinetic energy lags the spring's by half a step, so while it rocks the
  // balance oscillates (here by ~6 % of E_rot at omega dt = 0.17); its mean is the reference.
  double stored = 0, sum = 0;
  int n = 0;
  for (int k = 0; k < 1000 && (n < 200 || stored < 0.8 * E_rot); ++k, ++n) {
    s.step();
    stored = energy_state(s).elastic_rolling_J;
    sum += residual();
  }
  ASSERT_GT(stored, 0.8 * E_rot);  // the rolling spring holds most of the spin energy: drop the floor
  s.set_wall_control(0, WallVelocity{Vec3(0, 0, -1.0)});
  for (int k = 0; k < 50; ++k) s.step();
  EXPECT_EQ(s.walls[0].normal_force_N, 0.0);                // the contact is open
  EXPECT_GT(s.energy.dissipated_rolling_J, 0.5 * E_rot);   // its rolling energy was counted ...
  EXPECT_LT(std::abs(residual() - sum / n), 0.1 * E_rot);  // ... so the balance holds (without: off by > 0.5)
}
