// pybind11 module engine_ext._core: a thin binding of the C++ engine. Arrays cross as
// numpy float64 copies; the Python package adds the YADE bridge and conveniences. This file:
// the module and its free functions; the other areas are in bindings_scene.cpp,
// bindings_simulation.cpp and bindings_arrays.cpp.
#include "bindings_common.hpp"

using namespace ee_py;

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

  bind_scene(m);
  bind_simulation(m);
}
