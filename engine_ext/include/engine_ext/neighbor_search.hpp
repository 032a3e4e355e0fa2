// Neighbour search: a cell list in fractional coordinates (valid for any skew) feeding a
// Verlet pair list with a skin, rebuilt on a displacement criterion. Contact history
// lives in the pair list and is carried across rebuilds by pair identity (i, j).
#pragma once
#include <vector>

#include "cell_kinematics.hpp"
#include "contact_law.hpp"
#include "scene.hpp"

namespace ee {

using Image = Eigen::Matrix<signed char, 3, 1>;

struct PairList {
  // Identity and image: the pair is i and the image of j shifted by H * image.
  std::vector<int> i, j;
  std::vector<Image> image;
  // Per-pair constants cached from mix_pair (mixing.hpp: mix_pairs): k_n (N/m), c_n (N s/m).
  std::vector<double> kn, cn;
  std::vector<ContactHistory> history;
  // Force on i of each pair at the last evaluation (zero while it does not touch): the energy
  // bookkeeping's previous force, and what contacts() and the measures report. Always held.
  std::vector<Vec3> force_on_i;
  // The torques of the last evaluation, on i and on j, kept together (a gather entry reads
  // both). Held only while the gather sums the pairs (prepare_gather); a pair loop that adds
  // its pairs to the particles as it goes (ForceSink) needs neither them nor the gather lists,
  // which saves 56 of a pair's 179 bytes (docs/performance_history.md, "Memory").
  struct Torques {
    Vec3 on_i = Vec3::Zero(), on_j = Vec3::Zero();
  };
  std::vector<Torques> torques;
  // Gather lists (CSR): for particle p, entries [offset[p], offset[p+1]) hold 2*pair+role,
  // role 0 when p is the pair's i, 1 when it is j. Ordered by the partner's id (deterministic).
  // Empty until prepare_gather builds them.
  std::vector<int> gather_offset, gather_entry;
  // True when that order is pair order for every particle (slots in id order): a pair loop
  // that adds each pair to its particles as it goes then sums them in the gather's order. Set
  // at every build (check_pair_order), whether or not the lists are built.
  bool gather_in_pair_order = false;

  size_t size() const { return i.size(); }
  size_t bytes() const;
};

struct NeighborSearch {
  double skin_m = 0.0;
  double cutoff_m = 0.0;              // 2 r_max + skin
  std::vector<Vec3> x_at_build;
  Mat3 H_at_build_inv = Mat3::Identity();  // inverse of the cell's affine frame at the build
  Mat3 cell_H_at_build = Mat3::Identity(); // the cell at the build (cell-face walls)
  long rebuilds = 0;

  // Builds the pair list (identity, image, surviving history; no constants: mix_pairs sets
  // them) for positions x already wrapped into the cell.
  void build(const PeriodicCell& cell, const Particles& P, PairList& pairs);

  // True if some pair, or some particle and wall, may have come within contact distance since
  // the last build: particles moved at most max_fluct_disp_m off the affine field, walls at
  // most max_wall_drift_m.
  bool needs_rebuild(const PeriodicCell& cell, double max_fluct_disp_m, double max_wall_drift_m) const;

  size_t bytes() const { return x_at_build.capacity() * sizeof(Vec3); }
};

// (Re)builds the per-particle gather lists of a pair list (id: the particles' ids by slot), and
// sets gather_in_pair_order (check_pair_order).
void build_gather_lists(PairList& pairs, const std::vector<int>& id);

// Sets pairs.gather_in_pair_order: whether each particle meets its partners in pair order by
// ascending id (the gather lists' order), without building the lists.
void check_pair_order(PairList& pairs, const std::vector<int>& id);

// Before a step whose gather sums the pairs: the lists (if not built since the last rebuild)
// and zero torques (if not held; a pair that does not touch keeps zero torques).
void prepare_gather(PairList& pairs, const std::vector<int>& id);
// Before a step with a force sink: frees the torques and the lists.
void release_gather(PairList& pairs);

// Wraps positions into the cell along periodic axes (fractional coordinates in [0, 1)).
void wrap_positions(const PeriodicCell& cell, std::vector<Vec3>& x);

}  // namespace ee
