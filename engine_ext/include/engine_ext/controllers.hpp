// Cell controllers (model.md section 5): prescribed strain paths at constant volume, and
// stress servos for consolidation; and the wall controllers (velocity, hold, program, servo). Each is a plain struct; the simulation holds one in a
// std::variant and asks it, once per step, for the next step map of the cell.
#pragma once
#include <limits>
#include <string>
#include <variant>

#include "types.hpp"

namespace ee {

enum class StopReason { none, steps_done, liquefied, max_cycles, max_time, strain_target, servo_converged };
std::string to_string(StopReason r);

// What a controller sees at the end of the force computation of a step.
struct ControlInput {
  double time_s;
  double dt_s;
  Mat3 stress_Pa;                  // compression-positive, current
  double unbalanced_force_ratio;   // < 0 when not computed this step
  Vec3 affine_stiffness_Pa;        // d sigma_aa / d eps_aa estimate; < 0 when not computed
};

// One strain component of a path: sine (amplitude, phase) or linear (amplitude = rate, 1/s).
struct StrainComponent {
  double amplitude = 0.0;
  double phase_rad = 0.0;
  bool linear = false;
};

// Prescribed deformation gradient relative to the cell at the start of the path:
//   F(t) = [[exp(a), 0, g_zx], [g_xy, 1, g_yz], [0, 0, exp(-a)]],
// a = compression-positive pure-shear strain eps_z = -eps_x (log strain); g_xy: u_y along x,
// g_yz: u_y along z, g_zx: u_x along z (thesis Eq. 4.2). det F = 1 identically, and the
// step map F(t+dt) F(t)^-1 keeps det H constant to round-off.
// Every amplitude ramps linearly from 0 over ramp_cycles cycles (thesis: 10 cycles).
struct StrainPath {
  StrainComponent pure_shear, gxy, gyz, gzx;
  double frequency_hz = 5.0;
  double ramp_cycles = 10.0;
  double start_time_s = -1.0;       // < 0: the time the path is set
  // Stop rules; a negative or infinite value disables one.
  double liquefaction_p_Pa = -1.0;   // stop at the first p' below this (thesis: 1 Pa = 1e-3 kPa)
  double max_cycles = std::numeric_limits<double>::infinity();
  double max_time_s = std::numeric_limits<double>::infinity();
  double max_abs_shear = std::numeric_limits<double>::infinity();  // target |g| of any component

  void validate() const;
  double cycles(double t) const { return (t - start_time_s) * frequency_hz; }
  double ramp(double t) const;
  double value(const StrainComponent& c, double t) const;
  Mat3 deformation_gradient(double t) const;
};

// Stress servo on the diagonal: axes in `servo_axes` are strain-rate controlled towards
// target_Pa (on sigma_zz, or on the mean stress p when `on_mean_stress`); other normal
// strains and all shears are held at zero. K0 consolidation: servo_axes = z only.
struct StressServo {
  bool servo_axes[3] = {false, false, true};
  bool on_mean_stress = false;
  double target_Pa = 1e5;
  double max_strain_rate_per_s = 1.0;
  // Strain rate = (target - sigma) / (K dt relaxation_steps), K the affine stiffness of the
  // contact network (an upper bound of the true stiffness, so the servo is stable); capped
  // at max_strain_rate_per_s, which is also used while there is no contact network.
  double relaxation_steps = 2000.0;
  Vec3 stiffness_Pa = Vec3::Zero();  // state: last estimate
  double stress_tolerance = 1e-3;    // relative
  double unbalanced_tolerance = 0.01;
  long hold_steps = 200;             // consecutive steps inside both tolerances to stop
  long steps_inside = 0;             // state

  void validate() const;
};

// A constant velocity gradient (set from Python); no stop rule.
struct ConstantVelocityGradient {
  Mat3 L = Mat3::Zero();
};

using Controller = std::variant<ConstantVelocityGradient, StrainPath, StressServo>;

// Gives the step map for the coming step and whether the run should stop.
struct ControlOutput {
  Mat3 step_map;
  bool use_step_map;  // false: step_map holds a velocity gradient L instead
  StopReason stop;
};
ControlOutput control_step(Controller& c, const ControlInput& in);

// Accumulated equivalent strain (thesis Eq. 4.18) and work per unit volume W = int sigma':d eps
// (Eq. 2.2, trapezoidal), updated every step from the step map. Compression-positive.
struct StrainWorkAccumulator {
  double eqv_strain = 0.0;
  double work_per_volume_Pa = 0.0;
  Mat3 strain = Mat3::Zero();        // small-strain sum of increments, compression-positive
  Mat3 last_increment = Mat3::Zero();
  Mat3 last_stress_Pa = Mat3::Zero();
  bool has_last = false;
  void add_step(const Mat3& step_map, const Mat3& stress_Pa);
};

// Equivalent-strain increment of Eq. 4.18 for one compression-positive strain increment
// (tensor shear components; engineering gamma = 2 eps_ij).
double equivalent_strain_increment(const Mat3& d_eps);

// ---- wall controllers ---------------------------------------------------------------

// Wall controllers. A cell_face wall has none: it follows the cell's controller.
struct WallVelocity { Vec3 velocity_m_per_s = Vec3::Zero(); };  // constant velocity (also tangential drive)
struct WallHold {};  // stays put; two held walls keep their gap (constant volume) while another one shears
// Displacement program along `direction` from `origin_m` at start_time_s:
//   u(tau) = rate tau + amplitude ramp(tau) sin(2 pi f tau + phase); the position is exact (not summed).
struct WallProgram {
  Vec3 direction = Vec3::UnitX();
  double rate_m_per_s = 0.0, amplitude_m = 0.0, frequency_hz = 1.0, phase_rad = 0.0, ramp_cycles = 0.0;
  double start_time_s = -1.0;  // < 0: the time the program is set
  Vec3 origin_m = Vec3::Zero();
  double displacement_m(double t) const;
};
// Moves along its normal towards a compression-positive normal stress target (sigma_n = F_n / A),
// at (target - sigma) A / (K dt relaxation_steps) with K the summed k_n of its contacts (an upper
// bound of the packing's stiffness, so the servo is stable), capped at max_speed_m_per_s.
struct WallServo {
  double target_Pa = 1e5, max_speed_m_per_s = 0.01, relaxation_steps = 2000.0;
  double stress_tolerance = 1e-3, unbalanced_tolerance = 0.01;
  long hold_steps = 200, steps_inside = 0;  // converged after hold_steps steps inside both tolerances
  void validate() const;
};
using WallControl = std::variant<WallVelocity, WallHold, WallProgram, WallServo>;

struct WallState;  // walls.hpp

// Controller step: sets the wall's velocity for the coming step (servo from its measured
// stress). Returns true when a servo has converged. unbalanced < 0: not measured this step.
bool wall_control_step(WallState& w, double time_s, double dt_s, double unbalanced);

// Moves a plane or cylinder wall over the step just integrated.
void advance_wall(WallState& w, double time_s, double dt_s);

}  // namespace ee
