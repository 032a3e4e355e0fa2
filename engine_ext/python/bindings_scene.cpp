// engine_ext._core: the scene's value types (material, walls, options, strain paths, servos).
#include "bindings_common.hpp"

namespace ee_py {

void bind_scene(py::module_& m) {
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
}

}  // namespace ee_py
