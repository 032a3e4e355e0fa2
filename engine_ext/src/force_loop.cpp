#include "engine_ext/force_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine_ext/contact_kernel.hpp"
#include "engine_ext/mixing.hpp"

namespace ee {

void StepSums::add(const StepSums& o) {
  stress_sum_Nm += o.stress_sum_Nm;
  dissipated_normal_J += o.dissipated_normal_J;
  dissipated_sliding_J += o.dissipated_sliding_J;
  dissipated_rolling_J += o.dissipated_rolling_J;
  boundary_work_J += o.boundary_work_J;
  if (o.max_overlap_ratio > max_overlap_ratio) {
    max_overlap_ratio = o.max_overlap_ratio;
    worst = o.worst;
  }
}

void mix_pairs(PairList& pairs, const Particles& P, const Material& mat, double eta) {
  const size_t m = pairs.size();
  pairs.kn.resize(m);
  pairs.cn.resize(m);
  for (size_t p = 0; p < m; ++p) {
    const int i = pairs.i[p], j = pairs.j[p];
    const ContactConstants c = mix_pair(mat, eta, P.radius_m[i], P.mass_kg[i], P.radius_m[j], P.mass_kg[j]);
    pairs.kn[p] = c.kn;
    pairs.cn[p] = c.cn;
  }
}

namespace {

// Pairs per reduction chunk. Fixed, so results do not depend on the thread count; small, so
// chunks spread evenly over threads (with 1024, 8209 pairs made 9 chunks, split 5:4).
constexpr long kChunk = 256;

// How far ahead the gather fetches results, in entries (about eight particles), and the pair loop
// particle data, in pairs; and from which list size on. Measured on the bench case: 1.12x at
// 16,000 particles (66k pairs) and 1.22x at 64,000, nothing at 8000 (33k pairs), 0.97x at 2000,
// where everything is in cache already (docs/performance.md, "Prefetching").
constexpr int kGatherAhead = 64;
constexpr long kPairAhead = 8;
constexpr size_t kPrefetchFromPairs = 50000;

template <bool ENERGY>
inline void add_energy(StepSums& sums, const ContactResult& r) {
  if constexpr (ENERGY) {
    sums.dissipated_normal_J += r.dissipated_normal_J;
    sums.dissipated_sliding_J += r.dissipated_sliding_J;
    sums.dissipated_rolling_J += r.dissipated_rolling_J;
    sums.boundary_work_J += r.boundary_work_J;
  }
}

// Geometry of a touching pair (the Ig2 step). The kernel asks for each quantity where it needs
// it; what is not needed for the overlap is computed then (see ContactGeometry).
struct PairGeometry {
  const Vec3& n_;
  const Vec3& l_;
  const Vec3& l_old_;
  const Vec3& dv_;
  const Vec3& w1_;
  const Vec3& w2_;
  double overlap_, overlap_prev_, lever1_, lever2_, dist_old_, dt_;

