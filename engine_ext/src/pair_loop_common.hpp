// What the two pair loops share (private to engine_ext/src): the one-contact loop of
// pair_loop.cpp and the lane loop of pair_loop_lanes.cpp build a pair's geometry, close a pair that
// stopped touching, and add a touching pair's stress in the same way, so both give the same bits.
#pragma once
#include <algorithm>
#include <cmath>

#include "engine_ext/contact_kernel.hpp"
#include "engine_ext/pair_loop.hpp"
#include "engine_ext/mixing.hpp"

namespace ee::pair_loop {

// How far ahead the pair loops fetch particle j's data, in pairs, and from which list size on
// (the gather's look-ahead: pair_loop.cpp). Measured on the bench case: 1.12x at 16,000
// particles (66k pairs) and 1.22x at 64,000, nothing at 8000 (33k pairs), 0.97x at 2000, where
// everything is in cache already (docs/performance_history.md, "Prefetching").
constexpr long kPairAhead = 8;
constexpr size_t kPrefetchFromPairs = 50000;

// The branch vector one step ago: l - dt dv, mapped back through the exact affine step of the
// cell (identity when the cell did not deform).
struct Affine {
  const Mat3& Einv;
  bool on;
  explicit Affine(const PeriodicCell& cell) : Einv(cell.particle_map_inv()), on(!Einv.isIdentity(0.0)) {}
  Vec3 old_branch(const Vec3& l, const Vec3& dv, double dt) const {
    return on ? Vec3(Einv * (l - dt * dv)) : Vec3(l - dt * dv);
  }
};

template <bool ENERGY>
inline void add_energy(StepSums& sums, const ContactResult& r) {
  if constexpr (ENERGY) {
    sums.dissipated_normal_J += r.dissipated_normal_J;
    sums.dissipated_sliding_J += r.dissipated_sliding_J;
    sums.dissipated_rolling_J += r.dissipated_rolling_J;
    sums.boundary_work_J += r.boundary_work_J;
  }
}

// Geometry of a touching pair (the Ig2 step), in lanes (R). The kernel asks for each quantity
// where it needs it; what is not needed for the overlap is computed then (see ContactGeometry).
template <class R>
struct PairGeometry {
  const V3<R>& n_;
  const V3<R>& l_;
  const V3<R>& l_old_;
  const V3<R>& dv_;
  const V3<R>& w1_;
  const V3<R>& w2_;
  R overlap_, overlap_prev_, lever1_, lever2_, dist_old_;
  double dt_;

