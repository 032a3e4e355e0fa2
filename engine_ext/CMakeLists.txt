find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
find_library(VORO_LIB NAMES voro++ REQUIRED)
find_path(VORO_INCLUDE voro++/voro++.hh REQUIRED)

add_library(engine_ext_core STATIC
  src/restitution.cpp
  src/cell_kinematics.cpp
  src/scene.cpp
  src/neighbor_search.cpp
  src/pair_loop.cpp
  src/mixing.cpp
  src/pair_loop_lanes.cpp
  src/integrator.cpp
  src/controllers.cpp
  src/timestep.cpp
  src/measures.cpp
  src/simulation.cpp
  src/walls.cpp
  src/state.cpp
  src/voronoi_measures.cpp
  src/reorder.cpp)
target_include_directories(engine_ext_core PUBLIC include ${VORO_INCLUDE})
target_link_libraries(engine_ext_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX ${VORO_LIB})
target_compile_options(engine_ext_core PRIVATE -Wall -Wextra)
# psabi: the 32-byte lane types of lanes.hpp cross no ABI boundary (all inline), in any file that includes it.
target_compile_options(engine_ext_core PUBLIC -Wno-psabi)

# Python module, laid out with the pure-Python package in build/python/engine_ext.
# NO_EXTRAS: keep symbols (no strip) so perf and callgrind can attribute time.
pybind11_add_module(_core NO_EXTRAS python/bindings.cpp python/bindings_arrays.cpp python/bindings_scene.cpp
                    python/bindings_simulation.cpp)
target_link_libraries(_core PRIVATE engine_ext_core)
set(EE_PY_DIR ${CMAKE_BINARY_DIR}/python/engine_ext)
set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${EE_PY_DIR})
file(GLOB EE_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/engine_ext/*.py)
add_custom_target(engine_ext_python ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${EE_PY_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${EE_PY_SOURCES} ${EE_PY_DIR}
  DEPENDS ${EE_PY_SOURCES}
  COMMENT "Copying the engine_ext Python package")

# C++ unit tests (ctest).
find_package(GTest)
if(GTest_FOUND)
  add_executable(engine_ext_tests tests/test_contact_law.cpp tests/test_cell.cpp tests/test_simulation.cpp
                                  tests/test_walls.cpp)
  target_link_libraries(engine_ext_tests PRIVATE engine_ext_core GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(engine_ext_tests)
endif()
