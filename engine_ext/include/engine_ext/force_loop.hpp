// The two contact loops. Each builds the geometry of its contacts (pairs here, walls in
// walls.hpp), takes their mixed constants (mixing.hpp) and calls the one contact kernel
// (contact_kernel.hpp). The pair loop writes only per-pair results, which the gather step sums
// per particle in a fixed order; the wall loop runs serially in its list's order. So results
// are bitwise the same for any thread count.
#pragma once
#include <vector>

#include "cell_kinematics.hpp"
#include "neighbor_search.hpp"
#include "scene.hpp"
#include "walls.hpp"

namespace ee {

// Sums over one step, reduced in fixed chunks (deterministic for any thread count).
struct StepSums {
  Mat3 stress_sum_Nm = Mat3::Zero();   // -sum over contacts of f (on body 1) (x) branch, N m
  double dissipated_normal_J = 0.0;    // dashpot and force clamping
  double dissipated_sliding_J = 0.0;
  double dissipated_rolling_J = 0.0;
  double boundary_work_J = 0.0;        // work of the affine cell motion and of moving walls
  double max_overlap_ratio = 0.0;      // s_n / d of the worst contact
  ContactRef worst;
  void add(const StepSums& o);
};

// Computes per-pair forces and torques at the current positions (v, w: half-step velocities;
// dt_prev_s: the step that led here; the cell holds its particle map).
StepSums compute_pair_forces(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat,
                             const Options& opt, double dt_prev_s);

// Sums per-pair results into P.force and P.torque.
void gather_forces(Particles& P, const PairList& pairs);

// Particle-wall contacts of the list: adds to P.force / P.torque and sets each wall's force,
// normal force and contact stiffness sums.
StepSums compute_wall_forces(Particles& P, std::vector<WallState>& walls, WallContactList& contacts,
                             const PeriodicCell& cell, const Material& mat, double eta, const Options& opt,
                             double dt_prev_s);

// Whether this CPU runs AVX2, and whether the pair kernel uses it under `kernel_isa` ("auto",
// "avx2", "sse2"). check_kernel_isa throws InputError for another name, or for "avx2" on a CPU
// without it.
bool cpu_has_avx2();
void check_kernel_isa(const std::string& kernel_isa);
bool kernel_uses_avx2(const std::string& kernel_isa);

// (Re)sets the cached k_n, c_n of every pair from mix_pair (after a rebuild or a change of material).
void mix_pairs(PairList& pairs, const Particles& P, const Material& mat, double eta);

}  // namespace ee
