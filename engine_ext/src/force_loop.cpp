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
  const ContactResult r = end_contact<ROLLING, ENERGY>(c, h, pairs.result[p].force_on_i, [&] {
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
  // traffic of the ~40 % of Verlet pairs that do not touch.
  pairs.result[p] = PairList::Result();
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

// One contact at a time (energy bookkeeping on, whose sums run in pair order with everything
// else; or no AVX2).
template <bool ROLLING, bool TWIST, bool ENERGY>
EE_FLATTEN void pair_chunk(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& material,
                           double dt, double max_overlap_ratio, long begin, long end, StepSums& sums) {
  const Material mat = material;  // a local copy: the loop's stores cannot alias it, so it stays in registers
  const double overlap_watch = 0.5 * 2.0 * max_overlap_ratio;  // half the stop limit, times d/r
  const Mat3& H = cell.H();
  const Affine aff(cell);
  const double inv_dt = 1.0 / dt;
  const long n_pairs = static_cast<long>(pairs.size());
  const bool prefetch = pairs.size() >= kPrefetchFromPairs;
  for (long p = begin; p < end; ++p) {
    if (prefetch) prefetch_ahead(P, pairs, p, n_pairs);
    const int i = pairs.i[p], j = pairs.j[p];
    const Vec3 l = branch_vector(P, pairs, H, p);
    const double ri = P.radius_m[i], rj = P.radius_m[j];
    const double rsum = ri + rj;
    const double d2 = l.squaredNorm();
    if (d2 >= rsum * rsum) {  // not touching
      end_pair<ROLLING, ENERGY>(P, pairs, mat, aff, dt, p, l, d2, sums);
      continue;
    }
    ContactHistory& h = pairs.history[p];
    const Vec3 f_prev = pairs.result[p].force_on_i;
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
    PairList::Result& out = pairs.result[p];
    out.force_on_i = r.force1;
    out.torque_on_i = r.torque1;
    out.torque_on_j = r.torque2;
  }
}

// Four contacts at a time (energy off). The chunk's touching pairs are staged, kBatch at a time,
// as structure-of-arrays (what the kernel reads: branch vectors now and one step ago, spins,
// radii, constants, history), evaluated four per lane group, and written back in pair order.
constexpr int kBatch = 32;

struct Batch {
  enum In { LX, LY, LZ, OX, OY, OZ, W1X, W1Y, W1Z, W2X, W2Y, W2Z, RI, RJ, KN, CN, TX, TY, TZ, MX, MY, MZ, RATE, N_IN };
  enum Out { FX = N_IN, FY, FZ, T1X, T1Y, T1Z, T2X, T2Y, T2Z, HTX, HTY, HTZ, HMX, HMY, HMZ, HRATE, HFN, S, N_F };
  enum Flags { ACTIVE, SLIDING, OUT_SLIDING, OUT_LIMIT, N_M };
  alignas(32) double f[N_F][kBatch];
  alignas(32) long m[N_M][kBatch];
  long pair[kBatch];

  Pack4 get(int k, int q) const { Pack4 v; __builtin_memcpy(&v, &f[k][q], sizeof v); return v; }
  Mask4 mask(int k, int q) const { Mask4 v; __builtin_memcpy(&v, &m[k][q], sizeof v); return v; }
  V3<Pack4> get3(int k, int q) const { return {get(k, q), get(k + 1, q), get(k + 2, q)}; }
  void put(int k, int q, Pack4 v) { __builtin_memcpy(&f[k][q], &v, sizeof v); }
  void put_mask(int k, int q, Mask4 v) { __builtin_memcpy(&m[k][q], &v, sizeof v); }
  void put3(int k, int q, const V3<Pack4>& v) { put(k, q, v.x); put(k + 1, q, v.y); put(k + 2, q, v.z); }
  Vec3 vec(int k, int q) const { return Vec3(f[k][q], f[k + 1][q], f[k + 2][q]); }
  void set3(int k, int q, const Vec3& v) { f[k][q] = v[0]; f[k + 1][q] = v[1]; f[k + 2][q] = v[2]; }
};

template <bool ROLLING, bool TWIST>
EE_FLATTEN void evaluate_batch(Batch& b, int count, PairList& pairs, const Material& mat, double dt, double inv_dt,
                               double overlap_watch, StepSums& sums) {
  // The last group's unused lanes repeat the last contact (computed, never written back).
  for (int q = count; q < ((count + 3) & ~3); ++q) {
    for (int k = 0; k < Batch::N_IN; ++k) b.f[k][q] = b.f[k][count - 1];
    b.m[Batch::ACTIVE][q] = b.m[Batch::ACTIVE][count - 1];
    b.m[Batch::SLIDING][q] = b.m[Batch::SLIDING][count - 1];
  }
  for (int q = 0; q < count; q += 4) {
    const V3<Pack4> l = b.get3(Batch::LX, q), l_old = b.get3(Batch::OX, q);
    const V3<Pack4> w1 = b.get3(Batch::W1X, q), w2 = b.get3(Batch::W2X, q);
    const Pack4 ri = b.get(Batch::RI, q), rj = b.get(Batch::RJ, q);
    const Pack4 rsum = ri + rj;
    const Pack4 d2 = squared_norm(l);
    const Pack4 inv_dist = 1.0 / lane_sqrt(d2);
    const Pack4 dist = d2 * inv_dist;
    const V3<Pack4> n = l * inv_dist;
    const Pack4 s = rsum - dist;
    const Pack4 dist_old = lane_sqrt(squared_norm(l_old));
    const V3<Pack4> dv = zero3<Pack4>();  // only the energy slot reads it
    const PairGeometry<Pack4> g{n, l, l_old, dv, w1, w2, s, rsum - dist_old, ri - 0.5 * s, rj - 0.5 * s, dist_old, dt};
    const PairConstants<Pack4> c = cached_pair(b.get(Batch::KN, q), b.get(Batch::CN, q), mat);
    HistoryLanes<Pack4> h{b.get3(Batch::TX, q), b.get3(Batch::MX, q), b.get(Batch::RATE, q), splat(0.0, Pack4()),
                          b.mask(Batch::ACTIVE, q), b.mask(Batch::SLIDING, q), splat_mask(false, Pack4())};
    const ResultLanes<Pack4> r = evaluate_lanes<ROLLING, TWIST, false, Pack4>(g, c, h, zero3<Pack4>(), dt, inv_dt);
    b.put3(Batch::FX, q, r.force1);
    b.put3(Batch::T1X, q, r.torque1);
    b.put3(Batch::T2X, q, r.torque2);
    b.put3(Batch::HTX, q, h.tangential_force);
    b.put3(Batch::HMX, q, h.rolling_moment);
    b.put(Batch::HRATE, q, h.overlap_rate_prev);
    b.put(Batch::HFN, q, h.normal_force_prev_N);
    b.put(Batch::S, q, s);
    b.put_mask(Batch::OUT_SLIDING, q, h.sliding);
    b.put_mask(Batch::OUT_LIMIT, q, h.at_rolling_limit);
  }
  for (int q = 0; q < count; ++q) {
    const long p = b.pair[q];
    ContactHistory& h = pairs.history[p];
    h.tangential_force = b.vec(Batch::HTX, q);
    if (ROLLING) h.rolling_moment = b.vec(Batch::HMX, q);
    h.overlap_rate_prev = b.f[Batch::HRATE][q];
    h.normal_force_prev_N = b.f[Batch::HFN][q];
    h.active = true;
    h.sliding = b.m[Batch::OUT_SLIDING][q] != 0;
    h.at_rolling_limit = b.m[Batch::OUT_LIMIT][q] != 0;
    PairList::Result& out = pairs.result[p];
    out.force_on_i = b.vec(Batch::FX, q);
    out.torque_on_i = b.vec(Batch::T1X, q);
    out.torque_on_j = b.vec(Batch::T2X, q);
    add_pair_sums(sums, out.force_on_i, b.vec(Batch::LX, q), b.f[Batch::S][q], b.f[Batch::RI][q], b.f[Batch::RJ][q],
                  overlap_watch, p);
  }
}

template <bool ROLLING, bool TWIST>
void pair_chunk_lanes(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& material,
                      double dt, double max_overlap_ratio, long begin, long end, StepSums& sums) {
  const Material mat = material;
  const double overlap_watch = 0.5 * 2.0 * max_overlap_ratio;
  const Mat3& H = cell.H();
  const Affine aff(cell);
  const double inv_dt = 1.0 / dt;
  const long n_pairs = static_cast<long>(pairs.size());
  const bool prefetch = pairs.size() >= kPrefetchFromPairs;
  Batch b;
  int count = 0;
  for (long p = begin; p < end; ++p) {
    if (prefetch) prefetch_ahead(P, pairs, p, n_pairs);
    const int i = pairs.i[p], j = pairs.j[p];
    const Vec3 l = branch_vector(P, pairs, H, p);
    const double ri = P.radius_m[i], rj = P.radius_m[j];
    const double rsum = ri + rj;
    const double d2 = l.squaredNorm();
    if (d2 >= rsum * rsum) {
      end_pair<ROLLING, false>(P, pairs, mat, aff, dt, p, l, d2, sums);
      continue;
    }
    const ContactHistory& h = pairs.history[p];
    b.pair[count] = p;
    b.set3(Batch::LX, count, l);
    b.set3(Batch::OX, count, aff.old_branch(l, P.v[j] - P.v[i], dt));
    b.set3(Batch::W1X, count, P.w[i]);
    b.set3(Batch::W2X, count, P.w[j]);
    b.f[Batch::RI][count] = ri;
    b.f[Batch::RJ][count] = rj;
    b.f[Batch::KN][count] = pairs.kn[p];
    b.f[Batch::CN][count] = pairs.cn[p];
    b.set3(Batch::TX, count, h.tangential_force);
    b.set3(Batch::MX, count, h.rolling_moment);
    b.f[Batch::RATE][count] = h.overlap_rate_prev;
    b.m[Batch::ACTIVE][count] = h.active ? -1 : 0;
    b.m[Batch::SLIDING][count] = h.sliding ? -1 : 0;
    if (++count == kBatch) {
      evaluate_batch<ROLLING, TWIST>(b, count, pairs, mat, dt, inv_dt, overlap_watch, sums);
      count = 0;
    }
  }
  if (count > 0) evaluate_batch<ROLLING, TWIST>(b, count, pairs, mat, dt, inv_dt, overlap_watch, sums);
}

// The four-lane loop, compiled for AVX2 (`flatten` inlines the whole loop into this function,
// so all of it is compiled for that target), without FMA, so the operations, and the bits, are
// those of one contact at a time. Without AVX2 (kernel_isa "sse2", or a CPU without it) the pair
// loop takes one contact at a time: four lanes in SSE2 pairs ran 0.96x as fast as that
// (docs/performance.md, "Four contacts per lane group").
#if defined(__GNUC__) && defined(__x86_64__)
#define EE_HAVE_AVX2_KERNEL 1
template <bool ROLLING, bool TWIST>
__attribute__((target("avx2"), flatten)) void pair_chunk_avx2(const Particles& P, PairList& pairs,
                                                              const PeriodicCell& cell, const Material& mat, double dt,
                                                              double max_overlap_ratio, long begin, long end,
                                                              StepSums& sums) {
  pair_chunk_lanes<ROLLING, TWIST>(P, pairs, cell, mat, dt, max_overlap_ratio, begin, end, sums);
}
#else
#define EE_HAVE_AVX2_KERNEL 0
#endif

template <bool ROLLING, bool TWIST, bool ENERGY>
StepSums pair_forces(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat,
                     double max_overlap_ratio, double dt, bool avx2) {
  const long m = static_cast<long>(pairs.size());
  const long chunks = (m + kChunk - 1) / kChunk;
  std::vector<StepSums> partial(chunks);
  // Static: each thread takes the same pairs every step, so their history stays in its cache.
  // Dynamic scheduling moved about half of it between the cores every step (2 threads: 0.85x
  // of 1 thread, against 1.0x static, the same run; docs/performance.md).
#pragma omp parallel for schedule(static)
  for (long c = 0; c < chunks; ++c) {
    StepSums local;  // accumulated in the thread's own memory: no false sharing
    const long begin = c * kChunk, end = std::min(m, (c + 1) * kChunk);
#if EE_HAVE_AVX2_KERNEL
    if (!ENERGY && avx2) pair_chunk_avx2<ROLLING, TWIST>(P, pairs, cell, mat, dt, max_overlap_ratio, begin, end, local);
    else
#endif
      pair_chunk<ROLLING, TWIST, ENERGY>(P, pairs, cell, mat, dt, max_overlap_ratio, begin, end, local);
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
  const bool avx2 = kernel_uses_avx2(opt.kernel_isa);
  switch (slot_key(opt)) {
    case 0: return pair_forces<false, false, false>(P, pairs, cell, mat, lim, dt, avx2);
    case 1: return pair_forces<false, false, true>(P, pairs, cell, mat, lim, dt, avx2);
    case 2: return pair_forces<false, true, false>(P, pairs, cell, mat, lim, dt, avx2);
    case 3: return pair_forces<false, true, true>(P, pairs, cell, mat, lim, dt, avx2);
    case 4: return pair_forces<true, false, false>(P, pairs, cell, mat, lim, dt, avx2);
    case 5: return pair_forces<true, false, true>(P, pairs, cell, mat, lim, dt, avx2);
    case 6: return pair_forces<true, true, false>(P, pairs, cell, mat, lim, dt, avx2);
    default: return pair_forces<true, true, true>(P, pairs, cell, mat, lim, dt, avx2);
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

bool cpu_has_avx2() {
#if EE_HAVE_AVX2_KERNEL
  static const bool has = __builtin_cpu_supports("avx2");
  return has;
#else
  return false;
#endif
}

void check_kernel_isa(const std::string& isa) {
  if (isa != "auto" && isa != "avx2" && isa != "sse2")
    throw InputError("kernel_isa = '" + isa + "' is out of range: one of auto, avx2, sse2");
  if (isa == "avx2" && !cpu_has_avx2()) throw InputError("kernel_isa = 'avx2': this CPU has no AVX2; use auto or sse2");
}

bool kernel_uses_avx2(const std::string& isa) { return isa == "avx2" || (isa == "auto" && cpu_has_avx2()); }

}  // namespace ee
