#include "engine_ext/simulation.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "engine_ext/measures.hpp"
#include "engine_ext/mixing.hpp"
#include "engine_ext/reorder.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace ee {

namespace {
// A particle may start pressed into a wall by at most this share of its diameter (a packing
// at rest on a wall); more means the wall cuts through it.
constexpr double kStartWallOverlapRatio = 0.05;

std::string wall_name(size_t k) { return "walls[" + std::to_string(k) + "]"; }
}  // namespace

Simulation::Simulation(const std::vector<Vec3>& x, const std::vector<double>& radii, const Mat3& H,
                       std::array<bool, 3> periodic, const Material& mat, const Options& opt,
                       const std::vector<Wall>& wall_specs, double N, double dt)
    : cell(H, periodic), material(mat), options(opt) {
  material.validate();
  require(x.size() == radii.size(), "positions_m", static_cast<double>(x.size()),
          "one row per radius (" + std::to_string(radii.size()) + ")");
  require(!radii.empty(), "radii_m", 0, "at least one particle");
  for (size_t p = 0; p < radii.size(); ++p) {
    if (!(std::isfinite(radii[p]) && radii[p] > 0))
      throw InputError("radii_m[" + std::to_string(p) + "] = " + std::to_string(radii[p]) +
                       " is out of range: (0, inf)");
    if (!x[p].allFinite()) throw InputError("positions_m[" + std::to_string(p) + "] is not finite");
  }
  require(opt.threads >= 1 && opt.threads <= 256, "threads", opt.threads, "[1, 256]");
  require(opt.skin_fraction > 0 && opt.skin_fraction <= 2, "skin_fraction", opt.skin_fraction, "(0, 2]");
  require(opt.local_damping >= 0 && opt.local_damping < 1, "local_damping", opt.local_damping, "[0, 1)");
  require(opt.max_overlap_ratio > 0 && opt.max_overlap_ratio < 1, "max_overlap_ratio", opt.max_overlap_ratio, "(0, 1)");
  require(opt.gravity_m_per_s2.allFinite(), "gravity_m_per_s2", 0, "finite");
  kernel_isa_of(opt.kernel_isa);  // checks it
  const size_t n = radii.size();
  P.radius_m = radii;
  P.x = x;
  P.v.assign(n, Vec3::Zero());
  P.w.assign(n, Vec3::Zero());
  P.force.assign(n, Vec3::Zero());
  P.torque.assign(n, Vec3::Zero());
  P.id.resize(n);
  for (size_t p = 0; p < n; ++p) P.id[p] = static_cast<int>(p);
  set_material(material);  // masses, damping ratio
  const double rmax = max_radius_m();
  neighbors.skin_m = options.skin_fraction * 2 * rmax;
  neighbors.cutoff_m = 2 * rmax + neighbors.skin_m;
  std::vector<WallState> ws;
  std::vector<double> wall_young;
  for (size_t k = 0; k < wall_specs.size(); ++k) {
    wall_specs[k].validate(wall_name(k));
    WallState s;
    s.wall = wall_specs[k];
    s.control = WallVelocity{wall_specs[k].velocity_m_per_s};
    s.point_prev_m = s.point_at_build_m = s.wall.point_m;
    s.area_m2 = wall_area_m2(s.wall, cell);
    ws.push_back(s);
    wall_young.push_back(s.wall.young_Pa);
  }
  validate_walls(ws, true);
  walls = std::move(ws);
  timestep = critical_timestep(radii, material, wall_young, N);  // the record keeps Eq. 3.23
  if (dt > 0) require(std::isfinite(dt), "dt_s", dt, "(0, inf)");
  dt_s = dt_prev_s = dt > 0 ? dt : timestep.dt_s;
  // The explicit dashpot is unstable for strong damping at coarse steps (eta > ~1.2 needs
  // more than the thesis's N > 4): refuse such a run before it creates energy.
  const double N_eff = M_PI / (2.0 * dt_s) * std::sqrt(timestep.min_mass_over_stiffness_s2);
  const double N_min = min_stable_steps_per_cycle(damping_ratio);
  if (options.refuse_unstable_damping && !(N_eff > N_min))
    throw InputError("steps_per_cycle_N = " + std::to_string(N_eff) + " (dt = " + std::to_string(dt_s) +
                     " s) is unstable with damping ratio " + std::to_string(damping_ratio) +
                     " (restitution " + std::to_string(material.restitution) + "): the explicit dashpot needs N > " +
                     std::to_string(N_min));
#ifdef _OPENMP
  omp_set_num_threads(options.threads);
#endif
  rebuild_neighbors();
}

