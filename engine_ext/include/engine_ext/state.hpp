// The exact state of a Simulation, as named typed arrays: what a checkpoint holds so that a
// resumed or branched run repeats the uninterrupted one bit for bit (particles, cell and its
// affine frame, pair list and history, walls with their controllers and contact history,
// the cell controller, gravity, neighbour-rebuild references, accumulators, energy totals,
// time and step count). The material and the solver options are the Simulation's own: a
// branch may change them (gravity excepted, which is scene physics and is restored).
// Python stores the map (engine_ext.state_io); this file is the one place that defines it.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "types.hpp"

namespace ee {

class Simulation;

constexpr int kStateVersion = 2;

// One entry: doubles or integers with a shape (row-major). Scalars have an empty shape.
struct StateArray {
  bool integer = false;
  std::vector<long> shape;
  std::vector<double> f;
  std::vector<std::int64_t> i;
  size_t size() const { return integer ? i.size() : f.size(); }
};
using StateMap = std::map<std::string, StateArray>;

StateMap save_state(const Simulation& sim);

// Restores a map from save_state (version 2) or from version 1 (periodic scenes, no walls:
// the Simulation's controller and gravity are kept). Everything is read and checked before
// anything changes: a bad map throws InputError naming the entry, and the Simulation is left
// as it was.
void load_state(Simulation& sim, const StateMap& state);

}  // namespace ee
