#include "engine_ext/neighbor_search.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace ee {

size_t PairList::bytes() const {
  return i.capacity() * sizeof(int) * 2 + image.capacity() * sizeof(Image) + kn.capacity() * sizeof(double) * 2 +
         history.capacity() * sizeof(ContactHistory) + force_on_i.capacity() * sizeof(Vec3) +
         torques.capacity() * sizeof(Torques) +
         gather_offset.capacity() * sizeof(int) + gather_entry.capacity() * sizeof(int);
}

void wrap_positions(const PeriodicCell& cell, std::vector<Vec3>& x) {
  const Mat3& H = cell.H();
  const Mat3& Hi = cell.H_inv();
  const auto& per = cell.periodic();
#pragma omp parallel for schedule(static)
  for (long p = 0; p < static_cast<long>(x.size()); ++p) {
    Vec3 s = Hi * x[p];
    for (int a = 0; a < 3; ++a) s[a] = per[a] ? s[a] - std::floor(s[a]) : s[a];
    x[p] = H * s;
  }
}

void NeighborSearch::build(const PeriodicCell& cell, const Particles& P, PairList& pairs) {
  const long n = static_cast<long>(P.size());
  const auto& per = cell.periodic();
  // Bins in fractional coordinates: a bin's perpendicular width is >= cutoff, so every
  // neighbour within the cutoff lies in the 27 surrounding bins, whatever the skew.
  int nb[3];
  for (int a = 0; a < 3; ++a) {
    nb[a] = std::max(1, static_cast<int>(std::floor(cell.width_m(a) / cutoff_m)));
    if (per[a] && nb[a] < 3)
      throw InputError("cell width along axis " + std::to_string(a) + " = " + std::to_string(cell.width_m(a)) +
                       " m is below 3 x cutoff (" + std::to_string(3 * cutoff_m) +
                       " m = 3 x (2 r_max + skin)); use a larger cell");
  }
  const Mat3& Hi = cell.H_inv();
  std::vector<int> bin_of(n);
  std::vector<Vec3i> bin3(n);
  for (long p = 0; p < n; ++p) {
    const Vec3 s = Hi * P.x[p];
    Vec3i b;
    for (int a = 0; a < 3; ++a) {
      int k = static_cast<int>(std::floor(s[a] * nb[a]));
      b[a] = std::min(std::max(k, 0), nb[a] - 1);  // clamps round-off, and non-periodic axes
    }
    bin3[p] = b;
    bin_of[p] = (b[2] * nb[1] + b[1]) * nb[0] + b[0];
  }
  const int nbins = nb[0] * nb[1] * nb[2];
  std::vector<int> start(nbins + 1, 0), members(n);
  for (long p = 0; p < n; ++p) ++start[bin_of[p] + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (long p = 0; p < n; ++p) members[fill[bin_of[p]]++] = static_cast<int>(p);
  }

  // Candidate pairs per particle i (j > i), found in parallel, then concatenated in i order.
  const Mat3& H = cell.H();
  const double skin = skin_m;
  std::vector<std::vector<std::pair<int, Image>>> found(n);
#pragma omp parallel for schedule(dynamic, 64)
  for (long ip = 0; ip < n; ++ip) {
    auto& out = found[ip];
    const Vec3i b = bin3[ip];
    int offsets[3][3], counts[3];
    for (int a = 0; a < 3; ++a) {  // distinct neighbouring bins along each axis
      counts[a] = 0;
      for (int d = -1; d <= 1; ++d) {
        const int k = b[a] + d;
        if (!per[a] && (k < 0 || k >= nb[a])) continue;
        offsets[a][counts[a]++] = d;
        if (nb[a] == 1) break;
      }
    }
    for (int cz = 0; cz < counts[2]; ++cz)
      for (int cy = 0; cy < counts[1]; ++cy)
        for (int cx = 0; cx < counts[0]; ++cx) {
          const int d[3] = {offsets[0][cx], offsets[1][cy], offsets[2][cz]};
          int k[3];
          Image img;
          for (int a = 0; a < 3; ++a) {
            int kk = b[a] + d[a];
            int shift = 0;
            if (per[a]) {
              if (kk < 0) { kk += nb[a]; shift = -1; }
              else if (kk >= nb[a]) { kk -= nb[a]; shift = 1; }
            }
            k[a] = kk;
            img[a] = static_cast<signed char>(shift);
          }
          const Vec3 shift_m = H * img.cast<double>();
          const int bin = (k[2] * nb[1] + k[1]) * nb[0] + k[0];
          for (int m = start[bin]; m < start[bin + 1]; ++m) {
            const int jp = members[m];
            if (P.id[jp] <= P.id[ip]) continue;  // each pair once, i the lower id
            const Vec3 l = P.x[jp] + shift_m - P.x[ip];
            const double reach = P.radius_m[ip] + P.radius_m[jp] + skin;
            if (l.squaredNorm() < reach * reach) out.emplace_back(jp, img);
          }
        }
    std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  }

  // Concatenate, look up surviving history from the old list (both sorted by (i, j)).
  PairList next;
  size_t total = 0;
  for (const auto& f : found) total += f.size();
  next.i.reserve(total); next.j.reserve(total); next.image.reserve(total); next.history.reserve(total);
  size_t old = 0;
  for (long ip = 0; ip < n; ++ip)
    for (const auto& [jp, img] : found[ip]) {
      next.i.push_back(static_cast<int>(ip));
      next.j.push_back(jp);
      next.image.push_back(img);
      while (old < pairs.size() && (pairs.i[old] < ip || (pairs.i[old] == ip && pairs.j[old] < jp))) ++old;
      if (old < pairs.size() && pairs.i[old] == ip && pairs.j[old] == jp && pairs.history[old].active)
        next.history.push_back(pairs.history[old]);
      else
        next.history.emplace_back();
    }
  // Previous-step forces follow their pairs (the energy bookkeeping uses them).
  const size_t m = next.size();
  next.force_on_i.assign(m, Vec3::Zero());
  old = 0;
  for (size_t p = 0; p < m; ++p) {
    while (old < pairs.size() && (pairs.i[old] < next.i[p] || (pairs.i[old] == next.i[p] && pairs.j[old] < next.j[p]))) ++old;
    if (old < pairs.size() && pairs.i[old] == next.i[p] && pairs.j[old] == next.j[p] && old < pairs.force_on_i.size())
      next.force_on_i[p] = pairs.force_on_i[old];
  }
  check_pair_order(next, P.id);  // the gather lists and torques: prepare_gather, when a step needs them
  pairs = std::move(next);
  x_at_build = P.x;
  H_at_build_inv = cell.affine_frame_inv();
  cell_H_at_build = cell.H();
  ++rebuilds;
}

