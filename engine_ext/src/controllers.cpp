#include "engine_ext/controllers.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "engine_ext/walls.hpp"

namespace ee {

std::string to_string(StopReason r) {
  switch (r) {
    case StopReason::none: return "none";
    case StopReason::steps_done: return "steps_done";
    case StopReason::liquefied: return "liquefied";
    case StopReason::max_cycles: return "max_cycles";
    case StopReason::max_time: return "max_time";
    case StopReason::strain_target: return "strain_target";
    case StopReason::servo_converged: return "servo_converged";
  }
  return "unknown";
}

void StrainPath::validate() const {
  require(std::isfinite(frequency_hz) && frequency_hz > 0, "frequency_hz", frequency_hz, "(0, inf)");
  require(std::isfinite(ramp_cycles) && ramp_cycles >= 0, "ramp_cycles", ramp_cycles, "[0, inf)");
  for (const auto* c : {&pure_shear, &gxy, &gyz, &gzx}) {
    require(std::isfinite(c->amplitude) && (c->linear || c->amplitude >= 0), "amplitude", c->amplitude,
            "[0, inf) for a sine component");
    require(std::isfinite(c->phase_rad), "phase_rad", c->phase_rad, "finite");
  }
  require(!(max_cycles <= 0), "max_cycles", max_cycles, "(0, inf]");
}

double StrainPath::ramp(double t) const {
  if (ramp_cycles <= 0) return 1.0;
  return std::clamp(cycles(t) / ramp_cycles, 0.0, 1.0);
}

double StrainPath::value(const StrainComponent& c, double t) const {
  const double tau = t - start_time_s;
  if (c.linear) return c.amplitude * tau;
  return c.amplitude * ramp(t) * std::sin(2.0 * M_PI * frequency_hz * tau + c.phase_rad);
}

Mat3 StrainPath::deformation_gradient(double t) const {
  const double a = value(pure_shear, t);
  Mat3 F = Mat3::Identity();
  F(0, 0) = std::exp(a);
  F(2, 2) = std::exp(-a);
  F(1, 0) = value(gxy, t);
  F(1, 2) = value(gyz, t);
  F(0, 2) = value(gzx, t);
  return F;
}

void StressServo::validate() const {
  require(std::isfinite(target_Pa) && target_Pa > 0, "target_Pa", target_Pa, "(0, inf)");
  require(std::isfinite(max_strain_rate_per_s) && max_strain_rate_per_s > 0, "max_strain_rate_per_s",
          max_strain_rate_per_s, "(0, inf)");
  require(std::isfinite(relaxation_steps) && relaxation_steps >= 10, "relaxation_steps", relaxation_steps, "[10, inf)");
  require(stress_tolerance > 0 && stress_tolerance < 1, "stress_tolerance", stress_tolerance, "(0, 1)");
}

namespace {

ControlOutput step_of(ConstantVelocityGradient& c, const ControlInput&) { return {c.L, false, StopReason::none}; }

ControlOutput step_of(StrainPath& c, const ControlInput& in) {
  const double t = in.time_s;
  const Mat3 F_now = c.deformation_gradient(t);
  const Mat3 F_next = c.deformation_gradient(t + in.dt_s);
  Mat3 E = F_next * F_now.inverse();
  StopReason stop = StopReason::none;
  const double p = in.stress_Pa.trace() / 3.0;
  if (c.liquefaction_p_Pa > 0 && c.cycles(t) > 0.25 && p < c.liquefaction_p_Pa) stop = StopReason::liquefied;
  else if (c.cycles(t) >= c.max_cycles) stop = StopReason::max_cycles;
  else if (t - c.start_time_s >= c.max_time_s) stop = StopReason::max_time;
  else if (std::max({std::abs(F_now(1, 0)), std::abs(F_now(1, 2)), std::abs(F_now(0, 2))}) >= c.max_abs_shear)
    stop = StopReason::strain_target;
  return {E, true, stop};
}

ControlOutput step_of(StressServo& c, const ControlInput& in) {
  const double measured = c.on_mean_stress ? in.stress_Pa.trace() / 3.0 : in.stress_Pa(2, 2);
  const double rel_error = (c.target_Pa - measured) / c.target_Pa;
  if (in.affine_stiffness_Pa.minCoeff() >= 0) c.stiffness_Pa = in.affine_stiffness_Pa;
  double K = 0;
  int n_axes = 0;
  for (int a = 0; a < 3; ++a) if (c.servo_axes[a]) { K += c.stiffness_Pa[a]; ++n_axes; }
  K = n_axes ? K / n_axes : 0.0;
  if (c.on_mean_stress) K *= n_axes / 3.0;  // the mean stress sees n_axes of three strains
  // Compress (negative L) while the stress is below target.
  const double wanted = K > 0 ? (c.target_Pa - measured) / (K * in.dt_s * c.relaxation_steps)
                              : (rel_error > 0 ? 1.0 : -1.0) * c.max_strain_rate_per_s;
  const double rate = -std::clamp(wanted, -c.max_strain_rate_per_s, c.max_strain_rate_per_s);
  Mat3 L = Mat3::Zero();
  for (int a = 0; a < 3; ++a) if (c.servo_axes[a]) L(a, a) = rate;
  const bool inside = std::abs(rel_error) < c.stress_tolerance && in.unbalanced_force_ratio >= 0 &&
                      in.unbalanced_force_ratio < c.unbalanced_tolerance;
  c.steps_inside = inside ? c.steps_inside + 1 : (in.unbalanced_force_ratio < 0 ? c.steps_inside : 0);
  return {L, false, c.steps_inside >= c.hold_steps ? StopReason::servo_converged : StopReason::none};
}

}  // namespace

ControlOutput control_step(Controller& c, const ControlInput& in) {
  return std::visit([&](auto& ctl) { return step_of(ctl, in); }, c);
}

double equivalent_strain_increment(const Mat3& d) {
  const double ex = d(0, 0), ey = d(1, 1), ez = d(2, 2);
  const double gxy = 2 * d(0, 1), gyz = 2 * d(1, 2), gzx = 2 * d(2, 0);
  const double normal = (2.0 / 9.0) * ((ex - ey) * (ex - ey) + (ey - ez) * (ey - ez) + (ez - ex) * (ez - ex));
  return std::sqrt(normal + (gxy * gxy + gyz * gyz + gzx * gzx) / 3.0);
}

void StrainWorkAccumulator::add_step(const Mat3& step_map, const Mat3& stress_Pa) {
  // The increment of displacement gradient over the step is E - I; its symmetric part,
  // sign-flipped, is the compression-positive strain increment.
  if (has_last) work_per_volume_Pa += 0.5 * (last_stress_Pa + stress_Pa).cwiseProduct(last_increment).sum();
  const Mat3 G = step_map - Mat3::Identity();
  const Mat3 d_eps = -0.5 * (G + G.transpose());
  eqv_strain += equivalent_strain_increment(d_eps);
  strain += d_eps;
  last_increment = d_eps;
  last_stress_Pa = stress_Pa;
  has_last = true;
}

// ---- wall controllers ---------------------------------------------------------------

void WallServo::validate() const {
  require(std::isfinite(target_Pa) && target_Pa > 0, "target_Pa", target_Pa,
          "(0, inf): a compression-positive normal stress");
  require(std::isfinite(max_speed_m_per_s) && max_speed_m_per_s > 0, "max_speed_m_per_s", max_speed_m_per_s,
          "(0, inf)");
  require(std::isfinite(relaxation_steps) && relaxation_steps >= 10, "relaxation_steps", relaxation_steps,
          "[10, inf)");
  require(stress_tolerance > 0 && stress_tolerance < 1, "stress_tolerance", stress_tolerance, "(0, 1)");
  require(hold_steps >= 1, "hold_steps", static_cast<double>(hold_steps), "[1, inf)");
}

double WallProgram::displacement_m(double t) const {
  const double tau = t - start_time_s;
  const double cycles = tau * frequency_hz;
  const double ramp = ramp_cycles > 0 ? std::clamp(cycles / ramp_cycles, 0.0, 1.0) : 1.0;
  return rate_m_per_s * tau + amplitude_m * ramp * std::sin(2.0 * M_PI * frequency_hz * tau + phase_rad);
}

bool wall_control_step(WallState& ws, double time_s, double dt_s, double unbalanced) {
  Wall& w = ws.wall;
  if (w.shape == WallShape::cell_face) return false;
  if (auto* c = std::get_if<WallVelocity>(&ws.control)) {
    w.velocity_m_per_s = c->velocity_m_per_s;
  } else if (std::holds_alternative<WallHold>(ws.control)) {
    w.velocity_m_per_s.setZero();
  } else if (auto* c = std::get_if<WallProgram>(&ws.control)) {
    w.velocity_m_per_s = (c->displacement_m(time_s + dt_s) - c->displacement_m(time_s)) / dt_s * c->direction;
  } else if (auto* c = std::get_if<WallServo>(&ws.control)) {
    const double A = ws.area_m2;
    const double sigma = A > 0 ? ws.normal_force_N / A : 0.0;
    const double wanted = ws.stiffness_N_per_m > 0
                              ? (c->target_Pa - sigma) * A / (ws.stiffness_N_per_m * dt_s * c->relaxation_steps)
                              : (sigma < c->target_Pa ? 1.0 : -1.0) * c->max_speed_m_per_s;
    const double speed = std::clamp(wanted, -c->max_speed_m_per_s, c->max_speed_m_per_s);
    w.velocity_m_per_s = speed * w.normal;  // along the normal: into the particles while under target
    const bool inside = std::abs(c->target_Pa - sigma) < c->stress_tolerance * c->target_Pa && unbalanced >= 0 &&
                        unbalanced < c->unbalanced_tolerance;
    c->steps_inside = inside ? c->steps_inside + 1 : (unbalanced < 0 ? c->steps_inside : 0);
    return c->steps_inside >= c->hold_steps;
  }
  return false;
}

void advance_wall(WallState& ws, double time_s, double dt_s) {
  Wall& w = ws.wall;
  if (w.shape == WallShape::cell_face) return;
  ws.point_prev_m = w.point_m;
  if (const auto* c = std::get_if<WallProgram>(&ws.control))
    w.point_m = c->origin_m + c->displacement_m(time_s + dt_s) * c->direction;  // exact, not summed
  else
    w.point_m += dt_s * w.velocity_m_per_s;
}

}  // namespace ee
