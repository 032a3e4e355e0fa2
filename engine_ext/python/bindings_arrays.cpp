// engine_ext._core: arrays and dicts across the boundary (numpy float64 copies; per-particle
// arrays in the user's particle order).
#include "bindings_common.hpp"

namespace ee_py {


std::vector<Vec3> to_vec3(const Array& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InputError(std::string(name) + ": expected an (N, 3) array, got ndim = " + std::to_string(a.ndim()));
  std::vector<Vec3> out(a.shape(0));
  auto r = a.unchecked<2>();
  for (py::ssize_t k = 0; k < a.shape(0); ++k) out[k] = Vec3(r(k, 0), r(k, 1), r(k, 2));
  return out;
}

Array from_vec3(const std::vector<Vec3>& v) {
  Array a({static_cast<py::ssize_t>(v.size()), static_cast<py::ssize_t>(3)});
  auto w = a.mutable_unchecked<2>();
  for (size_t k = 0; k < v.size(); ++k) for (int c = 0; c < 3; ++c) w(k, c) = v[k][c];
  return a;
}

void set_vec3(std::vector<Vec3>& dst, const Array& a, const char* name) {
  auto v = to_vec3(a, name);
  if (v.size() != dst.size())
    throw InputError(std::string(name) + ": expected " + std::to_string(dst.size()) + " rows, got " + std::to_string(v.size()));
  for (const auto& e : v) if (!e.allFinite()) throw InputError(std::string(name) + ": values must be finite");
  dst = std::move(v);
}

void set_user_vec3(const Simulation& s, std::vector<Vec3>& dst, const Array& a, const char* name) {
  std::vector<Vec3> v(dst.size());
  set_vec3(v, a, name);
  for (size_t k = 0; k < dst.size(); ++k) dst[k] = v[s.P.id[k]];
}

py::dict contact_arrays(const Simulation& s) {
  const auto& pairs = s.pairs;
  std::vector<int> I, J;
  std::vector<Vec3> normal, branch, fvec, ft, mr;
  std::vector<double> fn, overlap;
  std::vector<int> sliding, rolling;
  const Mat3& H = s.cell.H();
  std::vector<size_t> by_id;  // contacts in (id i, id j) order, whatever the slot order
  for (size_t p = 0; p < pairs.size(); ++p)
    if (pairs.history[p].active && pairs.history[p].normal_force_prev_N > 0) by_id.push_back(p);
  auto key = [&](size_t p) { return std::make_pair(s.P.id[pairs.i[p]], s.P.id[pairs.j[p]]); };
  std::stable_sort(by_id.begin(), by_id.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
  for (const size_t p : by_id) {
    const auto& h = pairs.history[p];
    const Vec3 l = s.P.x[pairs.j[p]] + H * pairs.image[p].cast<double>() - s.P.x[pairs.i[p]];
    I.push_back(s.P.id[pairs.i[p]]); J.push_back(s.P.id[pairs.j[p]]);
    branch.push_back(l); normal.push_back(l.normalized());
    fn.push_back(h.normal_force_prev_N);
    fvec.push_back(pairs.force_on_i[p]);
    ft.push_back(h.tangential_force); mr.push_back(h.rolling_moment);
    overlap.push_back(s.P.radius_m[pairs.i[p]] + s.P.radius_m[pairs.j[p]] - l.norm());
    sliding.push_back(h.sliding); rolling.push_back(h.at_rolling_limit);
  }
  py::dict d;
  d["i"] = py::array_t<int>(I.size(), I.data());
  d["j"] = py::array_t<int>(J.size(), J.data());
  d["normal"] = from_vec3(normal);
  d["branch_m"] = from_vec3(branch);
  d["normal_force_N"] = py::array_t<double>(fn.size(), fn.data());
  d["force_on_i_N"] = from_vec3(fvec);
  d["tangential_force_on_i_N"] = from_vec3(ft);
  d["rolling_moment_on_i_Nm"] = from_vec3(mr);
  d["overlap_m"] = py::array_t<double>(overlap.size(), overlap.data());
  d["sliding"] = py::array_t<int>(sliding.size(), sliding.data());
  d["at_rolling_limit"] = py::array_t<int>(rolling.size(), rolling.data());
  return d;
}



// Exact state (engine_ext/state.hpp) <-> a dict: scalars as Python int/float, the rest as
// float64 / int64 numpy arrays. engine_ext.state_io writes and reads such dicts.
py::dict state_to_dict(const StateMap& m) {
  py::dict d;
  for (const auto& [key, a] : m) {
    std::vector<py::ssize_t> shape(a.shape.begin(), a.shape.end());
    if (a.shape.empty()) {
      if (a.integer) d[key.c_str()] = py::int_(a.i.at(0));
      else d[key.c_str()] = py::float_(a.f.at(0));
    } else if (a.integer) {
      py::array_t<std::int64_t> arr(shape);
      std::copy(a.i.begin(), a.i.end(), arr.mutable_data());
      d[key.c_str()] = arr;
    } else {
      py::array_t<double> arr(shape);
      std::copy(a.f.begin(), a.f.end(), arr.mutable_data());
      d[key.c_str()] = arr;
    }
  }
  return d;
}

StateMap state_from_dict(const py::dict& d) {
  StateMap m;
  for (const auto& item : d) {
    const std::string key = py::str(item.first);
    const py::array a = py::array::ensure(item.second);
    if (!a) throw InputError("set_state: entry '" + key + "' is not numeric");
    StateArray out;
    for (py::ssize_t k = 0; k < a.ndim(); ++k) out.shape.push_back(static_cast<long>(a.shape(k)));
    const char kind = a.dtype().kind();
    if (kind == 'f') {
      const auto f = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
      out.f.assign(f.data(), f.data() + f.size());
    } else if (kind == 'i' || kind == 'u' || kind == 'b') {
      out.integer = true;
      const auto i = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
      out.i.assign(i.data(), i.data() + i.size());
    } else {
      throw InputError("set_state: entry '" + key + "' has dtype kind '" + std::string(1, kind) + "'; allowed: numbers");
    }
    m[key] = std::move(out);
  }
  return m;
}

py::dict wall_dict(const WallState& w) {
  py::dict d;
  const Wall& s = w.wall;
  static const char* shapes[] = {"plane", "cell_face", "cylinder"};
  d["shape"] = shapes[static_cast<int>(s.shape)];
  d["point_m"] = s.point_m; d["normal"] = s.normal; d["axis"] = s.axis; d["side"] = s.side;
  d["radius_m"] = s.radius_m; d["length_m"] = s.length_m; d["young_Pa"] = s.young_Pa; d["mu"] = s.mu;
  d["mu_rolling"] = s.mu_rolling; d["no_slip"] = s.no_slip; d["no_roll"] = s.no_roll;
  d["velocity_m_per_s"] = s.velocity_m_per_s; d["area_m2"] = w.area_m2;
  static const char* controls[] = {"velocity", "hold", "program", "servo"};
  d["control"] = controls[w.control.index()];
  d["force_on_wall_N"] = w.force_on_wall_N; d["normal_force_N"] = w.normal_force_N;
  return d;
}

py::dict wall_contact_arrays(const Simulation& s) {
  const auto& wc = s.wall_contacts;
  std::vector<int> wall, particle;
  std::vector<Vec3> force, ft;
  std::vector<double> fn;
  std::vector<int> sliding;
  for (size_t q = 0; q < wc.size(); ++q) {
    const auto& h = wc.history[q];
    if (!h.active || h.normal_force_prev_N <= 0) continue;
    wall.push_back(wc.wall[q]); particle.push_back(s.P.id[wc.particle[q]]);
    force.push_back(wc.force_on_particle[q]); ft.push_back(h.tangential_force);
    fn.push_back(h.normal_force_prev_N); sliding.push_back(h.sliding);
  }
  py::dict d;
  d["wall"] = py::array_t<int>(wall.size(), wall.data());
  d["particle"] = py::array_t<int>(particle.size(), particle.data());
  d["force_on_particle_N"] = from_vec3(force);
  d["tangential_force_on_particle_N"] = from_vec3(ft);
  d["normal_force_N"] = py::array_t<double>(fn.size(), fn.data());
  d["sliding"] = py::array_t<int>(sliding.size(), sliding.data());
  return d;
}

}  // namespace ee_py