void build_gather_lists(PairList& pairs, const std::vector<int>& id) {
  const size_t n = id.size();
  const size_t m = pairs.size();
  pairs.gather_offset.assign(n + 1, 0);
  for (size_t p = 0; p < m; ++p) { ++pairs.gather_offset[pairs.i[p] + 1]; ++pairs.gather_offset[pairs.j[p] + 1]; }
  std::partial_sum(pairs.gather_offset.begin(), pairs.gather_offset.end(), pairs.gather_offset.begin());
  pairs.gather_entry.resize(2 * m);
  std::vector<int> fill(pairs.gather_offset.begin(), pairs.gather_offset.end() - 1);
  for (size_t p = 0; p < m; ++p) {
    pairs.gather_entry[fill[pairs.i[p]]++] = static_cast<int>(2 * p);
    pairs.gather_entry[fill[pairs.j[p]]++] = static_cast<int>(2 * p + 1);
  }
  // Each particle's entries by its partner's id: the order in which its force is summed is
  // then independent of the slot order. (In id-ordered slots this is already the order, as
  // the pairs are sorted by (i, j) and i < j.)
  auto partner = [&](int e) { return id[(e & 1) ? pairs.i[e >> 1] : pairs.j[e >> 1]]; };
  for (size_t q = 0; q < n; ++q) {
    int* b = pairs.gather_entry.data() + pairs.gather_offset[q];
    int* e = pairs.gather_entry.data() + pairs.gather_offset[q + 1];
    for (int* a = b + 1; a < e; ++a)  // insertion sort: a dozen entries, mostly in order
      for (int* c = a; c > b && partner(c[-1]) > partner(c[0]); --c) std::swap(c[-1], c[0]);
  }
  check_pair_order(pairs, id);  // the one definition of "the sort had nothing to do"
}

void check_pair_order(PairList& pairs, const std::vector<int>& id) {
  // The partner id each particle met last in pair order; in order iff they never decrease, that
  // is iff build_gather_lists' sort by partner id leaves every particle's entries as they are.
  std::vector<int> last(id.size(), -1);
  bool in_order = true;
  for (size_t p = 0; p < pairs.size() && in_order; ++p) {
    const int i = pairs.i[p], j = pairs.j[p];
    in_order = id[j] >= last[i] && id[i] >= last[j];
    last[i] = id[j];
    last[j] = id[i];
  }
  pairs.gather_in_pair_order = in_order;
}

void prepare_gather(PairList& pairs, const std::vector<int>& id) {
  if (pairs.gather_offset.size() != id.size() + 1) build_gather_lists(pairs, id);
  if (pairs.torques.size() != pairs.size()) pairs.torques.assign(pairs.size(), PairList::Torques());
}

void release_gather(PairList& pairs) {
  for (auto* v : {&pairs.gather_offset, &pairs.gather_entry}) { v->clear(); v->shrink_to_fit(); }
  pairs.torques.clear();
  pairs.torques.shrink_to_fit();
}

bool NeighborSearch::needs_rebuild(const PeriodicCell& cell, double max_fluct_disp_m, double max_wall_drift_m) const {
  const Mat3 F = cell.affine_frame() * H_at_build_inv;  // affine deformation since the build
  const double affine_m = (F - Mat3::Identity()).norm() * cutoff_m;
  return 2.0 * max_fluct_disp_m + affine_m >= skin_m || max_fluct_disp_m + max_wall_drift_m >= skin_m;
}

}  // namespace ee
