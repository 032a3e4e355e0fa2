// engine_ext._core: the Simulation class (run, state, measures, walls, controllers).
#include "bindings_common.hpp"

namespace ee_py {

void bind_simulation(py::module_& m) {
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

}  // namespace ee_py
