// The pair loop in lanes: a chunk's touching pairs are staged as structure-of-arrays and
// evaluated by the one contact kernel four (AVX2) or eight (AVX-512) at a time, each lane
// bitwise what the one-contact loop of pair_loop.cpp computes (lanes.hpp). With the energy
// bookkeeping on, each contact's energy terms come out of its lane and are summed in pair order,
// the closing terms of contacts that opened included, so the sums are those of the one-contact
// loop to the bit. Also: which instruction set a run uses (kernel_isa).
#include <string>

#include "pair_loop_common.hpp"

namespace ee {
namespace pair_loop {
namespace {

// Four contacts at a time. The chunk's touching pairs are staged, kBatch at a time, as
// structure-of-arrays (what the kernel reads: branch vectors now and one step ago, spins, radii,
// constants, history; with energy also the relative velocity, last step's force and normal
// force), evaluated four per lane group, and written back in pair order.
constexpr int kBatch = 32;

struct Batch {
  enum In { LX, LY, LZ, OX, OY, OZ, W1X, W1Y, W1Z, W2X, W2Y, W2Z, RI, RJ, KN, CN, TX, TY, TZ, MX, MY, MZ, RATE,
            DVX, DVY, DVZ, FPX, FPY, FPZ, FNP, N_IN };  // DV..FNP: staged only with energy
  enum Out { FX = N_IN, FY, FZ, T1X, T1Y, T1Z, T2X, T2Y, T2Z, HTX, HTY, HTZ, HMX, HMY, HMZ, HRATE, HFN, S,
             EN, ES, ER, EW, N_F };  // EN..EW: the energy terms (normal, sliding, rolling, boundary work)
  enum Flags { ACTIVE, SLIDING, OUT_SLIDING, OUT_LIMIT, N_M };
  alignas(32) double f[N_F][kBatch];
  alignas(32) long m[N_M][kBatch];
  long pair[kBatch];
  // Energy on: the closing terms of pairs that stopped touching, each with the number of touching
  // pairs staged before it, so that the write-back adds every term in pair order.
  struct Terms { double normal_J, sliding_J, rolling_J, work_J; };
  struct Closed { int before; Terms terms; };
  Closed closed[kBatch];
  int n_closed = 0;

