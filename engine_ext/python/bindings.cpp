// pybind11 module engine_ext._core: a thin binding of the C++ engine. Arrays cross as
// numpy float64 copies; the Python package adds the YADE bridge and conveniences.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "engine_ext/cell_kinematics.hpp"
#include "engine_ext/contact_law.hpp"
#include "engine_ext/controllers.hpp"
#include "engine_ext/measures.hpp"
#include "engine_ext/mixing.hpp"
#include "engine_ext/restitution.hpp"
#include "engine_ext/simulation.hpp"
#include "engine_ext/state.hpp"
#include "engine_ext/timestep.hpp"
#include "engine_ext/voronoi_measures.hpp"
#include "engine_ext/walls.hpp"

namespace py = pybind11;
using namespace ee;

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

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

// Per-particle arrays cross the boundary in the user's order (particle id), whatever the slot
// order inside (Options::reorder).
template <class T>
std::vector<T> to_user(const Simulation& s, const std::vector<T>& a) {
  std::vector<T> b(a.size());
  for (size_t k = 0; k < a.size(); ++k) b[s.P.id[k]] = a[k];
  return b;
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

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "engine_ext C++ core: thesis contact law on periodic cells (see engine_ext/README)";
#if defined(__clang__)
  m.attr("compiler") = "clang++ " __clang_version__;  // the bench records which build it timed
#elif defined(__GNUC__)
  m.attr("compiler") = "g++ " __VERSION__;
#else
  m.attr("compiler") = "unknown";
#endif
  // The pair loop's instruction sets this CPU runs (slowest first), and the one a kernel_isa means.
  m.attr("kernel_isas") = kernel_isas_available();
  m.def("kernel_isa_used", [](const std::string& name) { return std::string(kernel_isa_name(kernel_isa_of(name))); },
        py::arg("kernel_isa") = "auto");
  // A build whose OpenMP pragmas were not compiled (clang++ -fopenmp=libgomp does that, silently)
  // runs every thread count on one thread and still passes the thread-count bitwise tests; this
  // lets a test see the team a parallel region of this module really gets.
  m.def("openmp_team_size", [](int n) {
    require(n >= 1, "threads", n, "an integer >= 1");
    int got = 1;
#ifdef _OPENMP
#pragma omp parallel num_threads(n)
    {
#pragma omp single
      got = omp_get_num_threads();
    }
#else
    (void)n;
#endif
    return got;
  }, py::arg("threads"), "Threads that a parallel region of this module gets when it asks for `threads`.");
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<InstabilityError>(m, "InstabilityError", PyExc_RuntimeError);

  m.def("restitution_from_damping_ratio", &restitution_from_damping_ratio, py::arg("eta"));
  m.def("damping_ratio_from_restitution", &damping_ratio_from_restitution, py::arg("epsilon"));
  m.def("matrix_exponential", &matrix_exponential);
  m.def("min_stable_steps_per_cycle", &min_stable_steps_per_cycle, py::arg("eta"),
        "Smallest stable N of Eq. 3.23 for a contact with damping ratio eta (explicit dashpot).");
  // The engine's own mixing and time step, for the layers that write peers' decks and estimate
  // runs (studies.interop, studies.cluster): one derivation, not two. verify/ re-derives them.
  auto constants_dict = [](const ContactConstants& c) {
    py::dict d;
    d["kn_N_per_m"] = c.kn;
    d["cn_N_s_per_m"] = c.cn;
    d["kt_N_per_m"] = c.kt;
    d["mu_static"] = c.mu_static;
    d["mu_dynamic"] = c.mu_dynamic;
    d["mu_rolling"] = c.mu_rolling;
    d["no_slip"] = c.no_slip;
    d["no_roll"] = c.no_roll;
    return d;
  };
  m.def("mix_pair", [constants_dict](const Material& mat, double radius_i_m, double mass_i_kg, double radius_j_m,
                                     double mass_j_kg) {
        mat.validate();
        return constants_dict(mix_pair(mat, mat.damping_ratio(), radius_i_m, mass_i_kg, radius_j_m, mass_j_kg));
      }, py::arg("material"), py::arg("radius_i_m"), py::arg("mass_i_kg"), py::arg("radius_j_m"), py::arg("mass_j_kg"),
      "The constants of a particle pair as the engine mixes them (Eq. 3.7-3.11): k_n, c_n, k_t, friction.");
  m.def("mix_wall", [constants_dict](const Material& mat, double radius_m, double mass_kg, double wall_young_Pa,
                                     double wall_mu, double wall_mu_rolling, bool no_slip, bool no_roll) {
        mat.validate();
        return constants_dict(mix_wall(mat, mat.damping_ratio(), radius_m, mass_kg, wall_young_Pa, wall_mu,
                                       wall_mu_rolling, no_slip, no_roll));
      }, py::arg("material"), py::arg("radius_m"), py::arg("mass_kg"), py::arg("wall_young_Pa"), py::arg("wall_mu") = 0.0,
      py::arg("wall_mu_rolling") = 0.0, py::arg("no_slip") = false, py::arg("no_roll") = false,
      "The constants of a particle-wall contact as the engine mixes them (Eq. 3.9-3.11).");
  m.def("critical_timestep", [](const std::vector<double>& radii_m, const Material& mat,
                                const std::vector<double>& wall_young_Pa, double steps_per_cycle_N) {
        mat.validate();
        const TimestepRecord t = critical_timestep(radii_m, mat, wall_young_Pa, steps_per_cycle_N);
        py::dict d;
        d["dt_s"] = t.dt_s;
        d["steps_per_cycle_N"] = t.steps_per_cycle_N;
        d["min_mass_over_stiffness_s2"] = t.min_mass_over_stiffness_s2;
        d["critical_contact"] = t.critical_contact;
        return d;
      }, py::arg("radii_m"), py::arg("material"), py::arg("wall_young_Pa") = std::vector<double>{},
      py::arg("steps_per_cycle_N") = 15.0, "The time step of Eq. 3.23 as a simulation of these radii and walls takes it.");
  m.def("carry_into_frame", &carry_into_frame, py::arg("v"), py::arg("n_old"), py::arg("n_new"), py::arg("twist_angle"));
  m.def("tangential_force", [](const Vec3& carried, const Vec3& slip, double kt, double mus, double mud, double fn, bool was) {
        auto r = tangential_force(carried, slip, kt, mus, mud, fn, was);
        return py::make_tuple(r.force, r.sliding, r.dissipated_J);
      }, py::arg("carried"), py::arg("slip_increment"), py::arg("kt"), py::arg("mu_static"), py::arg("mu_dynamic"),
      py::arg("fn"), py::arg("was_sliding"));
  m.def("rolling_moment", [](const Vec3& carried, const Vec3& rot, double kr, double limit) {
        auto r = rolling_moment(carried, rot, kr, limit);
        return py::make_tuple(r.moment, r.at_limit, r.dissipated_J);
      }, py::arg("carried"), py::arg("rel_rotation"), py::arg("kr"), py::arg("limit_Nm"));
  m.def("equivalent_strain_increment", &equivalent_strain_increment);

  py::class_<Material>(m, "Material")
      .def(py::init<>())
      .def_readwrite("density_kg_m3", &Material::density_kg_m3)
      .def_readwrite("young_Pa", &Material::young_Pa)
      .def_readwrite("restitution", &Material::restitution)
      .def_readwrite("stiffness_ratio", &Material::stiffness_ratio)
      .def_readwrite("mu_static", &Material::mu_static)
      .def_readwrite("mu_dynamic", &Material::mu_dynamic)
      .def_readwrite("mu_rolling", &Material::mu_rolling)
      .def_readwrite("damping_ratio_override", &Material::damping_ratio_override)
      .def("validate", &Material::validate)
      .def("damping_ratio", &Material::damping_ratio);

  py::enum_<WallShape>(m, "WallShape")
      .value("plane", WallShape::plane)
      .value("cell_face", WallShape::cell_face)
      .value("cylinder", WallShape::cylinder);

  py::class_<Wall>(m, "Wall")
      .def(py::init<>())
      .def_readwrite("shape", &Wall::shape)
      .def_readwrite("point_m", &Wall::point_m)
      .def_readwrite("normal", &Wall::normal)
      .def_readwrite("axis", &Wall::axis)
      .def_readwrite("side", &Wall::side)
      .def_readwrite("radius_m", &Wall::radius_m)
      .def_readwrite("length_m", &Wall::length_m)
      .def_readwrite("young_Pa", &Wall::young_Pa)
      .def_readwrite("mu", &Wall::mu)
      .def_readwrite("mu_rolling", &Wall::mu_rolling)
      .def_readwrite("no_slip", &Wall::no_slip)
      .def_readwrite("no_roll", &Wall::no_roll)
      .def_readwrite("velocity_m_per_s", &Wall::velocity_m_per_s)
      .def_readwrite("area_m2", &Wall::area_m2)
      .def("validate", [](const Wall& w) { w.validate("wall"); });

  py::class_<Options>(m, "Options")
      .def(py::init<>())
      .def_readwrite("rolling", &Options::rolling)
      .def_readwrite("twisting", &Options::twisting)
      .def_readwrite("energy", &Options::energy)
      .def_readwrite("gravity_m_per_s2", &Options::gravity_m_per_s2)
      .def_readwrite("local_damping", &Options::local_damping)
      .def_readwrite("skin_fraction", &Options::skin_fraction)
      .def_readwrite("max_overlap_ratio", &Options::max_overlap_ratio)
      .def_readwrite("threads", &Options::threads)
      .def_readwrite("reorder", &Options::reorder)
      .def_readwrite("kernel_isa", &Options::kernel_isa)
      .def_readwrite("refuse_unstable_damping", &Options::refuse_unstable_damping);

  py::class_<StrainComponent>(m, "StrainComponent")
      .def(py::init<>())
      .def(py::init([](double a, double ph, bool lin) { return StrainComponent{a, ph, lin}; }),
           py::arg("amplitude"), py::arg("phase_rad") = 0.0, py::arg("linear") = false)
      .def_readwrite("amplitude", &StrainComponent::amplitude)
      .def_readwrite("phase_rad", &StrainComponent::phase_rad)
      .def_readwrite("linear", &StrainComponent::linear);

  py::class_<StrainPath>(m, "StrainPath")
      .def(py::init<>())
      .def_readwrite("pure_shear", &StrainPath::pure_shear)
      .def_readwrite("gxy", &StrainPath::gxy)
      .def_readwrite("gyz", &StrainPath::gyz)
      .def_readwrite("gzx", &StrainPath::gzx)
      .def_readwrite("frequency_hz", &StrainPath::frequency_hz)
      .def_readwrite("ramp_cycles", &StrainPath::ramp_cycles)
      .def_readwrite("start_time_s", &StrainPath::start_time_s)
      .def_readwrite("liquefaction_p_Pa", &StrainPath::liquefaction_p_Pa)
      .def_readwrite("max_cycles", &StrainPath::max_cycles)
      .def_readwrite("max_time_s", &StrainPath::max_time_s)
      .def_readwrite("max_abs_shear", &StrainPath::max_abs_shear)
      .def("deformation_gradient", &StrainPath::deformation_gradient)
      .def("validate", &StrainPath::validate);

  py::class_<StressServo>(m, "StressServo")
      .def(py::init<>())
      .def_property("servo_axes",
                    [](const StressServo& s) { return py::make_tuple(s.servo_axes[0], s.servo_axes[1], s.servo_axes[2]); },
                    [](StressServo& s, std::array<bool, 3> a) { for (int k = 0; k < 3; ++k) s.servo_axes[k] = a[k]; })
      .def_readwrite("on_mean_stress", &StressServo::on_mean_stress)
      .def_readwrite("target_Pa", &StressServo::target_Pa)
      .def_readwrite("max_strain_rate_per_s", &StressServo::max_strain_rate_per_s)
      .def_readwrite("relaxation_steps", &StressServo::relaxation_steps)
      .def_readwrite("stress_tolerance", &StressServo::stress_tolerance)
      .def_readwrite("unbalanced_tolerance", &StressServo::unbalanced_tolerance)
      .def_readwrite("hold_steps", &StressServo::hold_steps)
      .def("validate", &StressServo::validate);

  py::class_<Simulation>(m, "Simulation")
      .def(py::init([](const Array& x, const std::vector<double>& r, const Mat3& H, std::array<bool, 3> periodic,
                       const Material& mat, const Options& opt, const std::vector<Wall>& walls, double N, double dt) {
             return new Simulation(to_vec3(x, "positions_m"), r, H, periodic, mat, opt, walls, N, dt);
           }),
           py::arg("positions_m"), py::arg("radii_m"), py::arg("cell_H_m"), py::arg("periodic") = std::array<bool, 3>{true, true, true},
           py::arg("material") = Material(), py::arg("options") = Options(), py::arg("walls") = std::vector<Wall>(),
           py::arg("steps_per_cycle_N") = 15.0, py::arg("dt_s") = -1.0)
      .def("step", &Simulation::step)
      .def("run", [](Simulation& s, long n) {
             RunResult r;
             {
               py::gil_scoped_release release;
               r = s.run(n);
             }
             const std::string w = s.take_warning();
             if (!w.empty() && PyErr_WarnEx(PyExc_RuntimeWarning, w.c_str(), 1) < 0) throw py::error_already_set();
             return py::make_tuple(r.steps, to_string(r.stop));
           }, py::arg("n_steps"), "Advance n steps (or until a stop rule); returns (steps, stop_reason).")
      .def_property("positions_m", [](const Simulation& s) { return from_vec3(to_user(s, s.P.x)); },
                    [](Simulation& s, const Array& a) { set_user_vec3(s, s.P.x, a, "positions_m"); s.rebuild_neighbors(); })
      .def_property("velocities_m_per_s", [](const Simulation& s) { return from_vec3(to_user(s, s.P.v)); },
                    [](Simulation& s, const Array& a) { set_user_vec3(s, s.P.v, a, "velocities_m_per_s"); },
                    "Fluctuating velocity v - L x (m/s), at the half step.")
      .def_property("spins_rad_per_s", [](const Simulation& s) { return from_vec3(to_user(s, s.P.w)); },
                    [](Simulation& s, const Array& a) { set_user_vec3(s, s.P.w, a, "spins_rad_per_s"); })
      .def_property_readonly("forces_N", [](const Simulation& s) { return from_vec3(to_user(s, s.P.force)); })
      .def_property_readonly("torques_Nm", [](const Simulation& s) { return from_vec3(to_user(s, s.P.torque)); })
      .def_property_readonly("radii_m", [](const Simulation& s) { return to_user(s, s.P.radius_m); })
      .def_property_readonly("masses_kg", [](const Simulation& s) { return to_user(s, s.P.mass_kg); })
      .def_property_readonly("cell_H_m", [](const Simulation& s) { return s.cell.H(); })
      .def_property_readonly("velocity_gradient_per_s", [](const Simulation& s) { return s.cell.velocity_gradient(); })
      .def_property_readonly("step_map", [](const Simulation& s) { return s.cell.step_map(); })
      .def_property_readonly("volume_m3", &Simulation::volume_m3)
      .def_property_readonly("n_particles", [](const Simulation& s) { return s.P.size(); })
      .def_property_readonly("n_pairs", [](const Simulation& s) { return s.pairs.size(); })
      .def_property_readonly("neighbor_rebuilds", [](const Simulation& s) { return s.neighbors.rebuilds; })
      .def_property_readonly("time_s", [](const Simulation& s) { return s.time_s; })
      .def_property_readonly("step_count", [](const Simulation& s) { return s.step_count; })
      .def_property_readonly("damping_ratio", [](const Simulation& s) { return s.damping_ratio; })
      .def_property("dt_s", [](const Simulation& s) { return s.dt_s; }, &Simulation::set_timestep)
      .def_property_readonly("timestep_record", [](const Simulation& s) {
        py::dict d;
        d["dt_s"] = s.timestep.dt_s;  // Eq. 3.23 value; dt_used_s is what the run uses
        d["steps_per_cycle_N"] = s.timestep.steps_per_cycle_N;
        d["min_mass_over_stiffness_s2"] = s.timestep.min_mass_over_stiffness_s2;
        d["critical_contact"] = s.timestep.critical_contact;
        d["formula"] = "dt = pi/(2N) sqrt(min m*/k_n) (thesis Eq. 3.23)";
        d["dt_used_s"] = s.dt_s;
        return d;
      })
      .def_property("material", [](const Simulation& s) { return s.material; }, &Simulation::set_material)
      .def_property("options", [](const Simulation& s) { return s.options; },
                    [](Simulation& s, const Options& o) {
                      require(o.threads >= 1, "threads", o.threads, "[1, 256]");
                      kernel_isa_of(o.kernel_isa);  // checks it
                      s.options = o;
                    })
      .def("set_velocity_gradient", &Simulation::set_velocity_gradient, py::arg("L_per_s"))
      .def("set_strain_path", [](Simulation& s, StrainPath p) {
             p.validate();
             if (p.start_time_s < 0) p.start_time_s = s.time_s;  // the path starts now
             s.controller = p;
           })
      .def("get_state", [](const Simulation& s) { return state_to_dict(save_state(s)); },
           "Exact state (dict of numbers and arrays; engine_ext.state_io stores it): set_state of it on a "
           "Simulation of the same scene continues bit for bit.")
      .def("set_state", [](Simulation& s, const py::dict& d) { load_state(s, state_from_dict(d)); }, py::arg("state"),
           "Restores get_state() output (version 1 or 2), checked whole before anything changes. The material "
           "and solver options stay this Simulation's; gravity, walls and controllers come from the state.")
      .def("set_stress_servo", [](Simulation& s, StressServo c) { c.validate(); s.controller = c; })
      .def("set_gravity", &Simulation::set_gravity, py::arg("gravity_m_per_s2"))
      .def_property_readonly("gravity_m_per_s2", [](const Simulation& s) { return s.options.gravity_m_per_s2; })
      .def_property_readonly("n_walls", [](const Simulation& s) { return s.walls.size(); })
      .def_property_readonly("periodic", [](const Simulation& s) {
             return py::make_tuple(s.cell.periodic()[0], s.cell.periodic()[1], s.cell.periodic()[2]);
           })
      .def("walls", [](const Simulation& s) { py::list l; for (const auto& w : s.walls) l.append(wall_dict(w)); return l; },
           "Each wall: shape, geometry, law, velocity of the coming step, controller, force on it (N).")
      .def("set_wall_velocity", [](Simulation& s, size_t k, const Vec3& v) { s.set_wall_control(k, WallVelocity{v}); },
           py::arg("k"), py::arg("velocity_m_per_s"))
      .def("hold_wall", [](Simulation& s, size_t k) { s.set_wall_control(k, WallHold{}); }, py::arg("k"),
           "The wall stays where it is (two held walls: constant volume while another wall shears).")
      .def("set_wall_program", [](Simulation& s, size_t k, const Vec3& direction, double rate_m_per_s, double amplitude_m,
                                  double frequency_hz, double phase_rad, double ramp_cycles, double start_time_s) {
             WallProgram g;
             g.direction = direction; g.rate_m_per_s = rate_m_per_s; g.amplitude_m = amplitude_m;
             g.frequency_hz = frequency_hz; g.phase_rad = phase_rad; g.ramp_cycles = ramp_cycles;
             g.start_time_s = start_time_s;
             s.set_wall_control(k, g);
           }, py::arg("k"), py::arg("direction"), py::arg("rate_m_per_s") = 0.0, py::arg("amplitude_m") = 0.0,
           py::arg("frequency_hz") = 1.0, py::arg("phase_rad") = 0.0, py::arg("ramp_cycles") = 0.0,
           py::arg("start_time_s") = -1.0,
           "Displacement u(t) = rate tau + amplitude ramp sin(2 pi f tau + phase) along direction from where the "
           "wall is now (tau = t - start); positions are exact, not summed.")
      .def("set_wall_servo", [](Simulation& s, size_t k, double target_Pa, double max_speed_m_per_s,
                                double relaxation_steps, double stress_tolerance, double unbalanced_tolerance,
                                long hold_steps) {
             WallServo v;
             v.target_Pa = target_Pa; v.max_speed_m_per_s = max_speed_m_per_s; v.relaxation_steps = relaxation_steps;
             v.stress_tolerance = stress_tolerance; v.unbalanced_tolerance = unbalanced_tolerance;
             v.hold_steps = hold_steps;
             s.set_wall_control(k, v);
           }, py::arg("k"), py::arg("target_Pa"), py::arg("max_speed_m_per_s") = 0.01,
           py::arg("relaxation_steps") = 2000.0, py::arg("stress_tolerance") = 1e-3,
           py::arg("unbalanced_tolerance") = 0.01, py::arg("hold_steps") = 200,
           "Moves the wall along its normal to a compression-positive normal stress target (Pa), at a capped speed.")
      .def("set_wall_law", &Simulation::set_wall_law, py::arg("k"), py::arg("young_Pa"), py::arg("mu"),
           py::arg("mu_rolling"), py::arg("no_slip"), py::arg("no_roll"))
      .def("wall_points_m", [](const Simulation& s) { std::vector<Vec3> p; for (auto& w : s.walls) p.push_back(w.wall.point_m); return p; })
      .def("wall_positions_m", [](const Simulation& s) {
             std::vector<double> z;
             for (auto& w : s.walls) {  // along the normal turned towards + on its main axis: a horizontal wall's height
               int a = 0;
               w.wall.normal.cwiseAbs().maxCoeff(&a);
               z.push_back(w.wall.point_m.dot(w.wall.normal[a] < 0 ? Vec3(-w.wall.normal) : w.wall.normal));
             }
             return z;
           }, "Each plane wall's position along its normal (m), the normal turned towards + on its main axis: "
              "a horizontal wall's height.")
      .def("wall_forces_N", [](const Simulation& s) { std::vector<Vec3> f; for (auto& w : s.walls) f.push_back(w.force_on_wall_N); return f; })
      .def("wall_stresses", [](const Simulation& s) {
             py::list l;
             for (const auto& w : wall_stresses(s)) {
               py::dict d;
               d["normal_stress_Pa"] = w.normal_stress_Pa; d["area_m2"] = w.area_m2; d["force_on_wall_N"] = w.force_on_wall_N;
               l.append(d);
             }
             return l;
           }, "Per wall: compression-positive normal stress F_n/A (Pa; NaN without an area), area, force on it.")
      .def("boundary_stress_Pa", [](const Simulation& s) { return boundary_stress(s); },
           "Wall-force stress of a closed box: -(1/V) sum f (x) x_contact over wall contacts, compression-positive.")
      .def("region_stress", [](const Simulation& s, const Vec3& lo, const Vec3& hi, bool fractional) {
             const RegionStress r = region_stress(s, Region{lo, hi, fractional});
             py::dict d;
             d["stress_Pa"] = r.stress_Pa; d["volume_m3"] = r.volume_m3; d["n_particles"] = r.n_particles;
             return d;
           }, py::arg("lo"), py::arg("hi"), py::arg("fractional") = true,
           "Love-Weber stress (compression-positive) of the particles with centres in the box [lo, hi) "
           "(fractional cell coordinates by default, else m), over the region's volume.")
      .def("wall_contacts", &wall_contact_arrays, "Force-carrying particle-wall contacts as arrays.")
      .def("stress_Pa", [](const Simulation& s) { return s.stress_Pa; }, "Love-Weber stress, compression-positive (Pa).")
      .def("rebuild_neighbors", &Simulation::rebuild_neighbors)
      .def("unbalanced_force_ratio", [](const Simulation& s) { return unbalanced_force_ratio(s); })
      .def("affine_stiffness_Pa", [](const Simulation& s) { return affine_stiffness(s); })
      .def("contact_stats", [](const Simulation& s) {
        const ContactStats c = contact_stats(s);
        py::dict d;
        d["n_particles"] = c.n_particles; d["n_contacts"] = c.n_contacts; d["n0"] = c.n0; d["n1"] = c.n1;
        d["Z"] = c.Z; d["Zm"] = c.Zm; d["sliding_fraction"] = c.sliding_fraction;
        d["rolling_limit_fraction"] = c.rolling_limit_fraction; d["fabric"] = c.fabric;
        d["mean_overlap_ratio"] = c.mean_overlap_ratio; d["max_overlap_ratio"] = c.max_overlap_ratio;
        d["mean_normal_force_N"] = c.mean_normal_force_N;
        d["contacts_per_particle"] = to_user(s, c.contacts_per_particle);
        return d;
      })
      .def("contacts", &contact_arrays, "Force-carrying contacts as arrays (forces on particle i).")
      .def("energy", [](const Simulation& s) {
        const EnergyState e = energy_state(s);
        py::dict d;
        d["kinetic_J"] = e.kinetic_J; d["elastic_J"] = e.elastic_J;
        d["elastic_normal_J"] = e.elastic_normal_J; d["elastic_tangential_J"] = e.elastic_tangential_J;
        d["elastic_rolling_J"] = e.elastic_rolling_J;
        d["dissipated_normal_J"] = s.energy.dissipated_normal_J;
        d["dissipated_sliding_J"] = s.energy.dissipated_sliding_J;
        d["dissipated_rolling_J"] = s.energy.dissipated_rolling_J;
        d["dissipated_numerical_J"] = s.energy.dissipated_numerical_J;
        d["boundary_work_J"] = s.energy.boundary_work_J;
        d["gravity_work_J"] = s.energy.gravity_work_J;
        return d;
      })
      .def("accumulators", [](const Simulation& s) {
        py::dict d;
        d["eqv_strain"] = s.accumulator.eqv_strain;
        d["work_per_volume_Pa"] = s.accumulator.work_per_volume_Pa;
        d["strain"] = s.accumulator.strain;
        return d;
      }, "Accumulated equivalent strain (Eq. 4.18), W = int sigma':d eps (Pa), small-strain sum; compression-positive.")
      .def("centroid_distances_m", [](const Simulation& s) { return to_user(s, centroid_distances(s)); },
           "|P - O| per particle, O the centroid of its periodic radical Voronoi cell (Voro++).")
      .def_property_readonly("bytes", &Simulation::bytes)
      .def("phase_times_s", [](const Simulation& s) {
        const PhaseTimes& t = s.phase_times;
        py::dict d;
        d["pairs"] = t.pairs_s; d["gather"] = t.gather_s; d["walls"] = t.walls_s; d["control"] = t.control_s;
        d["integrate"] = t.integrate_s; d["rebuild"] = t.rebuild_s;
        return d;
      }, "Wall time (s) spent in each phase of the steps run so far (pairs, gather, walls, control, "
         "integrate, rebuild: the cell advance, the rebuild test and rebuilds).");
}