double Simulation::max_radius_m() const {
  double rmax = 0;
  for (double r : P.radius_m) rmax = std::max(rmax, r);
  return rmax;
}

void Simulation::validate_walls(const std::vector<WallState>& ws, bool check_positions) const {
  const double rmax = max_radius_m();
  const auto& per = cell.periodic();
  bool any_periodic = per[0] || per[1] || per[2];
  bool face[3][2] = {{false, false}, {false, false}, {false, false}};
  for (size_t k = 0; k < ws.size(); ++k) {
    const Wall& w = ws[k].wall;
    const std::string name = wall_name(k);
    if (w.shape == WallShape::cell_face) {
      if (per[w.axis])
        throw InputError(name + ": a cell face along axis " + std::to_string(w.axis) +
                         ", which is periodic; allowed: a non-periodic axis");
      if (face[w.axis][w.side])
        throw InputError(name + ": the face (axis " + std::to_string(w.axis) + ", side " + std::to_string(w.side) +
                         ") is already a wall");
      face[w.axis][w.side] = true;
      const double width = cell.width_m(w.axis), need = 3 * neighbors.cutoff_m;
      if (!(width >= need))
        throw InputError(name + ": box width along axis " + std::to_string(w.axis) + " = " + std::to_string(width) +
                         " m is below 3 cut-offs (" + std::to_string(need) + " m = 3 x (2 r_max + skin)); allowed: [" +
                         std::to_string(need) + ", inf)");
    } else if (w.shape == WallShape::plane) {
      for (int a = 0; a < 3; ++a)
        if (per[a] && std::abs(w.normal.dot(cell.H().col(a))) > 1e-9 * cell.H().col(a).norm())
          throw InputError(name + ".normal: not perpendicular to the periodic cell vector " + std::to_string(a) +
                           "; a plane wall must lie along every periodic axis");
    } else {
      if (any_periodic)
        throw InputError(name + ": a cylinder wall needs a cell with no periodic axis (periodic = (False, False, False))");
      require(w.radius_m > rmax, name + ".radius_m", w.radius_m,
              "(" + std::to_string(rmax) + ", inf): wider than the largest particle (radius " + std::to_string(rmax) +
                  " m)");
    }
  }
  // Opposed plane walls must leave room for a particle.
  for (size_t a = 0; a < ws.size(); ++a)
    for (size_t b = 0; b < ws.size(); ++b) {
      const Wall& A = ws[a].wall;
      const Wall& B = ws[b].wall;
      if (a == b || A.shape != WallShape::plane || B.shape != WallShape::plane) continue;
      if (A.normal.dot(B.normal) > -1.0 + 1e-9) continue;
      const double gap = (B.point_m - A.point_m).dot(A.normal);
      if (!(gap > 2 * rmax))
        throw InputError("walls: gap = " + std::to_string(gap) + " m between " + wall_name(a) + " and " + wall_name(b) +
                         " must exceed the largest diameter (" + std::to_string(2 * rmax) + " m)");
    }
  // No wall may cut through a particle at the start.
  for (size_t k = 0; check_positions && k < ws.size(); ++k) {
    const Wall& w = ws[k].wall;
    const WallPlacement at = wall_placement(ws[k], cell);
    for (size_t p = 0; p < P.size(); ++p) {
      const double r = P.radius_m[p];
      if (w.shape == WallShape::plane && (P.x[p] - w.point_m).dot(w.normal) <= 0) {
        throw InputError("positions_m[" + std::to_string(p) + "] lies behind the wall " + wall_name(k) +
                         " (point " + std::to_string(w.point_m[0]) + ", " + std::to_string(w.point_m[1]) + ", " +
                         std::to_string(w.point_m[2]) + " m)");
      }
      const double s = wall_overlap_m(w, at, P.x[p], r);
      if (s / (2 * r) > kStartWallOverlapRatio)
        throw InputError("positions_m[" + std::to_string(p) + "]: " + wall_name(k) + " cuts through the particle (s/d = " +
                         std::to_string(s / (2 * r)) + "; allowed at the start: [0, " +
                         std::to_string(kStartWallOverlapRatio) + "])");
    }
  }
}

