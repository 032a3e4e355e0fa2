#include "engine_ext/state.hpp"

#include <cmath>

#include "engine_ext/simulation.hpp"

namespace ee {

namespace {

constexpr int kWallSpecWidth = 20;
constexpr int kWallControlWidth = 16;

// ---- writing ----------------------------------------------------------------------

void put(StateMap& m, const std::string& k, double v) { m[k] = StateArray{false, {}, {v}, {}}; }
void put_int(StateMap& m, const std::string& k, std::int64_t v) { m[k] = StateArray{true, {}, {}, {v}}; }

void put(StateMap& m, const std::string& k, const Mat3& A) {
  StateArray a{false, {3, 3}, {}, {}};
  for (int r = 0; r < 3; ++r) for (int c = 0; c < 3; ++c) a.f.push_back(A(r, c));
  m[k] = a;
}

void put(StateMap& m, const std::string& k, const Vec3& v) { m[k] = StateArray{false, {3}, {v[0], v[1], v[2]}, {}}; }

void put(StateMap& m, const std::string& k, const std::vector<Vec3>& v) {
  StateArray a{false, {static_cast<long>(v.size()), 3}, {}, {}};
  a.f.reserve(3 * v.size());
  for (const auto& e : v) { a.f.push_back(e[0]); a.f.push_back(e[1]); a.f.push_back(e[2]); }
  m[k] = a;
}

void put_rows(StateMap& m, const std::string& k, long width, const std::vector<double>& flat) {
  m[k] = StateArray{false, {static_cast<long>(flat.size()) / width, width}, flat, {}};
}

void put_int_rows(StateMap& m, const std::string& k, long width, const std::vector<std::int64_t>& flat) {
  m[k] = StateArray{true, width > 0 ? std::vector<long>{static_cast<long>(flat.size()) / width, width}
                                    : std::vector<long>{static_cast<long>(flat.size())},
                    {}, flat};
}

std::vector<double> controller_params(const Controller& c, std::int64_t& kind) {
  std::vector<double> p;
  if (const auto* L = std::get_if<ConstantVelocityGradient>(&c)) {
    kind = 0;
    for (int r = 0; r < 3; ++r) for (int q = 0; q < 3; ++q) p.push_back(L->L(r, q));
  } else if (const auto* s = std::get_if<StrainPath>(&c)) {
    kind = 1;
    for (const auto* comp : {&s->pure_shear, &s->gxy, &s->gyz, &s->gzx}) {
      p.push_back(comp->amplitude); p.push_back(comp->phase_rad); p.push_back(comp->linear ? 1.0 : 0.0);
    }
    for (double v : {s->frequency_hz, s->ramp_cycles, s->start_time_s, s->liquefaction_p_Pa, s->max_cycles,
                     s->max_time_s, s->max_abs_shear})
      p.push_back(v);
  } else if (const auto* v = std::get_if<StressServo>(&c)) {
    kind = 2;
    for (int a = 0; a < 3; ++a) p.push_back(v->servo_axes[a] ? 1.0 : 0.0);
    for (double x : {v->on_mean_stress ? 1.0 : 0.0, v->target_Pa, v->max_strain_rate_per_s, v->relaxation_steps,
                     v->stiffness_Pa[0], v->stiffness_Pa[1], v->stiffness_Pa[2], v->stress_tolerance,
                     v->unbalanced_tolerance, static_cast<double>(v->hold_steps), static_cast<double>(v->steps_inside)})
      p.push_back(x);
  }
  return p;
}

void wall_rows(const WallState& w, std::vector<double>& spec, std::vector<double>& ctl) {
  const Wall& s = w.wall;
  for (double v : {static_cast<double>(s.shape), s.point_m[0], s.point_m[1], s.point_m[2], s.normal[0], s.normal[1],
                   s.normal[2], static_cast<double>(s.axis), static_cast<double>(s.side), s.radius_m, s.length_m,
                   s.young_Pa, s.mu, s.mu_rolling, s.no_slip ? 1.0 : 0.0, s.no_roll ? 1.0 : 0.0,
                   s.velocity_m_per_s[0], s.velocity_m_per_s[1], s.velocity_m_per_s[2], s.area_m2})
    spec.push_back(v);
  std::vector<double> c(kWallControlWidth, 0.0);
  if (const auto* v = std::get_if<WallVelocity>(&w.control)) {
    c[0] = 0; for (int a = 0; a < 3; ++a) c[1 + a] = v->velocity_m_per_s[a];
  } else if (std::holds_alternative<WallHold>(w.control)) {
    c[0] = 1;
  } else if (const auto* g = std::get_if<WallProgram>(&w.control)) {
    c[0] = 2;
    for (int a = 0; a < 3; ++a) { c[1 + a] = g->direction[a]; c[10 + a] = g->origin_m[a]; }
    c[4] = g->rate_m_per_s; c[5] = g->amplitude_m; c[6] = g->frequency_hz; c[7] = g->phase_rad;
    c[8] = g->ramp_cycles; c[9] = g->start_time_s;
  } else if (const auto* v = std::get_if<WallServo>(&w.control)) {
    c[0] = 3; c[1] = v->target_Pa; c[2] = v->max_speed_m_per_s; c[3] = v->relaxation_steps;
    c[4] = v->stress_tolerance; c[5] = v->unbalanced_tolerance; c[6] = static_cast<double>(v->hold_steps);
    c[7] = static_cast<double>(v->steps_inside);
  }
  ctl.insert(ctl.end(), c.begin(), c.end());
}

// ---- reading ----------------------------------------------------------------------

struct Reader {
  const StateMap& m;

