// The two contact loops. Each builds the geometry of its contacts (pairs here, walls in
// walls.hpp), takes their mixed constants (mixing.hpp) and calls the one contact kernel
// (contact_kernel.hpp). The pair loop writes only per-pair results, which the gather step sums
// per particle in a fixed order; the wall loop runs serially in its list's order. So results
// are bitwise the same for any thread count.
#pragma once
#include <string>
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

// Where a one-thread pair loop adds each pair's force and torques as it goes (the particles'
// force and torque arrays, zeroed before), or nowhere (null: the gather sums the per-pair
// results afterwards). Only for a pair list whose gather_in_pair_order holds: pair by pair in
// pair order is then the gather's order for every particle, and the sum never holds -0 (it
// starts at +0), so skipping the zero results of pairs that do not touch changes no bit: the
// particles' forces are bitwise the same either way.
struct ForceSink {
  Vec3* force_N = nullptr;
  Vec3* torque_Nm = nullptr;
  explicit operator bool() const { return force_N != nullptr; }
  void add(int i, int j, const Vec3& force_on_i, const Vec3& torque_on_i, const Vec3& torque_on_j) const {
    force_N[i] += force_on_i;
    force_N[j] -= force_on_i;
    torque_Nm[i] += torque_on_i;
    torque_Nm[j] += torque_on_j;
  }
};

// Computes per-pair forces and torques at the current positions (v, w: half-step velocities;
// dt_prev_s: the step that led here; the cell holds its particle map). With a sink, runs on one
// thread and also adds them to the particles (then no gather is needed).
StepSums compute_pair_forces(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat,
                             const Options& opt, double dt_prev_s, ForceSink sink = ForceSink());

// Sums per-pair results into P.force and P.torque.
void gather_forces(Particles& P, const PairList& pairs);

// Particle-wall contacts of the list: adds to P.force / P.torque and sets each wall's force,
// normal force and contact stiffness sums.
StepSums compute_wall_forces(Particles& P, std::vector<WallState>& walls, WallContactList& contacts,
                             const PeriodicCell& cell, const Material& mat, double eta, const Options& opt,
                             double dt_prev_s);

// The pair loop's instruction set (Options::kernel_isa). sse2: one contact at a time (any
// x86-64); avx2: four contacts per lane group; avx512: eight. Bitwise the same motion on all.
enum class KernelIsa { sse2, avx2, avx512 };
// "auto" is the fastest this CPU runs. Throws InputError for another name, or for a set the CPU
// lacks.
KernelIsa kernel_isa_of(const std::string& kernel_isa);
const char* kernel_isa_name(KernelIsa isa);
std::vector<std::string> kernel_isas_available();  // on this CPU, slowest first

}  // namespace ee