void Simulation::set_material(const Material& m) {
  m.validate();
  material = m;
  damping_ratio = material.damping_ratio();
  const size_t n = P.size();
  P.mass_kg.resize(n); P.inertia_kg_m2.resize(n); P.inv_mass.resize(n); P.inv_inertia.resize(n);
  for (size_t p = 0; p < n; ++p) {
    const double r = P.radius_m[p];
    P.mass_kg[p] = material.density_kg_m3 * 4.0 / 3.0 * M_PI * r * r * r;
    P.inertia_kg_m2[p] = 0.4 * P.mass_kg[p] * r * r;
    P.inv_mass[p] = 1.0 / P.mass_kg[p];
    P.inv_inertia[p] = 1.0 / P.inertia_kg_m2[p];
  }
  if (neighbors.cutoff_m > 0) rebuild_neighbors();  // re-mix per-pair constants
}

void Simulation::set_timestep(double dt) {
  require(std::isfinite(dt) && dt > 0, "dt_s", dt, "(0, inf)");
  dt_s = dt;
}

void Simulation::set_gravity(const Vec3& g) {
  require(g.allFinite(), "gravity_m_per_s2", 0, "finite");
  options.gravity_m_per_s2 = g;
}

void Simulation::set_velocity_gradient(const Mat3& L) {
  if (!L.allFinite()) throw InputError("velocity_gradient: must be finite");
  cell.check_block_form(L, "velocity_gradient");
  controller = ConstantVelocityGradient{L};
  cell.set_reported_velocity_gradient(L);  // what velocity_gradient_per_s reports from now on
}

WallState& Simulation::wall_at(size_t k) {
  if (k >= walls.size())
    throw InputError("wall index " + std::to_string(k) + " out of range [0, " + std::to_string(walls.size()) + ")");
  return walls[k];
}

void Simulation::set_wall_law(size_t k, double young_Pa, double mu, double mu_rolling, bool no_slip, bool no_roll) {
  WallState& w = wall_at(k);
  Wall next = w.wall;
  next.young_Pa = young_Pa;
  next.mu = mu;
  next.mu_rolling = mu_rolling;
  next.no_slip = no_slip;
  next.no_roll = no_roll;
  next.validate(wall_name(k));
  // A stiffer wall may make the timestep unstable: the Eq. 3.23 record must still allow dt.
  std::vector<double> young;
  for (size_t q = 0; q < walls.size(); ++q) young.push_back(q == k ? young_Pa : walls[q].wall.young_Pa);
  const TimestepRecord rec = critical_timestep(P.radius_m, material, young, timestep.steps_per_cycle_N);
  require(dt_s <= rec.dt_s * (1 + 1e-12) || young_Pa == w.wall.young_Pa, wall_name(k) + ".young_Pa", young_Pa,
          "values keeping dt = " + std::to_string(dt_s) + " s within Eq. 3.23 (that E needs dt <= " +
              std::to_string(rec.dt_s) + " s)");
  timestep = rec;
  w.wall = next;
}

