#include "engine_ext/pair_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pair_loop_common.hpp"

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

namespace {

using namespace pair_loop;

// Pairs per reduction chunk. Fixed, so results do not depend on the thread count; small, so
// chunks spread evenly over threads (with 1024, 8209 pairs made 9 chunks, split 5:4).
constexpr long kChunk = 256;

// How far ahead the gather fetches results, in entries (about eight particles), from the same
// list size on as the pair loops (pair_loop_common.hpp): the gather went from 3.7 to 1.9 ms per step at
// 64,000 particles (docs/performance_history.md, "Prefetching").
constexpr int kGatherAhead = 64;

// One contact at a time (kernel_isa sse2, or a CPU without AVX2).
template <bool ROLLING, bool TWIST, bool ENERGY>
EE_FLATTEN void pair_chunk(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& material,
                           double dt, double max_overlap_ratio, long begin, long end, StepSums& sums,
                           ForceSink sink) {
  const Material mat = material;  // a local copy: the loop's stores cannot alias it, so it stays in registers
  const double overlap_watch = 0.5 * 2.0 * max_overlap_ratio;  // half the stop limit, times d/r
  const Affine aff(cell);
  const double inv_dt = 1.0 / dt;
  walk_pairs<ROLLING, ENERGY>(P, pairs, cell, mat, aff, dt, begin, end, sums, [&](long p, int i, int j, const Vec3& l,
                                                                               double ri, double rj, double d2) {
    const double rsum = ri + rj;
    ContactHistory& h = pairs.history[p];
    const Vec3 f_prev = pairs.force_on_i[p];
    const PairConstants<double> c = cached_pair(pairs.kn[p], pairs.cn[p], mat);
    const double inv_dist = 1.0 / std::sqrt(d2);
    const double dist = d2 * inv_dist;
    const double s = rsum - dist;
    const Vec3 dv = P.v[j] - P.v[i];
    // Branch vector one step ago, from the exact affine map and the fluctuating motion.
    const Vec3 l_old = aff.old_branch(l, dv, dt);
    const double dist_old = l_old.norm();
    const V3<double> n3 = v3(l) * inv_dist, l3 = v3(l), lo3 = v3(l_old), dv3 = v3(dv), w1 = v3(P.w[i]),
                     w2 = v3(P.w[j]);
    const PairGeometry<double> g{n3, l3, lo3, dv3, w1, w2, s, rsum - dist_old, ri - 0.5 * s, rj - 0.5 * s, dist_old, dt};
    const ContactResult r = evaluate_contact<ROLLING, TWIST, ENERGY>(g, c, h, f_prev, dt, inv_dt);
    add_energy<ENERGY>(sums, r);
    add_pair_sums(sums, r.force1, l, s, ri, rj, overlap_watch, p);
    pairs.force_on_i[p] = r.force1;
    if (sink) sink.add(i, j, r.force1, r.torque1, r.torque2);
    else pairs.torques[p] = PairList::Torques{r.torque1, r.torque2};
  });
}

template <bool ROLLING, bool TWIST, bool ENERGY>
StepSums pair_forces(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat,
                     double max_overlap_ratio, double dt, KernelIsa isa, ForceSink sink) {
  const long m = static_cast<long>(pairs.size());
  const long chunks = (m + kChunk - 1) / kChunk;
  std::vector<StepSums> partial(chunks);
  // Static: each thread takes the same pairs every step, so their history stays in its cache.
  // Dynamic scheduling moved about half of it between the cores every step (2 threads: 0.85x
  // of 1 thread, against 1.0x static, the same run; docs/performance.md). With a sink, one
  // thread, in chunk order.
#pragma omp parallel for schedule(static) if (!sink)
  for (long c = 0; c < chunks; ++c) {
    StepSums local;  // accumulated in the thread's own memory: no false sharing
    const long begin = c * kChunk, end = std::min(m, (c + 1) * kChunk);
    if (isa != KernelIsa::sse2)  // energy on too: its sums keep the pair order (pair_loop_lanes.cpp)
      lane_chunk<ROLLING, TWIST, ENERGY>(isa, P, pairs, cell, mat, dt, max_overlap_ratio, begin, end, local, sink);
    else
      pair_chunk<ROLLING, TWIST, ENERGY>(P, pairs, cell, mat, dt, max_overlap_ratio, begin, end, local, sink);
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
                             const Options& opt, double dt, ForceSink sink) {
  const double lim = opt.max_overlap_ratio;
  const KernelIsa isa = kernel_isa_of(opt.kernel_isa);
  switch (slot_key(opt)) {
    case 0: return pair_forces<false, false, false>(P, pairs, cell, mat, lim, dt, isa, sink);
    case 1: return pair_forces<false, false, true>(P, pairs, cell, mat, lim, dt, isa, sink);
    case 2: return pair_forces<false, true, false>(P, pairs, cell, mat, lim, dt, isa, sink);
    case 3: return pair_forces<false, true, true>(P, pairs, cell, mat, lim, dt, isa, sink);
    case 4: return pair_forces<true, false, false>(P, pairs, cell, mat, lim, dt, isa, sink);
    case 5: return pair_forces<true, false, true>(P, pairs, cell, mat, lim, dt, isa, sink);
    case 6: return pair_forces<true, true, false>(P, pairs, cell, mat, lim, dt, isa, sink);
    default: return pair_forces<true, true, true>(P, pairs, cell, mat, lim, dt, isa, sink);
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
  const Vec3* force = pairs.force_on_i.data();
  const PairList::Torques* torque = pairs.torques.data();
  const int n_ent = off[n];
  const bool prefetch = pairs.size() >= kPrefetchFromPairs;
#pragma omp parallel for schedule(static)
  for (long q = 0; q < n; ++q) {
    Vec3 f = Vec3::Zero(), t = Vec3::Zero();
    for (int e = off[q]; e < off[q + 1]; ++e) {
      // The entries of a particle's lower-id partners point all over the per-pair arrays: fetch
      // ahead (a hint only; the sums are the same).
      if (prefetch && e + kGatherAhead < n_ent) {
        const int pa = ent[e + kGatherAhead] >> 1;
        EE_PREFETCH(force + pa);
        const char* a = reinterpret_cast<const char*>(torque + pa);
        EE_PREFETCH(a);
        EE_PREFETCH(a + sizeof(PairList::Torques) - 1);
      }
      const int p = ent[e] >> 1;
      if (ent[e] & 1) { f -= force[p]; t += torque[p].on_j; }
      else { f += force[p]; t += torque[p].on_i; }
    }
    P.force[q] = f;
    P.torque[q] = t;
  }
}

}  // namespace ee
