// The stepper: owns the scene and runs the step sequence
//   neighbours (if needed) -> pair forces -> gather -> wall forces -> controllers -> integrate
//   -> cell and walls.
#pragma once
#include <string>
#include <array>
#include <vector>

#include "cell_kinematics.hpp"
#include "controllers.hpp"
#include "pair_loop.hpp"
#include "integrator.hpp"
#include "neighbor_search.hpp"
#include "scene.hpp"
#include "timestep.hpp"
#include "walls.hpp"

namespace ee {

struct EnergyTotals {
  double dissipated_normal_J = 0.0, dissipated_sliding_J = 0.0, dissipated_rolling_J = 0.0;
  double dissipated_numerical_J = 0.0;  // local damping
  double boundary_work_J = 0.0, gravity_work_J = 0.0;
};

// Wall time spent in each phase of step() since construction (steady clock, s): where the
// time goes, per thread count, without a profiler (docs/performance_history.md, "Two cores").
struct PhaseTimes {
  double pairs_s = 0.0, gather_s = 0.0, walls_s = 0.0, control_s = 0.0, integrate_s = 0.0, rebuild_s = 0.0;
};

struct RunResult {
  long steps = 0;
  StopReason stop = StopReason::none;
};

class Simulation {
 public:
  Simulation(const std::vector<Vec3>& positions_m, const std::vector<double>& radii_m, const Mat3& cell_H_m,
             std::array<bool, 3> periodic, const Material& material, const Options& options,
             const std::vector<Wall>& walls, double steps_per_cycle_N, double dt_s /* <=0: Eq. 3.23 */);

  void step();
  RunResult run(long n_steps);

  // State and parameters (read by the Python layer and the measures).
  Particles P;
  PeriodicCell cell;
  PairList pairs;
  NeighborSearch neighbors;
  std::vector<WallState> walls;
  WallContactList wall_contacts;
  Material material;
  Options options;
  double damping_ratio = 0.0;
  TimestepRecord timestep;
  double dt_s = 0.0;
  double dt_prev_s = 0.0;
  double time_s = 0.0;
  long step_count = 0;
  Controller controller = ConstantVelocityGradient{};
  StepSums last_sums;
  Mat3 stress_Pa = Mat3::Zero();  // compression-positive, at the last force computation
  EnergyTotals energy;
  StrainWorkAccumulator accumulator;
  long unbalanced_every = 50;     // servos read the unbalanced force this often
  StopReason last_stop = StopReason::none;
  PhaseTimes phase_times;
  // Walls that move by the skin every step force a neighbour rebuild every step: after this many
  // such steps in a row the run says so, once (take_warning; the Python layer warns).
  static constexpr long kWallRebuildStreak = 20;
  long wall_rebuild_streak = 0;
  bool wall_rebuild_warned = false;
  std::string pending_warning;
  std::string take_warning() { std::string w; w.swap(pending_warning); return w; }

  // The volume the Love-Weber stress is taken over: the cell, or between two opposed plane
  // walls across the one non-periodic axis of a cell periodic along the other two.
  double volume_m3() const;
  void set_velocity_gradient(const Mat3& L);
  void set_timestep(double dt_s);
  void set_material(const Material& m);  // e.g. change mu_r after compaction; pairs re-mixed
  void set_gravity(const Vec3& g_m_per_s2);
  // Wall k: its contact law (friction, flags, E) and its controller.
  void set_wall_law(size_t k, double young_Pa, double mu, double mu_rolling, bool no_slip, bool no_roll);
  void set_wall_control(size_t k, WallControl control);
  void rebuild_neighbors();
  size_t bytes() const;

  // Checks walls against the cell and each other, and (check_positions) that none cuts through a
  // particle; throws InputError naming the wall and the allowed range.
  void validate_walls(const std::vector<WallState>& ws, bool check_positions) const;
  double max_radius_m() const;

 private:
  WallState& wall_at(size_t k);
};

}  // namespace ee