void Simulation::set_wall_control(size_t k, WallControl control) {
  WallState& w = wall_at(k);
  if (w.wall.shape == WallShape::cell_face)
    throw InputError(wall_name(k) + " is a cell face: it follows the cell's controller (set_strain_path, "
                     "set_stress_servo, set_velocity_gradient)");
  if (auto* c = std::get_if<WallServo>(&control)) {
    c->validate();
    if (!(w.area_m2 > 0))
      throw InputError(wall_name(k) + ": a stress servo needs the wall's area; give area_m2 (the cell does not define it)");
    c->steps_inside = 0;
  } else if (auto* c = std::get_if<WallProgram>(&control)) {
    require(c->direction.allFinite() && std::abs(c->direction.norm() - 1.0) < 1e-9, "direction", c->direction.norm(),
            "|direction| = 1");
    require(std::isfinite(c->frequency_hz) && c->frequency_hz > 0, "frequency_hz", c->frequency_hz, "(0, inf)");
    require(std::isfinite(c->amplitude_m) && c->amplitude_m >= 0, "amplitude_m", c->amplitude_m, "[0, inf)");
    require(std::isfinite(c->rate_m_per_s), "rate_m_per_s", c->rate_m_per_s, "finite");
    require(std::isfinite(c->ramp_cycles) && c->ramp_cycles >= 0, "ramp_cycles", c->ramp_cycles, "[0, inf)");
    require(std::isfinite(c->phase_rad), "phase_rad", c->phase_rad, "finite");
    if (c->start_time_s < 0) c->start_time_s = time_s;  // the program starts now
    c->origin_m = w.wall.point_m - c->displacement_m(time_s) * c->direction;
  } else if (auto* c = std::get_if<WallVelocity>(&control)) {
    require(c->velocity_m_per_s.allFinite(), "velocity_m_per_s", 0, "finite");
  }
  w.control = control;
}

double Simulation::volume_m3() const {
  if (cell.fully_periodic() || walls.empty()) return cell.volume_m3();
  const auto& per = cell.periodic();
  bool faces[3][2] = {{false, false}, {false, false}, {false, false}};
  for (const auto& w : walls)
    if (w.wall.shape == WallShape::cell_face) faces[w.wall.axis][w.wall.side] = true;
  bool closed = true;
  for (int a = 0; a < 3; ++a) closed = closed && (per[a] || (faces[a][0] && faces[a][1]));
  if (closed) return cell.volume_m3();
  int pa[3], np = 0;
  for (int a = 0; a < 3; ++a) if (per[a]) pa[np++] = a;
  if (np == 2) {  // between two opposed plane walls across the non-periodic axis
    const Vec3 c = cell.H().col(pa[0]).cross(cell.H().col(pa[1]));
    const Vec3 e = c.normalized();
    const WallState* bottom = nullptr;
    const WallState* top = nullptr;
    for (const auto& w : walls) {
      if (w.wall.shape != WallShape::plane) continue;
      const double along = w.wall.normal.dot(e);
      if (along > 1 - 1e-9) bottom = &w;
      else if (along < -1 + 1e-9) top = &w;
    }
    if (bottom && top) return c.norm() * (top->wall.point_m - bottom->wall.point_m).dot(e);
  }
  return cell.volume_m3();
}

void Simulation::rebuild_neighbors() {
  cell.flip();
  wrap_positions(cell, P.x);
  if (options.reorder) permute_particles(morton_order(cell, P), P, pairs, wall_contacts);
  neighbors.build(cell, P, pairs);
  mix_pairs(pairs, P, material, damping_ratio);
  if (!walls.empty()) {
    build_wall_contacts(walls, cell, P.x, P.radius_m, P.id, neighbors.skin_m, wall_contacts);
    for (auto& w : walls) w.point_at_build_m = w.wall.point_m;
  }
}

namespace {
using Clock = std::chrono::steady_clock;
// Adds the time since `t` to `acc` and restarts `t`.
inline void lap(Clock::time_point& t, double& acc) {
  const Clock::time_point now = Clock::now();
  acc += std::chrono::duration<double>(now - t).count();
  t = now;
}
}  // namespace

