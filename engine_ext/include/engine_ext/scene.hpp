// Scene data in structure-of-arrays form: particles, material and options (walls: walls.hpp).
#pragma once
#include <string>
#include <vector>

#include "types.hpp"

namespace ee {

// One particle material and its contact-law parameters (campaigns.md).
struct Material {
  double density_kg_m3 = 2650.0;
  double young_Pa = 1e9;          // E_p: k_n,p = E_p * d  (Eq. 3.8)
  double restitution = 0.3;       // epsilon; eta from Eq. 3.12
  double stiffness_ratio = 1.0;   // r_k = k_t / k_n
  double mu_static = 0.5;
  double mu_dynamic = 0.5;
  double mu_rolling = 0.3;        // M_r,lim = mu_r R_r F_n
  // If set (>= 0), overrides the damping ratio from Eq. 3.12 (integrator-calibrated eta).
  double damping_ratio_override = -1.0;
  void validate() const;
  double damping_ratio() const;
};

// Scene parts are opt-in; the kernels are compiled per combination so that an unused
// part costs nothing.
struct Options {
  bool rolling = true;            // rolling resistance slot
  bool twisting = true;           // keep the twisting (along-n) part of omega_rel
  bool energy = false;            // per-step energy bookkeeping
  Vec3 gravity_m_per_s2 = Vec3::Zero();  // only scenes that pour use it; part of the exact state
  double local_damping = 0.0;     // Cundall non-viscous damping (preparation only)
  // Verlet skin, in units of the largest diameter. 0.05 rather than 0.15: 3.33 instead of 4.11
  // pairs per particle, so the bench shear runs 1.03-1.17x faster at 2000 particles and
  // 1.07-1.21x at 16,000 (a campaign-1 path at most 1.05x), and 598 instead of 694 B per
  // particle; rebuilds stay < 0.3 % of a campaign-1 path (131 against 62 in 524k steps). It
  // changes when the cell wraps the positions, so round-off, not the physics; specimen
  // preparations keep 0.15 (docs/performance_history.md, "The skin").
  double skin_fraction = 0.05;
  double max_overlap_ratio = 0.2; // s_n/d above this stops the run as unstable
  int threads = 1;
  // Keep the particle arrays in spatial (Morton) order, renewed at each neighbour rebuild:
  // fewer cache misses at large N and less traffic between threads. Forces, torques and the
  // motion are bitwise the same as without it; sums over contacts (stress, energy) differ
  // by round-off, as their order follows the slots.
  bool reorder = false;
  // Refuse a dt at which the explicit dashpot is unstable (see min_stable_steps_per_cycle).
  // Off only for the verification suite, which measures those limits on purpose.
  bool refuse_unstable_damping = true;
  // Instruction set of the pair loop: "auto" (the fastest this CPU runs), "sse2" (any x86-64:
  // one contact at a time), "avx2" (four contacts per lane group), "avx512" (eight). All give
  // bitwise the same motion (pair_loop.hpp: KernelIsa).
  std::string kernel_isa = "auto";
};

struct Particles {
  std::vector<double> radius_m, mass_kg, inertia_kg_m2, inv_mass, inv_inertia;
  std::vector<Vec3> x;      // position, m (Cartesian; wrapped at neighbour rebuilds)
  std::vector<Vec3> v;      // fluctuating velocity v - L x, m/s (at t - dt/2)
  std::vector<Vec3> w;      // angular velocity, rad/s (at t - dt/2)
  std::vector<Vec3> force, torque;
  // The user's index of the particle in each slot (the order it was given in). Slots may be
  // permuted for memory locality (Options::reorder); pair orientation, gather order and the
  // wall contact list follow id, so per-particle forces do not depend on the slot order.
  std::vector<int> id;
  size_t size() const { return radius_m.size(); }
};

}  // namespace ee