  const StateArray& get(const std::string& k, const std::vector<long>& shape) const {
    const auto it = m.find(k);
    if (it == m.end()) throw InputError("set_state: entry '" + k + "' is missing");
    const StateArray& a = it->second;
    bool ok = a.shape.size() == shape.size();
    for (size_t d = 0; ok && d < shape.size(); ++d) ok = shape[d] < 0 || a.shape[d] == shape[d];
    long count = 1;
    for (long s : a.shape) count *= s;
    if (!ok || static_cast<long>(a.size()) != count) {
      std::string got;
      for (long s : a.shape) got += std::to_string(s) + ",";
      throw InputError("set_state: entry '" + k + "' has shape (" + got + ") where " + std::to_string(shape.size()) +
                       " dimensions are expected");
    }
    return a;
  }
  double f(const std::string& k, long idx = 0, const std::vector<long>& shape = {}) const {
    const StateArray& a = get(k, shape);
    return a.integer ? static_cast<double>(a.i.at(idx)) : a.f.at(idx);
  }
  std::int64_t i(const std::string& k) const {
    const StateArray& a = get(k, {});
    return a.integer ? a.i.at(0) : static_cast<std::int64_t>(a.f.at(0));
  }
  std::vector<double> doubles(const std::string& k, const std::vector<long>& shape) const {
    const StateArray& a = get(k, shape);
    if (!a.integer) return a.f;
    return std::vector<double>(a.i.begin(), a.i.end());
  }
  std::vector<std::int64_t> ints(const std::string& k, const std::vector<long>& shape) const {
    const StateArray& a = get(k, shape);
    if (a.integer) return a.i;
    std::vector<std::int64_t> out;
    for (double v : a.f) out.push_back(static_cast<std::int64_t>(v));
    return out;
  }
  Mat3 mat3(const std::string& k) const {
    const auto v = doubles(k, {3, 3});
    Mat3 A;
    for (int r = 0; r < 3; ++r) for (int c = 0; c < 3; ++c) A(r, c) = v[3 * r + c];
    return A;
  }
  Vec3 vec3(const std::string& k) const {
    const auto v = doubles(k, {3});
    return Vec3(v[0], v[1], v[2]);
  }
  std::vector<Vec3> vec3s(const std::string& k, long rows) const {
    const auto v = doubles(k, {rows, 3});
    std::vector<Vec3> out(v.size() / 3);
    for (size_t r = 0; r < out.size(); ++r) out[r] = Vec3(v[3 * r], v[3 * r + 1], v[3 * r + 2]);
    return out;
  }
  long rows(const std::string& k) const {
    const auto it = m.find(k);
    if (it == m.end()) throw InputError("set_state: entry '" + k + "' is missing");
    if (it->second.shape.empty()) throw InputError("set_state: entry '" + k + "' must be an array");
    return it->second.shape[0];
  }
  bool has(const std::string& k) const { return m.count(k) > 0; }
};

Controller decode_controller(std::int64_t kind, const std::vector<double>& p) {
  const auto need = [&](size_t n) {
    if (p.size() != n)
      throw InputError("set_state: controller_params has " + std::to_string(p.size()) + " values, kind " +
                       std::to_string(kind) + " needs " + std::to_string(n));
  };
  if (kind == 0) {
    need(9);
    ConstantVelocityGradient c;
    for (int r = 0; r < 3; ++r) for (int q = 0; q < 3; ++q) c.L(r, q) = p[3 * r + q];
    return c;
  }
  if (kind == 1) {
    need(19);
    StrainPath s;
    StrainComponent* comps[4] = {&s.pure_shear, &s.gxy, &s.gyz, &s.gzx};
    for (int k = 0; k < 4; ++k) *comps[k] = StrainComponent{p[3 * k], p[3 * k + 1], p[3 * k + 2] != 0.0};
    s.frequency_hz = p[12]; s.ramp_cycles = p[13]; s.start_time_s = p[14]; s.liquefaction_p_Pa = p[15];
    s.max_cycles = p[16]; s.max_time_s = p[17]; s.max_abs_shear = p[18];
    s.validate();
    return s;
  }
  if (kind == 2) {
    need(14);
    StressServo v;
    for (int a = 0; a < 3; ++a) v.servo_axes[a] = p[a] != 0.0;
    v.on_mean_stress = p[3] != 0.0; v.target_Pa = p[4]; v.max_strain_rate_per_s = p[5]; v.relaxation_steps = p[6];
    v.stiffness_Pa = Vec3(p[7], p[8], p[9]); v.stress_tolerance = p[10]; v.unbalanced_tolerance = p[11];
    v.hold_steps = static_cast<long>(p[12]); v.steps_inside = static_cast<long>(p[13]);
    v.validate();
    return v;
  }
  throw InputError("set_state: controller_kind = " + std::to_string(kind) + " is out of range: 0, 1 or 2");
}

WallState decode_wall(const double* s, const double* c, size_t k) {
  WallState w;
  Wall& x = w.wall;
  x.shape = static_cast<WallShape>(static_cast<int>(s[0]));
  x.point_m = Vec3(s[1], s[2], s[3]);
  x.normal = Vec3(s[4], s[5], s[6]);
  x.axis = static_cast<int>(s[7]); x.side = static_cast<int>(s[8]);
  x.radius_m = s[9]; x.length_m = s[10]; x.young_Pa = s[11]; x.mu = s[12]; x.mu_rolling = s[13];
  x.no_slip = s[14] != 0.0; x.no_roll = s[15] != 0.0;
  x.velocity_m_per_s = Vec3(s[16], s[17], s[18]);
  x.area_m2 = s[19];
  x.validate("set_state: walls[" + std::to_string(k) + "]");
  switch (static_cast<int>(c[0])) {
    case 0: w.control = WallVelocity{Vec3(c[1], c[2], c[3])}; break;
    case 1: w.control = WallHold{}; break;
    case 2: {
      WallProgram g;
      g.direction = Vec3(c[1], c[2], c[3]); g.rate_m_per_s = c[4]; g.amplitude_m = c[5]; g.frequency_hz = c[6];
      g.phase_rad = c[7]; g.ramp_cycles = c[8]; g.start_time_s = c[9]; g.origin_m = Vec3(c[10], c[11], c[12]);
      w.control = g;
      break;
    }
    case 3: {
      WallServo v;
      v.target_Pa = c[1]; v.max_speed_m_per_s = c[2]; v.relaxation_steps = c[3]; v.stress_tolerance = c[4];
      v.unbalanced_tolerance = c[5]; v.hold_steps = static_cast<long>(c[6]); v.steps_inside = static_cast<long>(c[7]);
      v.validate();
      w.control = v;
      break;
    }
    default:
      throw InputError("set_state: walls[" + std::to_string(k) + "] control kind " + std::to_string(c[0]) +
                       " is out of range: 0..3");
  }
  return w;
}

}  // namespace

StateMap save_state(const Simulation& s) {
  StateMap m;
  put_int(m, "state_version", kStateVersion);
  put(m, "positions_m", s.P.x);
  put(m, "velocities_m_per_s", s.P.v);
  put(m, "spins_rad_per_s", s.P.w);
  put(m, "forces_N", s.P.force);
  put(m, "torques_Nm", s.P.torque);
  // The particle arrays are in slot order; particle_id names the particle in each slot. It is
  // written only when the slots are permuted (Options::reorder), so other maps are unchanged.
  bool identity = true;
  for (size_t k = 0; k < s.P.id.size(); ++k) identity = identity && s.P.id[k] == static_cast<int>(k);
  if (!identity) put_int_rows(m, "particle_id", 0, std::vector<std::int64_t>(s.P.id.begin(), s.P.id.end()));
  put(m, "cell_H_m", s.cell.H());
  put(m, "cell_H_inv", s.cell.H_inv());
  put(m, "step_map", s.cell.step_map());
  put(m, "cell_L_per_s", s.cell.velocity_gradient());
  put(m, "volume_target_m3", s.cell.volume_target_m3());
  put(m, "cell_affine_frame", s.cell.affine_frame_raw());
  put(m, "cell_affine_frame_inv", s.cell.affine_frame_inv_raw());
  put_int_rows(m, "periodic", 0, {s.cell.periodic()[0], s.cell.periodic()[1], s.cell.periodic()[2]});
  put(m, "gravity_m_per_s2", s.options.gravity_m_per_s2);
  put(m, "time_s", s.time_s);
  put_int(m, "step_count", s.step_count);
  put(m, "dt_s", s.dt_s);
  put(m, "dt_prev_s", s.dt_prev_s);
  // Pair list and its history.
  const auto& pr = s.pairs;
  std::vector<std::int64_t> ij, img, flags;
  std::vector<double> scal;
  std::vector<Vec3> ft, mr;
  for (size_t p = 0; p < pr.size(); ++p) {
    const auto& h = pr.history[p];
    ij.push_back(pr.i[p]); ij.push_back(pr.j[p]);
    for (int c = 0; c < 3; ++c) img.push_back(pr.image[p][c]);
    flags.push_back((h.active ? 1 : 0) | (h.sliding ? 2 : 0) | (h.at_rolling_limit ? 4 : 0));
    for (double v : {h.normal_force_prev_N, h.overlap_rate_prev, pr.kn[p], pr.cn[p]}) scal.push_back(v);
    ft.push_back(h.tangential_force);
    mr.push_back(h.rolling_moment);
  }
  put_int_rows(m, "pair_ij", 2, ij);
  put_int_rows(m, "pair_image", 3, img);
  put_int_rows(m, "pair_flags", 0, flags);
  m["pair_scalars"] = StateArray{false, {static_cast<long>(pr.size()), 4}, scal, {}};
  put(m, "pair_tangential_force_N", ft);
  put(m, "pair_rolling_moment_Nm", mr);
  {
    std::vector<Vec3> f, ti, tj;
    // Torques are held only while the gather runs; otherwise the last step's are not kept, and
    // a pair's torques are recomputed before they are used, so zero stands for them.
    const bool held = pr.torques.size() == pr.size();
    for (size_t p = 0; p < pr.size(); ++p) {
      f.push_back(pr.force_on_i[p]);
      ti.push_back(held ? pr.torques[p].on_i : Vec3::Zero());
      tj.push_back(held ? pr.torques[p].on_j : Vec3::Zero());
    }
    put(m, "pair_force_on_i_N", f);
    put(m, "pair_torque_on_i_Nm", ti);
    put(m, "pair_torque_on_j_Nm", tj);
  }
  // Neighbour-rebuild references.
  put(m, "x_at_build_m", s.neighbors.x_at_build);
  put(m, "H_at_build_inv", s.neighbors.H_at_build_inv);
  put(m, "cell_H_at_build_m", s.neighbors.cell_H_at_build);
  put_int(m, "neighbor_rebuilds", s.neighbors.rebuilds);
  // Accumulators.
  const auto& e = s.energy;
  m["energy_totals"] = StateArray{false, {6}, {e.dissipated_normal_J, e.dissipated_sliding_J, e.dissipated_rolling_J,
                                               e.dissipated_numerical_J, e.boundary_work_J, e.gravity_work_J}, {}};
  const auto& a = s.accumulator;
  m["acc_scalars"] = StateArray{false, {3}, {a.eqv_strain, a.work_per_volume_Pa, a.has_last ? 1.0 : 0.0}, {}};
  put(m, "acc_strain", a.strain);
  put(m, "acc_last_increment", a.last_increment);
  put(m, "acc_last_stress_Pa", a.last_stress_Pa);
  put(m, "stress_Pa", s.stress_Pa);
  // Controllers and walls.
  std::int64_t kind = 0;
  const auto params = controller_params(s.controller, kind);
  put_int(m, "controller_kind", kind);
  m["controller_params"] = StateArray{false, {static_cast<long>(params.size())}, params, {}};
  std::vector<double> spec, ctl;
  std::vector<Vec3> prev, at_build, fwall;
  std::vector<double> sums;
  for (const auto& w : s.walls) {
    wall_rows(w, spec, ctl);
    prev.push_back(w.point_prev_m);
    at_build.push_back(w.point_at_build_m);
    fwall.push_back(w.force_on_wall_N);
    for (double v : {w.normal_force_N, w.stiffness_N_per_m, w.area_m2}) sums.push_back(v);
  }
  put_rows(m, "wall_spec", kWallSpecWidth, spec);
  put_rows(m, "wall_control", kWallControlWidth, ctl);
  put(m, "wall_point_prev_m", prev);
  put(m, "wall_point_at_build_m", at_build);
  put(m, "wall_force_on_wall_N", fwall);
  put_rows(m, "wall_sums", 3, sums);
  const auto& wc = s.wall_contacts;
  std::vector<std::int64_t> ids, wflags;
  std::vector<double> wscal;
  std::vector<Vec3> wft, wmr;
  for (size_t q = 0; q < wc.size(); ++q) {
    const auto& h = wc.history[q];
    ids.push_back(wc.wall[q]); ids.push_back(wc.particle[q]);
    wflags.push_back((h.active ? 1 : 0) | (h.sliding ? 2 : 0) | (h.at_rolling_limit ? 4 : 0));
    wscal.push_back(h.normal_force_prev_N); wscal.push_back(h.overlap_rate_prev);
    wft.push_back(h.tangential_force); wmr.push_back(h.rolling_moment);
  }
  put_int_rows(m, "wall_contact_ids", 2, ids);
  put_int_rows(m, "wall_contact_flags", 0, wflags);
  put_rows(m, "wall_contact_scalars", 2, wscal);
  put(m, "wall_contact_tangential_force_N", wft);
  put(m, "wall_contact_rolling_moment_Nm", wmr);
  put(m, "wall_contact_force_on_particle_N", wc.force_on_particle);
  return m;
}

void load_state(Simulation& s, const StateMap& state) {
  const Reader R{state};
  const std::int64_t version = R.i("state_version");
  if (version != 1 && version != 2)
    throw InputError("set_state: state_version = " + std::to_string(version) + " is not supported (1 or 2)");
  const long n = static_cast<long>(s.P.size());
  // Everything is read into these first; the Simulation changes only at the end.
  Particles P = s.P;
  {  // the slot order of the map (identity if it has none): the particles' own arrays follow it
    std::vector<int> id(n);
    if (R.has("particle_id")) {
      const auto ids = R.ints("particle_id", {n});
      std::vector<char> seen(n, 0);
      for (long k = 0; k < n; ++k) {
        if (ids[k] < 0 || ids[k] >= n || seen[ids[k]])
          throw InputError("set_state: particle_id is not a permutation of 0.." + std::to_string(n - 1));
        seen[ids[k]] = 1;
        id[k] = static_cast<int>(ids[k]);
      }
    } else {
      for (long k = 0; k < n; ++k) id[k] = static_cast<int>(k);
    }
    std::vector<int> slot_of_id(n);
    for (long k = 0; k < n; ++k) slot_of_id[s.P.id[k]] = static_cast<int>(k);
    for (long k = 0; k < n; ++k) {
      const int from = slot_of_id[id[k]];
      P.radius_m[k] = s.P.radius_m[from]; P.mass_kg[k] = s.P.mass_kg[from];
      P.inertia_kg_m2[k] = s.P.inertia_kg_m2[from];
      P.inv_mass[k] = s.P.inv_mass[from]; P.inv_inertia[k] = s.P.inv_inertia[from];
    }
    P.id = std::move(id);
  }
  P.x = R.vec3s("positions_m", n);
  P.v = R.vec3s("velocities_m_per_s", n);
  P.w = R.vec3s("spins_rad_per_s", n);
  P.force = R.vec3s("forces_N", n);
  P.torque = R.vec3s("torques_Nm", n);
  for (long p = 0; p < n; ++p)
    if (!(P.x[p].allFinite() && P.v[p].allFinite() && P.w[p].allFinite()))
      throw InputError("set_state: particle " + std::to_string(p) + " has a non-finite position, velocity or spin");
  const Mat3 H = R.mat3("cell_H_m"), H_inv = R.mat3("cell_H_inv"), E = R.mat3("step_map");
  const double volume = R.f("volume_target_m3");
  if (!(H.allFinite() && H.determinant() > 0 && volume > 0))
    throw InputError("set_state: cell_H_m must be finite with det > 0, and volume_target_m3 > 0");
  Mat3 G = s.cell.affine_frame_raw(), G_inv = s.cell.affine_frame_inv_raw(), L = s.cell.velocity_gradient();
  Mat3 H_build = H;
  Vec3 gravity = s.options.gravity_m_per_s2;
  Controller controller = s.controller;
  std::vector<WallState> walls;
  WallContactList wall_contacts;
  if (version >= 2) {
    const auto per = R.ints("periodic", {3});
    for (int a = 0; a < 3; ++a)
      if ((per[a] != 0) != s.cell.periodic()[a])
        throw InputError("set_state: periodic (" + std::to_string(per[0]) + ", " + std::to_string(per[1]) + ", " +
                         std::to_string(per[2]) + ") differs from this scene's periodicity");
    G = R.mat3("cell_affine_frame");
    G_inv = R.mat3("cell_affine_frame_inv");
    L = R.mat3("cell_L_per_s");
    H_build = R.mat3("cell_H_at_build_m");
    gravity = R.vec3("gravity_m_per_s2");
    controller = decode_controller(R.i("controller_kind"), R.doubles("controller_params", {-1}));
    const long nw = R.rows("wall_spec");
    const auto spec = R.doubles("wall_spec", {nw, kWallSpecWidth});
    const auto ctl = R.doubles("wall_control", {nw, kWallControlWidth});
    const auto prev = R.vec3s("wall_point_prev_m", nw), at_build = R.vec3s("wall_point_at_build_m", nw);
    const auto fwall = R.vec3s("wall_force_on_wall_N", nw);
    const auto sums = R.doubles("wall_sums", {nw, 3});
    for (long k = 0; k < nw; ++k) {
      WallState w = decode_wall(&spec[kWallSpecWidth * k], &ctl[kWallControlWidth * k], k);
      w.point_prev_m = prev[k];
      w.point_at_build_m = at_build[k];
      w.force_on_wall_N = fwall[k];
      w.normal_force_N = sums[3 * k];
      w.stiffness_N_per_m = sums[3 * k + 1];
      w.area_m2 = sums[3 * k + 2];
      walls.push_back(w);
    }
    s.validate_walls(walls, false);
    const long mc = R.rows("wall_contact_ids");
    const auto ids = R.ints("wall_contact_ids", {mc, 2});
    const auto wflags = R.ints("wall_contact_flags", {mc});
    const auto wscal = R.doubles("wall_contact_scalars", {mc, 2});
    const auto wft = R.vec3s("wall_contact_tangential_force_N", mc), wmr = R.vec3s("wall_contact_rolling_moment_Nm", mc);
    const auto wf = R.vec3s("wall_contact_force_on_particle_N", mc);
    for (long q = 0; q < mc; ++q) {
      if (ids[2 * q] < 0 || ids[2 * q] >= nw || ids[2 * q + 1] < 0 || ids[2 * q + 1] >= n)
        throw InputError("set_state: wall contact " + std::to_string(q) + " names a wall or particle out of range");
      wall_contacts.wall.push_back(static_cast<int>(ids[2 * q]));
      wall_contacts.particle.push_back(static_cast<int>(ids[2 * q + 1]));
      ContactHistory h;
      h.active = wflags[q] & 1; h.sliding = wflags[q] & 2; h.at_rolling_limit = wflags[q] & 4;
      h.normal_force_prev_N = wscal[2 * q]; h.overlap_rate_prev = wscal[2 * q + 1];
      h.tangential_force = wft[q]; h.rolling_moment = wmr[q];
      wall_contacts.history.push_back(h);
      wall_contacts.force_on_particle.push_back(wf[q]);
    }
  } else if (!s.walls.empty()) {
    throw InputError("set_state: a state_version 1 map has no walls, and this scene has " +
                     std::to_string(s.walls.size()));
  }
  // Pair list.
  const long m = R.rows("pair_ij");
  const auto ij = R.ints("pair_ij", {m, 2});
  const auto img = R.ints("pair_image", {m, 3});
  const auto flags = R.ints("pair_flags", {m});
  const auto scal = R.doubles("pair_scalars", {m, 4});
  const auto ft = R.vec3s("pair_tangential_force_N", m), mr = R.vec3s("pair_rolling_moment_Nm", m);
  PairList pr;
  for (long p = 0; p < m; ++p) {
    if (ij[2 * p] < 0 || ij[2 * p] >= n || ij[2 * p + 1] < 0 || ij[2 * p + 1] >= n)
      throw InputError("set_state: pair " + std::to_string(p) + " has a particle index out of range [0, " +
                       std::to_string(n) + ")");
    pr.i.push_back(static_cast<int>(ij[2 * p]));
    pr.j.push_back(static_cast<int>(ij[2 * p + 1]));
    pr.image.push_back(Image(img[3 * p], img[3 * p + 1], img[3 * p + 2]));
    ContactHistory h;
    h.active = flags[p] & 1; h.sliding = flags[p] & 2; h.at_rolling_limit = flags[p] & 4;
    h.normal_force_prev_N = scal[4 * p]; h.overlap_rate_prev = scal[4 * p + 1];
    h.tangential_force = ft[p]; h.rolling_moment = mr[p];
    pr.history.push_back(h);
    pr.kn.push_back(scal[4 * p + 2]);
    pr.cn.push_back(scal[4 * p + 3]);
  }
  {
    const auto f = R.vec3s("pair_force_on_i_N", m), ti = R.vec3s("pair_torque_on_i_Nm", m),
               tj = R.vec3s("pair_torque_on_j_Nm", m);
    pr.force_on_i = f;
    pr.torques.resize(m);
    for (long p = 0; p < m; ++p) pr.torques[p] = PairList::Torques{ti[p], tj[p]};
  }
  check_pair_order(pr, P.id);  // the lists: prepare_gather, if a step gathers
  const auto x_build = R.vec3s("x_at_build_m", n);
  const Mat3 H_build_inv = R.mat3("H_at_build_inv");
  const long rebuilds = R.i("neighbor_rebuilds");
  const auto e = R.doubles("energy_totals", {6});
  const auto a = R.doubles("acc_scalars", {3});
  const Mat3 acc_strain = R.mat3("acc_strain"), acc_inc = R.mat3("acc_last_increment");
  const Mat3 acc_stress = R.mat3("acc_last_stress_Pa"), stress = R.mat3("stress_Pa");
  const double time = R.f("time_s"), dt = R.f("dt_s"), dt_prev = R.f("dt_prev_s");
  const long steps = R.i("step_count");
  if (!(dt > 0 && dt_prev > 0 && std::isfinite(time)))
    throw InputError("set_state: dt_s and dt_prev_s must be > 0 and time_s finite");

  // Commit.
  s.P = std::move(P);
  s.cell.restore(H, H_inv, E, volume, G, G_inv);
  s.cell.set_reported_velocity_gradient(L);
  s.pairs = std::move(pr);
  s.neighbors.x_at_build = x_build;
  s.neighbors.H_at_build_inv = H_build_inv;
  s.neighbors.cell_H_at_build = H_build;
  s.neighbors.rebuilds = rebuilds;
  s.energy = EnergyTotals{e[0], e[1], e[2], e[3], e[4], e[5]};
  s.accumulator.eqv_strain = a[0];
  s.accumulator.work_per_volume_Pa = a[1];
  s.accumulator.has_last = a[2] > 0;
  s.accumulator.strain = acc_strain;
  s.accumulator.last_increment = acc_inc;
  s.accumulator.last_stress_Pa = acc_stress;
  s.stress_Pa = stress;
  s.time_s = time;
  s.step_count = steps;
  s.dt_s = dt;
  s.dt_prev_s = dt_prev;
  s.options.gravity_m_per_s2 = gravity;
  s.controller = controller;
  if (version >= 2) {
    s.walls = std::move(walls);
    s.wall_contacts = std::move(wall_contacts);
    std::vector<double> young;
    for (const auto& w : s.walls) young.push_back(w.wall.young_Pa);
    s.timestep = critical_timestep(s.P.radius_m, s.material, young, s.timestep.steps_per_cycle_N);
  }
}

}  // namespace ee