void Simulation::step() {
  Clock::time_point t = Clock::now();
  // One thread, slots in id order: the pair loop adds each pair to its particles as it goes, in
  // the gather's order (bitwise the same; pair_loop.hpp, ForceSink), which saves the gather's
  // second pass over the per-pair results. Threads, or reordered slots (whose sums go by partner
  // id, not pair order), write the results and the gather sums them. So do large scenes: there
  // the scattered adds to particle j cost the pair loop more than the gather took (64,000
  // particles: 0.95x; 2000: 1.02-1.09x, 16,000: 1.07-1.14x, 32,000: 1.12x; docs/performance.md).
  constexpr size_t kSinkUpToParticles = 32768;
  ForceSink sink;
  if (options.threads == 1 && pairs.gather_in_pair_order && P.size() <= kSinkUpToParticles) {
    std::fill(P.force.begin(), P.force.end(), Vec3::Zero());
    std::fill(P.torque.begin(), P.torque.end(), Vec3::Zero());
    sink = ForceSink{P.force.data(), P.torque.data()};
    release_gather(pairs);  // no per-pair torques or gather lists: 56 B per pair less
  } else {
    prepare_gather(pairs, P.id);
  }
  last_sums = compute_pair_forces(P, pairs, cell, material, options, dt_prev_s, sink);
  lap(t, phase_times.pairs_s);
  if (!sink) gather_forces(P, pairs);
  lap(t, phase_times.gather_s);
  if (!walls.empty()) {
    last_sums.add(compute_wall_forces(P, walls, wall_contacts, cell, material, damping_ratio, options, dt_prev_s));
    lap(t, phase_times.walls_s);
  }
  const double V = volume_m3();
  stress_Pa = last_sums.stress_sum_Nm / V;
  if (last_sums.max_overlap_ratio > options.max_overlap_ratio) {
    std::ostringstream msg;
    msg << "unstable at step " << step_count << " (t = " << time_s << " s): overlap s_n/d = "
        << last_sums.max_overlap_ratio << " exceeds max_overlap_ratio = " << options.max_overlap_ratio;
    const ContactRef& c = last_sums.worst;
    if (c.kind == ContactRef::Kind::pair)
      msg << " between particles " << P.id[pairs.i[c.index]] << " and " << P.id[pairs.j[c.index]];
    else if (c.kind == ContactRef::Kind::wall)
      msg << " between particle " << P.id[wall_contacts.particle[c.index]] << " and " << wall_name(wall_contacts.wall[c.index]);
    msg << ". The timestep (" << dt_s << " s) may be too large for the stiffness, or the loading too fast.";
    throw InstabilityError(msg.str());
  }
  energy.dissipated_normal_J += last_sums.dissipated_normal_J;
  energy.dissipated_sliding_J += last_sums.dissipated_sliding_J;
  energy.dissipated_rolling_J += last_sums.dissipated_rolling_J;
  energy.boundary_work_J += last_sums.boundary_work_J;

  // Controllers: the step map of the coming step (the kernel of the next step reads it) and
  // the walls' velocities over it.
  const bool cell_servo = std::holds_alternative<StressServo>(controller);
  bool wall_servo = false;
  for (const auto& w : walls) wall_servo = wall_servo || std::holds_alternative<WallServo>(w.control);
  const bool check = (cell_servo || wall_servo) && step_count % unbalanced_every == 0;
  const double unb = check ? unbalanced_force_ratio(*this) : -1.0;
  const Vec3 K = check && cell_servo ? affine_stiffness(*this) : Vec3(-Vec3::Ones());
  const ControlOutput ctl = control_step(controller, ControlInput{time_s, dt_s, stress_Pa, unb, K});
  if (ctl.use_step_map) cell.set_step_map(ctl.step_map, dt_s, 1.0);  // strain paths are isochoric
  else cell.set_velocity_gradient(ctl.step_map, dt_s);
  last_stop = ctl.stop;
  bool servos_converged = wall_servo;
  for (auto& w : walls) {
    w.area_m2 = wall_area_m2(w.wall, cell);  // a cell face's area follows the cell
    const bool converged = wall_control_step(w, time_s, dt_s, unb);
    if (std::holds_alternative<WallServo>(w.control)) servos_converged = servos_converged && converged;
  }
  if (last_stop == StopReason::none && servos_converged && !cell_servo) last_stop = StopReason::servo_converged;
  accumulator.add_step(cell.step_map(), stress_Pa);

  const Mat3 F_since_build = cell.particle_map() * cell.affine_frame() * neighbors.H_at_build_inv;
  lap(t, phase_times.control_s);
  const IntegrationSums is = integrate(P, cell, F_since_build, neighbors.x_at_build, options, dt_s);
  lap(t, phase_times.integrate_s);
  cell.advance();
  for (auto& w : walls) advance_wall(w, time_s, dt_s);
  energy.gravity_work_J += is.gravity_work_J;
  energy.dissipated_numerical_J += is.damping_work_J;
  dt_prev_s = dt_s;
  time_s += dt_s;
  ++step_count;
  if (is.first_nonfinite >= 0) {
    std::ostringstream msg;
    msg << "unstable at step " << step_count << " (t = " << time_s << " s): particle " << P.id[is.first_nonfinite]
        << " has a non-finite position, velocity or spin";
    throw InstabilityError(msg.str());
  }
  double wall_drift = 0.0;
  for (const auto& w : walls)
    wall_drift = std::max(wall_drift, wall_drift_since_build_m(w, cell.H(), neighbors.cell_H_at_build));
  const double fluct_m = std::sqrt(is.max_fluct_disp2_m2);
  if (neighbors.needs_rebuild(cell, fluct_m, wall_drift)) {
    // the walls alone asked for it: count the steps in a row
    const bool by_walls = !neighbors.needs_rebuild(cell, fluct_m, 0.0);
    wall_rebuild_streak = by_walls ? wall_rebuild_streak + 1 : 0;
    rebuild_neighbors();
    if (wall_rebuild_streak == kWallRebuildStreak && !wall_rebuild_warned) {
      wall_rebuild_warned = true;
      std::ostringstream msg;
      msg << "walls: a wall moves by the neighbour skin (" << neighbors.skin_m << " m) or more every step (wall drift "
          << wall_drift << " m in one step), so the neighbour lists were rebuilt on " << kWallRebuildStreak
          << " steps in a row (at step " << step_count << "); raise skin_fraction, or slow the walls or the time step";
      pending_warning = msg.str();
    }
  } else {
    wall_rebuild_streak = 0;
  }
  lap(t, phase_times.rebuild_s);  // with the cell advance and the rebuild test
}