  const Vec3& n() const { return n_; }
  Vec3 n_old() const { return l_old_ / dist_old_; }
  Vec3 dl_m() const { return l_ - l_old_; }
  Vec3 imposed_dl_m() const { return l_ - dt_ * dv_ - l_old_; }  // the affine part of dl
  const Vec3& spin1() const { return w1_; }
  const Vec3& spin2() const { return w2_; }
  double overlap_m() const { return overlap_; }
  double overlap_prev_m() const { return overlap_prev_; }
  double lever1_m() const { return lever1_; }
  double lever2_m() const { return lever2_; }
  double rolling_radius_m() const { return rolling_radius(lever1_, lever2_); }
};

template <bool ROLLING, bool TWIST, bool ENERGY>
EE_FLATTEN void pair_chunk(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& material, double dt,
                double max_overlap_ratio, long begin, long end, StepSums& sums) {
  const Material mat = material;  // a local copy: the loop's stores cannot alias it, so it stays in registers
  const double overlap_watch = 0.5 * 2.0 * max_overlap_ratio;  // half the stop limit, times d/r
  const Mat3& H = cell.H();
  const Mat3& Einv = cell.particle_map_inv();
  const bool affine = !Einv.isIdentity(0.0);
  const double inv_dt = 1.0 / dt;
  const long n_pairs = static_cast<long>(pairs.size());
  const bool prefetch = pairs.size() >= kPrefetchFromPairs;
  for (long p = begin; p < end; ++p) {
    // Particle j of a pair a few ahead is anywhere in the arrays (i runs in order): fetch its
    // position, velocity and spin now (a hint only).
    if (prefetch && p + kPairAhead < n_pairs) {
      const int ja = pairs.j[p + kPairAhead];
      EE_PREFETCH(&P.x[ja]);
      EE_PREFETCH(&P.v[ja]);
      EE_PREFETCH(&P.w[ja]);
    }
    const int i = pairs.i[p], j = pairs.j[p];
    const Image& img = pairs.image[p];
    Vec3 l = P.x[j] - P.x[i];
    if (img[0] | img[1] | img[2]) l += H * img.cast<double>();
    const double ri = P.radius_m[i], rj = P.radius_m[j];
    const double rsum = ri + rj;
    const double d2 = l.squaredNorm();
    ContactHistory& h = pairs.history[p];
    const Vec3 f_prev = pairs.result[p].force_on_i;

    if (d2 >= rsum * rsum) {  // not touching
      if (h.active) {
        const PairConstants c = cached_pair(pairs.kn[p], pairs.cn[p], mat);
        const ContactResult r = end_contact<ROLLING, ENERGY>(c, h, f_prev, [&] {
          ContactGeometry g;
          const Vec3 dv = P.v[j] - P.v[i];
          const Vec3 l_old = affine ? Vec3(Einv * (l - dt * dv)) : Vec3(l - dt * dv);
          g.overlap_prev_ = rsum - l_old.norm();
          g.overlap_ = rsum - std::sqrt(d2);
          g.rolling_radius_ = rolling_radius(ri, rj);  // the levers at separation
          g.imposed_dl_ = l - dt * dv - l_old;
          return g;
        });
        add_energy<ENERGY>(sums, r);
        // Only a contact that just opened has results to clear: an inactive pair's are zero
        // already (cleared when it opened, or zero from the rebuild), and not writing them
        // saves the memory traffic of the ~40 % of Verlet pairs that do not touch.
        pairs.result[p] = PairList::Result();
      }
      continue;
    }

    const PairConstants c = cached_pair(pairs.kn[p], pairs.cn[p], mat);
    const double inv_dist = 1.0 / std::sqrt(d2);
    const double dist = d2 * inv_dist;
    const Vec3 n = l * inv_dist;
    const double s = rsum - dist;
    const Vec3 dv = P.v[j] - P.v[i];
    // Branch vector one step ago, from the exact affine map and the fluctuating motion.
    const Vec3 l_old = affine ? Vec3(Einv * (l - dt * dv)) : Vec3(l - dt * dv);
    const double dist_old = l_old.norm();
    const PairGeometry g{n, l, l_old, dv, P.w[i], P.w[j], s, rsum - dist_old, ri - 0.5 * s, rj - 0.5 * s, dist_old, dt};
    const ContactResult r = evaluate_contact<ROLLING, TWIST, ENERGY>(g, c, h, f_prev, dt, inv_dt);
    add_energy<ENERGY>(sums, r);
    sums.stress_sum_Nm.noalias() -= r.force1 * l.transpose();
    // Overlap ratio only for large overlaps (a multiply, not a division, on the common path).
    if (s > overlap_watch * std::min(ri, rj)) {
      const double ratio = s / (2.0 * std::min(ri, rj));
      if (ratio > sums.max_overlap_ratio) {
        sums.max_overlap_ratio = ratio;
        sums.worst = ContactRef{ContactRef::Kind::pair, p};
      }
    }
    PairList::Result& out = pairs.result[p];
    out.force_on_i = r.force1;
    out.torque_on_i = r.torque1;
    out.torque_on_j = r.torque2;
  }
}

template <bool ROLLING, bool TWIST, bool ENERGY>
StepSums pair_forces(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat,
                     double max_overlap_ratio, double dt) {
  const long m = static_cast<long>(pairs.size());
  const long chunks = (m + kChunk - 1) / kChunk;
  std::vector<StepSums> partial(chunks);
  // Static: each thread takes the same pairs every step, so their history stays in its cache.
  // Dynamic scheduling moved about half of it between the cores every step (2 threads: 0.85x
  // of 1 thread, against 1.0x static, the same run; docs/performance.md).
#pragma omp parallel for schedule(static)
  for (long c = 0; c < chunks; ++c) {
    StepSums local;  // accumulated in the thread's own memory: no false sharing
    pair_chunk<ROLLING, TWIST, ENERGY>(P, pairs, cell, mat, dt, max_overlap_ratio, c * kChunk,
                                       std::min(m, (c + 1) * kChunk), local);
    partial[c] = local;
  }
  StepSums total;
  for (const auto& s : partial) total.add(s);
  return total;
}

template <bool ROLLING, bool TWIST, bool ENERGY>
EE_FLATTEN StepSums wall_forces(Particles& P, std::vector<WallState>& walls, WallContactList& list, const PeriodicCell& cell,
                     const Material& mat, double eta, double dt) {
  StepSums sums;
  const double inv_dt = 1.0 / dt;
  std::vector<WallPlacement> at;
  for (auto& ws : walls) {
    ws.force_on_wall_N.setZero();
    ws.normal_force_N = 0.0;
    ws.stiffness_N_per_m = 0.0;
    at.push_back(wall_placement(ws, cell));
  }
  // Serial: few particles touch a wall, and the list's fixed order keeps results reproducible.
  for (size_t q = 0; q < list.size(); ++q) {
    WallState& ws = walls[list.wall[q]];
    const Wall& w = ws.wall;
    const int p = list.particle[q];
    const double r = P.radius_m[p];
    ContactHistory& h = list.history[q];
    const Vec3 f_prev = list.force_on_particle[q];
    const ContactConstants c = mix_wall(mat, eta, r, P.mass_kg[p], w.young_Pa, w.mu, w.mu_rolling, w.no_slip,
                                        w.no_roll);
    ContactGeometry g;
    if (!wall_contact_geometry(ws, at[list.wall[q]], cell, P.x[p], P.v[p], P.w[p], r, dt, g)) {
      add_energy<ENERGY>(sums, end_contact<ROLLING, ENERGY>(c, h, f_prev, [&] { return g; }));
      list.force_on_particle[q].setZero();
      continue;
    }
    const ContactResult res = evaluate_contact<ROLLING, TWIST, ENERGY>(g, c, h, f_prev, dt, inv_dt);
    add_energy<ENERGY>(sums, res);
    sums.stress_sum_Nm.noalias() -= res.force1 * (g.lever1_m() * g.n()).transpose();  // arm: centre -> contact point
    P.force[p] += res.force1;
    P.torque[p] += res.torque1;
    ws.force_on_wall_N -= res.force1;
    ws.normal_force_N -= res.force1.dot(g.n());
    ws.stiffness_N_per_m += c.kn;
    list.force_on_particle[q] = res.force1;
    const double ratio = g.overlap_m() / (2.0 * r);
    if (ratio > sums.max_overlap_ratio) {
      sums.max_overlap_ratio = ratio;
      sums.worst = ContactRef{ContactRef::Kind::wall, static_cast<long>(q)};
    }
  }
  return sums;
}

// Compile-time slots, chosen once per step (LIGGGHTS-style): unused parts cost nothing.
inline int slot_key(const Options& opt) {
  return (opt.rolling ? 4 : 0) | (opt.twisting ? 2 : 0) | (opt.energy ? 1 : 0);
}

}  // namespace

StepSums compute_pair_forces(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat,
                             const Options& opt, double dt) {
  const double lim = opt.max_overlap_ratio;
  switch (slot_key(opt)) {
    case 0: return pair_forces<false, false, false>(P, pairs, cell, mat, lim, dt);
    case 1: return pair_forces<false, false, true>(P, pairs, cell, mat, lim, dt);
    case 2: return pair_forces<false, true, false>(P, pairs, cell, mat, lim, dt);
    case 3: return pair_forces<false, true, true>(P, pairs, cell, mat, lim, dt);
    case 4: return pair_forces<true, false, false>(P, pairs, cell, mat, lim, dt);
    case 5: return pair_forces<true, false, true>(P, pairs, cell, mat, lim, dt);
    case 6: return pair_forces<true, true, false>(P, pairs, cell, mat, lim, dt);
    default: return pair_forces<true, true, true>(P, pairs, cell, mat, lim, dt);
  }
}

StepSums compute_wall_forces(Particles& P, std::vector<WallState>& walls, WallContactList& list,
                             const PeriodicCell& cell, const Material& mat, double eta, const Options& opt,
                             double dt) {
  switch (slot_key(opt)) {
    case 0: return wall_forces<false, false, false>(P, walls, list, cell, mat, eta, dt);
    case 1: return wall_forces<false, false, true>(P, walls, list, cell, mat, eta, dt);
    case 2: return wall_forces<false, true, false>(P, walls, list, cell, mat, eta, dt);
    case 3: return wall_forces<false, true, true>(P, walls, list, cell, mat, eta, dt);
    case 4: return wall_forces<true, false, false>(P, walls, list, cell, mat, eta, dt);
    case 5: return wall_forces<true, false, true>(P, walls, list, cell, mat, eta, dt);
    case 6: return wall_forces<true, true, false>(P, walls, list, cell, mat, eta, dt);
    default: return wall_forces<true, true, true>(P, walls, list, cell, mat, eta, dt);
  }
}

void gather_forces(Particles& P, const PairList& pairs) {
  const long n = static_cast<long>(P.size());
  const int* off = pairs.gather_offset.data();
  const int* ent = pairs.gather_entry.data();
  const PairList::Result* res = pairs.result.data();
  const int n_ent = off[n];
  const bool prefetch = pairs.size() >= kPrefetchFromPairs;
#pragma omp parallel for schedule(static)
  for (long q = 0; q < n; ++q) {
    Vec3 f = Vec3::Zero(), t = Vec3::Zero();
    for (int e = off[q]; e < off[q + 1]; ++e) {
      // The entries of a particle's lower-id partners point all over the result array: fetch
      // ahead (a hint only; the sums are the same).
      if (prefetch && e + kGatherAhead < n_ent) {
        const char* a = reinterpret_cast<const char*>(res + (ent[e + kGatherAhead] >> 1));
        EE_PREFETCH(a);
        EE_PREFETCH(a + sizeof(PairList::Result) - 1);
      }
      const int p = ent[e] >> 1;
      const PairList::Result& r = res[p];
      if (ent[e] & 1) { f -= r.force_on_i; t += r.torque_on_j; }
      else { f += r.force_on_i; t += r.torque_on_i; }
    }
    P.force[q] = f;
    P.torque[q] = t;
  }
}

}  // namespace ee