  const V3<R>& n() const { return n_; }
  V3<R> n_old() const { return l_old_ / dist_old_; }
  V3<R> dl_m() const { return l_ - l_old_; }
  V3<R> imposed_dl_m() const { return l_ - dt_ * dv_ - l_old_; }  // the affine part of dl
  const V3<R>& spin1() const { return w1_; }
  const V3<R>& spin2() const { return w2_; }
  R overlap_m() const { return overlap_; }
  R overlap_prev_m() const { return overlap_prev_; }
  R lever1_m() const { return lever1_; }
  R lever2_m() const { return lever2_; }
  R rolling_radius_m() const { return rolling_radius(lever1_, lever2_); }
};

// The pair's branch vector now (to the image of j) and its squared length.
inline Vec3 branch_vector(const Particles& P, const PairList& pairs, const Mat3& H, long p) {
  const int i = pairs.i[p], j = pairs.j[p];
  const Image& img = pairs.image[p];
  Vec3 l = P.x[j] - P.x[i];
  if (img[0] | img[1] | img[2]) l += H * img.cast<double>();
  return l;
}

// Particle j of a pair a few ahead is anywhere in the arrays (i runs in order): fetch its
// position, velocity and spin now (a hint only).
inline void prefetch_ahead(const Particles& P, const PairList& pairs, long p, long n_pairs) {
  if (p + kPairAhead < n_pairs) {
    const int ja = pairs.j[p + kPairAhead];
    EE_PREFETCH(&P.x[ja]);
    EE_PREFETCH(&P.v[ja]);
    EE_PREFETCH(&P.w[ja]);
  }
}

// A Verlet pair that does not touch: closes its contact if it was one.
template <bool ROLLING, bool ENERGY>
inline void end_pair(const Particles& P, PairList& pairs, const Material& mat, const Affine& aff, double dt, long p,
                     const Vec3& l, double d2, StepSums& sums) {
  ContactHistory& h = pairs.history[p];
  if (!h.active) return;
  const int i = pairs.i[p], j = pairs.j[p];
  const double ri = P.radius_m[i], rj = P.radius_m[j];
  const PairConstants<double> c = cached_pair(pairs.kn[p], pairs.cn[p], mat);
  const ContactResult r = end_contact<ROLLING, ENERGY>(c, h, pairs.force_on_i[p], [&] {
    ContactGeometry g;
    const Vec3 dv = P.v[j] - P.v[i];
    const Vec3 l_old = aff.old_branch(l, dv, dt);
    g.overlap_prev_ = (ri + rj) - l_old.norm();
    g.overlap_ = (ri + rj) - std::sqrt(d2);
    g.rolling_radius_ = rolling_radius(ri, rj);  // the levers at separation
    g.imposed_dl_ = l - dt * dv - l_old;
    return g;
  });
  add_energy<ENERGY>(sums, r);
  // Only a contact that just opened has results to clear: an inactive pair's are zero already
  // (cleared when it opened, or zero from the rebuild), and not writing them saves the memory
  // traffic of the ~40 % of Verlet pairs that do not touch. (Torques are held only for the gather.)
  pairs.force_on_i[p] = Vec3::Zero();
  if (!pairs.torques.empty()) pairs.torques[p] = PairList::Torques();
}

// The walk both pair loops take over the pairs [begin, end), in order: a touching pair goes to
// touch(p, i, j, l, ri, rj, d2), with l its branch vector now and d2 = |l|^2; one that does not
// touch to close(p, l, d2).
template <bool ROLLING, class Touch, class Close>
EE_HOT void walk_pairs_split(const Particles& P, const PairList& pairs, const PeriodicCell& cell, long begin, long end,
                             Touch&& touch, Close&& close) {
  const Mat3& H = cell.H();
  const long n_pairs = static_cast<long>(pairs.size());
  const bool prefetch = pairs.size() >= kPrefetchFromPairs;
  for (long p = begin; p < end; ++p) {
    if (prefetch) prefetch_ahead(P, pairs, p, n_pairs);
    const int i = pairs.i[p], j = pairs.j[p];
    const Vec3 l = branch_vector(P, pairs, H, p);
    const double ri = P.radius_m[i], rj = P.radius_m[j];
    const double d2 = l.squaredNorm();
    if (d2 >= (ri + rj) * (ri + rj)) close(p, l, d2);
    else touch(p, i, j, l, ri, rj, d2);
  }
}

// The walk with a pair that stopped touching closed at once, into sums (end_pair). The lane
// loop with energy on closes them itself, to keep their terms in pair order.
template <bool ROLLING, bool ENERGY, class Touch>
EE_HOT void walk_pairs(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat,
                       const Affine& aff, double dt, long begin, long end, StepSums& sums, Touch&& touch) {
  walk_pairs_split<ROLLING>(P, pairs, cell, begin, end, touch, [&](long p, const Vec3& l, double d2) EE_INLINE_LAMBDA {
    end_pair<ROLLING, ENERGY>(P, pairs, mat, aff, dt, p, l, d2, sums);
  });
}

// The stress and overlap watch of one touching pair, in pair order (the sums are order-exact).
inline void add_pair_sums(StepSums& sums, const Vec3& force1, const Vec3& l, double s, double ri, double rj,
                          double overlap_watch, long p) {
  sums.stress_sum_Nm.noalias() -= force1 * l.transpose();
  // Overlap ratio only for large overlaps (a multiply, not a division, on the common path).
  if (s > overlap_watch * std::min(ri, rj)) {
    const double ratio = s / (2.0 * std::min(ri, rj));
    if (ratio > sums.max_overlap_ratio) {
      sums.max_overlap_ratio = ratio;
      sums.worst = ContactRef{ContactRef::Kind::pair, p};
    }
  }
}

// The lane loop for one chunk of pairs [begin, end), in the instruction set `isa` (avx2: four
// lanes, avx512: eight; pair_loop_lanes.cpp). Not for KernelIsa::sse2.
template <bool ROLLING, bool TWIST, bool ENERGY>
void lane_chunk(KernelIsa isa, const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat,
                double dt, double max_overlap_ratio, long begin, long end, StepSums& sums, ForceSink sink);

}  // namespace ee::pair_loop