RunResult Simulation::run(long n_steps) {
  require(n_steps >= 0, "n_steps", static_cast<double>(n_steps), "[0, inf)");
#ifdef _OPENMP
  omp_set_num_threads(options.threads);
#endif
  RunResult r;
  for (long k = 0; k < n_steps; ++k) {
    step();
    ++r.steps;
    if (last_stop != StopReason::none) {
      r.stop = last_stop;
      return r;
    }
  }
  r.stop = StopReason::steps_done;
  return r;
}

size_t Simulation::bytes() const {
  // What the scene holds between steps: arrays by capacity, wall contacts by count (the
  // rebuild's transient bins are not held).
  size_t b = P.id.capacity() * sizeof(int);
  for (const auto* a : {&P.radius_m, &P.mass_kg, &P.inertia_kg_m2, &P.inv_mass, &P.inv_inertia})
    b += a->capacity() * sizeof(double);
  for (const auto* a : {&P.x, &P.v, &P.w, &P.force, &P.torque}) b += a->capacity() * sizeof(Vec3);
  b += pairs.bytes() + neighbors.bytes();  // neighbors: the positions at the last rebuild
  b += wall_contacts.size() * (2 * sizeof(int) + sizeof(ContactHistory) + sizeof(Vec3));
  return b;
}

}  // namespace ee
