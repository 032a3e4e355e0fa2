#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "engine_ext/pair_loop.hpp"
#include "engine_ext/neighbor_search.hpp"
#include "engine_ext/restitution.hpp"
#include "engine_ext/simulation.hpp"

using namespace ee;

namespace {
// Head-on collision of two equal spheres in a large periodic cell; returns the measured
// restitution (separation speed / approach speed).
double head_on(double eps, double N, bool across_boundary) {
  Material m;
  m.young_Pa = 1e8; m.density_kg_m3 = 2650; m.restitution = eps; m.mu_rolling = 0.3;
  const double r = 1e-3, L = 0.02, v0 = 0.1;
  std::vector<Vec3> x = {Vec3(0.5 * L - 1.05 * r, 0.5 * L, 0.5 * L), Vec3(0.5 * L + 1.05 * r, 0.5 * L, 0.5 * L)};
  if (across_boundary) { x[0].x() = L - 1.05 * r; x[1].x() = 1.05 * r; }
  Options o;
  Simulation s(x, {r, r}, Mat3::Identity() * L, {true, true, true}, m, o, {}, N, -1);
  s.P.v[0] = Vec3(v0, 0, 0);
  s.P.v[1] = Vec3(-v0, 0, 0);
  for (int k = 0; k < 100000; ++k) {
    s.step();
    const double rel = (s.P.v[1] - s.P.v[0]).x();
    bool touching = false;
    for (size_t p = 0; p < s.pairs.size(); ++p) touching |= s.pairs.history[p].normal_force_prev_N > 0;
    if (rel > 0 && !touching && k > 10) return rel / (2 * v0);
  }
  return -1;
}
}  // namespace

TEST(Simulation, HeadOnRestitutionAtN100) {
  for (double eps : {0.1, 0.3, 0.7, 0.9}) EXPECT_NEAR(head_on(eps, 100, false), eps, 0.015 * eps) << "eps=" << eps;
}

TEST(Simulation, PairAcrossPeriodicBoundaryMatchesInterior) {
  // Same to round-off of the absolute coordinates (the pair sits near x = 0 and x = L).
  EXPECT_NEAR(head_on(0.3, 30, true), head_on(0.3, 30, false), 1e-8);
}

TEST(Simulation, BadInputRaises) {
  Material m;
  EXPECT_THROW(Simulation({Vec3(0, 0, 0)}, {-1.0}, Mat3::Identity(), {true, true, true}, m, Options(), {}, 15, -1), InputError);
  EXPECT_THROW(Simulation({Vec3(0.5, 0.5, 0.5)}, {0.01}, Mat3::Identity(), {true, true, true}, m, Options(), {}, 4, -1), InputError);
  m.restitution = 0.0;
  EXPECT_THROW(Simulation({Vec3(0.5, 0.5, 0.5)}, {0.01}, Mat3::Identity(), {true, true, true}, m, Options(), {}, 15, -1), InputError);
}

// A dense, jittered 6x6x6 lattice of overlapping spheres, moving at random, after 200 steps.
static Simulation jostled_lattice() {
  Material m;
  m.young_Pa = 1e8; m.density_kg_m3 = 2650; m.restitution = 0.3; m.mu_rolling = 0.3;
  const double r = 1e-3, a = 1.96 * r, L = 6 * a;
  std::vector<Vec3> x;
  std::vector<double> radii;
  unsigned s = 12345;
  auto u = [&] { s = s * 1103515245u + 12345u; return ((s >> 8) & 0xffff) / 65535.0 - 0.5; };
  for (int ix = 0; ix < 6; ++ix)
    for (int iy = 0; iy < 6; ++iy)
      for (int iz = 0; iz < 6; ++iz) {
        x.emplace_back((ix + 0.5 + 0.05 * u()) * a, (iy + 0.5 + 0.05 * u()) * a, (iz + 0.5 + 0.05 * u()) * a);
        radii.push_back(r * (1 + 0.04 * u()));
      }
  Simulation sim(x, radii, Mat3::Identity() * L, {true, true, true}, m, Options(), {}, 50, -1);
  for (auto& v : sim.P.v) v = Vec3(u(), u(), u()) * 0.05;
  for (int k = 0; k < 200; ++k) sim.step();
  return sim;
}

// One thread in id order adds each pair to its particles as it goes (ForceSink); that must be
// bitwise the gather's sum, in both pair loops (the lanes; one contact at a time: sse2), and is
// only allowed when the gather's order is pair order.
TEST(Simulation, ForceSinkIsBitwiseTheGather) {
  Simulation sim = jostled_lattice();
  ASSERT_TRUE(sim.pairs.gather_in_pair_order);
  int touching = 0;
  for (const auto& h : sim.pairs.history) touching += h.active;
  ASSERT_GT(touching, 200);
  for (const char* isa : {"auto", "sse2"})
    for (bool energy : {false, true}) {
      Options opt = sim.options;
      opt.kernel_isa = isa;
      opt.energy = energy;
      Particles gathered = sim.P, sunk = sim.P;
      PairList pg = sim.pairs, ps = sim.pairs;
      prepare_gather(pg, sim.P.id);  // what step() does before each kind of loop
      release_gather(ps);
      compute_pair_forces(gathered, pg, sim.cell, sim.material, opt, sim.dt_prev_s);
      gather_forces(gathered, pg);
      std::fill(sunk.force.begin(), sunk.force.end(), Vec3::Zero());
      std::fill(sunk.torque.begin(), sunk.torque.end(), Vec3::Zero());
      compute_pair_forces(sunk, ps, sim.cell, sim.material, opt, sim.dt_prev_s,
                          ForceSink{sunk.force.data(), sunk.torque.data()});
      double fmax = 0;
      for (size_t q = 0; q < sim.P.size(); ++q) {
        fmax = std::max(fmax, gathered.force[q].norm());
        for (int c = 0; c < 3; ++c) {
          ASSERT_EQ(gathered.force[q][c], sunk.force[q][c]) << isa << " energy " << energy << " particle " << q;
          ASSERT_EQ(gathered.torque[q][c], sunk.torque[q][c]) << isa << " energy " << energy << " particle " << q;
        }
      }
      EXPECT_GT(fmax, 0.0);
    }
  // Slots out of id order: the gather sums by partner id, not pair order.
  PairList pg = sim.pairs;
  std::vector<int> id = sim.P.id;
  std::reverse(id.begin(), id.end());
  build_gather_lists(pg, id);
  EXPECT_FALSE(pg.gather_in_pair_order);
  // The check a rebuild makes without building the lists agrees with the lists' sort.
  pg.gather_in_pair_order = true;
  check_pair_order(pg, id);
  EXPECT_FALSE(pg.gather_in_pair_order);
  check_pair_order(pg, sim.P.id);
  EXPECT_TRUE(pg.gather_in_pair_order);
}
