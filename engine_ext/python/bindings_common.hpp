// What the binding files of engine_ext._core share: the includes, the array type, and the
// helpers that carry arrays and dicts across (defined in bindings_arrays.cpp).
#pragma once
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

namespace ee_py {

namespace py = pybind11;
using namespace ee;

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::vector<Vec3> to_vec3(const Array& a, const char* name);
Array from_vec3(const std::vector<Vec3>& v);
void set_vec3(std::vector<Vec3>& dst, const Array& a, const char* name);
void set_user_vec3(const Simulation& s, std::vector<Vec3>& dst, const Array& a, const char* name);
py::dict contact_arrays(const Simulation& s);
py::dict state_to_dict(const StateMap& m);
StateMap state_from_dict(const py::dict& d);
py::dict wall_dict(const WallState& w);
py::dict wall_contact_arrays(const Simulation& s);

// Per-particle arrays cross the boundary in the user's order (particle id), whatever the slot
// order inside (Options::reorder).
template <class T>
std::vector<T> to_user(const Simulation& s, const std::vector<T>& a) {
  std::vector<T> b(a.size());
  for (size_t k = 0; k < a.size(); ++k) b[s.P.id[k]] = a[k];
  return b;
}

// The areas of the module, one file each: the scene's value types (bindings_scene.cpp) and the
// simulation (bindings_simulation.cpp); the free functions are in bindings.cpp.
void bind_scene(py::module_& m);
void bind_simulation(py::module_& m);

}  // namespace ee_py