  template <class L> L get(int k, int q) const { L v; __builtin_memcpy(&v, &f[k][q], sizeof v); return v; }
  template <class L> MaskOf<L> mask(int k, int q) const {
    MaskOf<L> v;
    __builtin_memcpy(&v, &m[k][q], sizeof v);
    return v;
  }
  template <class L> V3<L> get3(int k, int q) const { return {get<L>(k, q), get<L>(k + 1, q), get<L>(k + 2, q)}; }
  template <class L> void put(int k, int q, L v) { __builtin_memcpy(&f[k][q], &v, sizeof v); }
  template <class L> void put_mask(int k, int q, L v) { __builtin_memcpy(&m[k][q], &v, sizeof v); }
  template <class L> void put3(int k, int q, const V3<L>& v) { put(k, q, v.x); put(k + 1, q, v.y); put(k + 2, q, v.z); }
  Vec3 vec(int k, int q) const { return Vec3(f[k][q], f[k + 1][q], f[k + 2][q]); }
  void set3(int k, int q, const Vec3& v) { f[k][q] = v[0]; f[k + 1][q] = v[1]; f[k + 2][q] = v[2]; }
};

inline void add_terms(StepSums& sums, const Batch::Terms& t) {
  sums.dissipated_normal_J += t.normal_J;
  sums.dissipated_sliding_J += t.sliding_J;
  sums.dissipated_rolling_J += t.rolling_J;
  sums.boundary_work_J += t.work_J;
}

template <bool ROLLING, bool TWIST, bool ENERGY, class Lane>
EE_FLATTEN void evaluate_batch(Batch& b, int count, PairList& pairs, const Material& mat, double dt, double inv_dt,
                               double overlap_watch, StepSums& sums, ForceSink sink) {
  // The last group's unused lanes repeat the last contact (computed, never written back).
  constexpr int W = LaneTraits<Lane>::width;
  for (int q = count; q < ((count + W - 1) / W) * W && count > 0; ++q) {
    for (int k = 0; k < Batch::N_IN; ++k) b.f[k][q] = b.f[k][count - 1];
    b.m[Batch::ACTIVE][q] = b.m[Batch::ACTIVE][count - 1];
    b.m[Batch::SLIDING][q] = b.m[Batch::SLIDING][count - 1];
  }
  for (int q = 0; q < count; q += W) {
    const V3<Lane> l = b.template get3<Lane>(Batch::LX, q), l_old = b.template get3<Lane>(Batch::OX, q);
    const V3<Lane> w1 = b.template get3<Lane>(Batch::W1X, q), w2 = b.template get3<Lane>(Batch::W2X, q);
    const Lane ri = b.template get<Lane>(Batch::RI, q), rj = b.template get<Lane>(Batch::RJ, q);
    const Lane rsum = ri + rj;
    const Lane d2 = squared_norm(l);
    const Lane inv_dist = 1.0 / lane_sqrt(d2);
    const Lane dist = d2 * inv_dist;
    const V3<Lane> n = l * inv_dist;
    const Lane s = rsum - dist;
    const Lane dist_old = lane_sqrt(squared_norm(l_old));
    const V3<Lane> dv = ENERGY ? b.template get3<Lane>(Batch::DVX, q) : zero3<Lane>();  // only the energy slot reads it
    const PairGeometry<Lane> g{n, l, l_old, dv, w1, w2, s, rsum - dist_old, ri - 0.5 * s, rj - 0.5 * s, dist_old, dt};
    const PairConstants<Lane> c = cached_pair(b.template get<Lane>(Batch::KN, q), b.template get<Lane>(Batch::CN, q), mat);
    HistoryLanes<Lane> h{b.template get3<Lane>(Batch::TX, q), b.template get3<Lane>(Batch::MX, q), b.template get<Lane>(Batch::RATE, q),
                          ENERGY ? b.template get<Lane>(Batch::FNP, q) : splat(0.0, Lane()),
                          b.template mask<Lane>(Batch::ACTIVE, q), b.template mask<Lane>(Batch::SLIDING, q), splat_mask(false, Lane())};
    const V3<Lane> f_prev = ENERGY ? b.template get3<Lane>(Batch::FPX, q) : zero3<Lane>();
    const ResultLanes<Lane> r = evaluate_lanes<ROLLING, TWIST, ENERGY, Lane>(g, c, h, f_prev, dt, inv_dt);
    if constexpr (ENERGY) {
      b.put(Batch::EN, q, r.dissipated_normal_J);
      b.put(Batch::ES, q, r.dissipated_sliding_J);
      b.put(Batch::ER, q, r.dissipated_rolling_J);
      b.put(Batch::EW, q, r.boundary_work_J);
    }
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
  int k = 0;  // the next closing term (energy on)
  for (int q = 0; q < count; ++q) {
    if constexpr (ENERGY) {
      for (; k < b.n_closed && b.closed[k].before == q; ++k) add_terms(sums, b.closed[k].terms);
      add_terms(sums, Batch::Terms{b.f[Batch::EN][q], b.f[Batch::ES][q], b.f[Batch::ER][q], b.f[Batch::EW][q]});
    }
    const long p = b.pair[q];
    ContactHistory& h = pairs.history[p];
    h.tangential_force = b.vec(Batch::HTX, q);
    if (ROLLING) h.rolling_moment = b.vec(Batch::HMX, q);
    h.overlap_rate_prev = b.f[Batch::HRATE][q];
    h.normal_force_prev_N = b.f[Batch::HFN][q];
    h.active = true;
    h.sliding = b.m[Batch::OUT_SLIDING][q] != 0;
    h.at_rolling_limit = b.m[Batch::OUT_LIMIT][q] != 0;
    const Vec3 force = b.vec(Batch::FX, q);
    pairs.force_on_i[p] = force;
    if (sink) sink.add(pairs.i[p], pairs.j[p], force, b.vec(Batch::T1X, q), b.vec(Batch::T2X, q));
    else pairs.torques[p] = PairList::Torques{b.vec(Batch::T1X, q), b.vec(Batch::T2X, q)};
    add_pair_sums(sums, force, b.vec(Batch::LX, q), b.f[Batch::S][q], b.f[Batch::RI][q], b.f[Batch::RJ][q],
                  overlap_watch, p);
  }
  if constexpr (ENERGY) {
    for (; k < b.n_closed; ++k) add_terms(sums, b.closed[k].terms);
    b.n_closed = 0;
  }
}

template <bool ROLLING, bool TWIST, bool ENERGY, class Lane>
void pair_chunk_lanes(const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& material,
                      double dt, double max_overlap_ratio, long begin, long end, StepSums& sums,
                      ForceSink sink) {
  const Material mat = material;
  const double overlap_watch = 0.5 * 2.0 * max_overlap_ratio;
  const Affine aff(cell);
  const double inv_dt = 1.0 / dt;
  Batch b;
  int count = 0;
  auto flush = [&] {
    evaluate_batch<ROLLING, TWIST, ENERGY, Lane>(b, count, pairs, mat, dt, inv_dt, overlap_watch, sums, sink);
    count = 0;
  };
  auto stage = [&](long p, int i, int j, const Vec3& l, double ri, double rj, double) EE_INLINE_LAMBDA {
    const ContactHistory& h = pairs.history[p];
    b.pair[count] = p;
    b.set3(Batch::LX, count, l);
    const Vec3 dv = P.v[j] - P.v[i];
    b.set3(Batch::OX, count, aff.old_branch(l, dv, dt));
    if constexpr (ENERGY) {
      b.set3(Batch::DVX, count, dv);
      b.set3(Batch::FPX, count, pairs.force_on_i[p]);
      b.f[Batch::FNP][count] = h.normal_force_prev_N;
    }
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
    if (++count == kBatch) flush();
  };
  if constexpr (ENERGY) {
    // A pair that stopped touching closes its contact into its own sums, kept for the write-back.
    auto close = [&](long p, const Vec3& l, double d2) EE_INLINE_LAMBDA {
      if (!pairs.history[p].active) return;
      if (b.n_closed == kBatch) flush();
      StepSums one;
      end_pair<ROLLING, true>(P, pairs, mat, aff, dt, p, l, d2, one);
      b.closed[b.n_closed++] = Batch::Closed{count, {one.dissipated_normal_J, one.dissipated_sliding_J,
                                                      one.dissipated_rolling_J, one.boundary_work_J}};
    };
    walk_pairs_split<ROLLING>(P, pairs, cell, begin, end, stage, close);
  } else {
    walk_pairs<ROLLING, false>(P, pairs, cell, mat, aff, dt, begin, end, sums, stage);
  }
  if (count > 0 || b.n_closed > 0) flush();
}

// The four-lane loop, compiled for AVX2 (`flatten` inlines the whole loop into this function,
// so all of it is compiled for that target), without FMA, so the operations, and the bits, are
// those of one contact at a time. Without AVX2 (kernel_isa "sse2", or a CPU without it) the pair
// loop takes one contact at a time: four lanes in SSE2 pairs ran 0.96x as fast as that
// (docs/performance_history.md, "Four contacts per lane group").
#if defined(__GNUC__) && defined(__x86_64__)
#define EE_HAVE_LANE_KERNELS 1
template <bool ROLLING, bool TWIST, bool ENERGY>
__attribute__((target("avx2"), flatten)) void chunk_avx2(const Particles& P, PairList& pairs, const PeriodicCell& cell,
                                                         const Material& mat, double dt, double max_overlap_ratio,
                                                         long begin, long end, StepSums& sums, ForceSink sink) {
  pair_chunk_lanes<ROLLING, TWIST, ENERGY, Pack4>(P, pairs, cell, mat, dt, max_overlap_ratio, begin, end, sums, sink);
}

template <bool ROLLING, bool TWIST, bool ENERGY>
__attribute__((target("avx512f,avx512dq,avx512vl"), flatten)) void chunk_avx512(
    const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat, double dt,
    double max_overlap_ratio, long begin, long end, StepSums& sums, ForceSink sink) {
  pair_chunk_lanes<ROLLING, TWIST, ENERGY, Pack8>(P, pairs, cell, mat, dt, max_overlap_ratio, begin, end, sums, sink);
}
#else
#define EE_HAVE_LANE_KERNELS 0
#endif

}  // namespace

template <bool ROLLING, bool TWIST, bool ENERGY>
void lane_chunk(KernelIsa isa, const Particles& P, PairList& pairs, const PeriodicCell& cell, const Material& mat,
                double dt, double max_overlap_ratio, long begin, long end, StepSums& sums, ForceSink sink) {
#if EE_HAVE_LANE_KERNELS
  if (isa == KernelIsa::avx512)
    return chunk_avx512<ROLLING, TWIST, ENERGY>(P, pairs, cell, mat, dt, max_overlap_ratio, begin, end, sums, sink);
  if (isa == KernelIsa::avx2)
    return chunk_avx2<ROLLING, TWIST, ENERGY>(P, pairs, cell, mat, dt, max_overlap_ratio, begin, end, sums, sink);
#endif
  (void)isa, (void)P, (void)pairs, (void)cell, (void)mat, (void)dt, (void)max_overlap_ratio, (void)begin, (void)end,
      (void)sums, (void)sink;
  throw std::logic_error("pair_loop::lane_chunk: no lane kernel for this instruction set");
}

template void lane_chunk<false, false, false>(KernelIsa, const Particles&, PairList&, const PeriodicCell&,
                                     const Material&, double, double, long, long, StepSums&, ForceSink);
template void lane_chunk<false, false, true>(KernelIsa, const Particles&, PairList&, const PeriodicCell&,
                                     const Material&, double, double, long, long, StepSums&, ForceSink);
template void lane_chunk<false, true, false>(KernelIsa, const Particles&, PairList&, const PeriodicCell&,
                                     const Material&, double, double, long, long, StepSums&, ForceSink);
template void lane_chunk<false, true, true>(KernelIsa, const Particles&, PairList&, const PeriodicCell&,
                                     const Material&, double, double, long, long, StepSums&, ForceSink);
template void lane_chunk<true, false, false>(KernelIsa, const Particles&, PairList&, const PeriodicCell&,
                                     const Material&, double, double, long, long, StepSums&, ForceSink);
template void lane_chunk<true, false, true>(KernelIsa, const Particles&, PairList&, const PeriodicCell&,
                                     const Material&, double, double, long, long, StepSums&, ForceSink);
template void lane_chunk<true, true, false>(KernelIsa, const Particles&, PairList&, const PeriodicCell&,
                                     const Material&, double, double, long, long, StepSums&, ForceSink);
template void lane_chunk<true, true, true>(KernelIsa, const Particles&, PairList&, const PeriodicCell&,
                                     const Material&, double, double, long, long, StepSums&, ForceSink);

}  // namespace pair_loop

// ---- which instruction set --------------------------------------------------------------------

std::vector<std::string> kernel_isas_available() {
  std::vector<std::string> out{"sse2"};
#if EE_HAVE_LANE_KERNELS
  static const bool init = (__builtin_cpu_init(), true);  // may run before libgcc's own constructor
  static const bool avx2 = init && __builtin_cpu_supports("avx2");
  static const bool avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                             __builtin_cpu_supports("avx512vl");
  if (avx2) out.push_back("avx2");
  if (avx512) out.push_back("avx512");
#endif
  return out;
}

KernelIsa kernel_isa_of(const std::string& name) {
  if (name != "auto" && name != "sse2" && name != "avx2" && name != "avx512")
    throw InputError("kernel_isa = '" + name + "' is out of range: one of auto, sse2, avx2, avx512");
  const std::vector<std::string> have = kernel_isas_available();
  const std::string use = name == "auto" ? have.back() : name;
  if (std::find(have.begin(), have.end(), use) == have.end())
    throw InputError("kernel_isa = '" + name + "': this CPU runs only " + have.back() + " and below; use auto");
  return use == "avx512" ? KernelIsa::avx512 : use == "avx2" ? KernelIsa::avx2 : KernelIsa::sse2;
}

const char* kernel_isa_name(KernelIsa isa) {
  return isa == KernelIsa::avx512 ? "avx512" : isa == KernelIsa::avx2 ? "avx2" : "sse2";
}

}  // namespace ee
