// Spatial reordering of the particle slots (Options::reorder): the slots are sorted along a
// Morton (Z-order) curve of the fractional positions at a neighbour rebuild, carrying every
// per-particle array, the pair list with its history, and the wall contact list. Particles
// keep their ids (Particles::id), which fix pair orientation and summation order, so the
// forces on each particle are bitwise the same in any slot order.
#pragma once
#include <vector>

#include "cell_kinematics.hpp"
#include "neighbor_search.hpp"
#include "scene.hpp"
#include "walls.hpp"

namespace ee {

// new slot k takes old slot order[k]: Morton order of the wrapped fractional positions at
// 2^10 cells per axis, ties broken by id (so it is a function of the positions only).
std::vector<int> morton_order(const PeriodicCell& cell, const Particles& P);

// Applies order to the particles, the old pair list (remapped, re-sorted by (i, j) slot; the
// orientation, which follows id, is unchanged) and the wall contact list (kept sorted by
// (wall, id)). The neighbour search's displacement references are reset by the next build.
void permute_particles(const std::vector<int>& order, Particles& P, PairList& pairs, WallContactList& walls);

}  // namespace ee
