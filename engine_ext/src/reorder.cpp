#include "engine_ext/reorder.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

namespace ee {

namespace {

// Spreads the low 10 bits of v so that two zero bits follow each (3-D Morton interleave).
std::uint32_t spread_bits(std::uint32_t v) {
  v &= 0x3ffu;
  v = (v | (v << 16)) & 0x030000ffu;
  v = (v | (v << 8)) & 0x0300f00fu;
  v = (v | (v << 4)) & 0x030c30c3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}

template <class T>
void permute_array(std::vector<T>& a, const std::vector<int>& order) {
  if (a.empty()) return;
  std::vector<T> b(order.size());
  for (size_t k = 0; k < order.size(); ++k) b[k] = a[order[k]];
  a = std::move(b);
}

}  // namespace

std::vector<int> morton_order(const PeriodicCell& cell, const Particles& P) {
  const size_t n = P.size();
  const Mat3& Hi = cell.H_inv();
  std::vector<std::uint64_t> key(n);
  for (size_t p = 0; p < n; ++p) {
    const Vec3 s = Hi * P.x[p];
    std::uint32_t q[3];
    for (int a = 0; a < 3; ++a) {
      const double f = s[a] - std::floor(s[a]);  // walled axes too: only an order is needed
      q[a] = static_cast<std::uint32_t>(std::min(1023.0, std::max(0.0, std::floor(f * 1024.0))));
    }
    const std::uint64_t m = spread_bits(q[0]) | (spread_bits(q[1]) << 1) | (spread_bits(q[2]) << 2);
    key[p] = (m << 32) | static_cast<std::uint32_t>(P.id[p]);
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return key[a] < key[b]; });
  return order;
}

void permute_particles(const std::vector<int>& order, Particles& P, PairList& pairs, WallContactList& walls) {
  const size_t n = order.size();
  std::vector<int> slot_of_old(n);
  for (size_t k = 0; k < n; ++k) slot_of_old[order[k]] = static_cast<int>(k);
  permute_array(P.radius_m, order); permute_array(P.mass_kg, order); permute_array(P.inertia_kg_m2, order);
  permute_array(P.inv_mass, order); permute_array(P.inv_inertia, order);
  permute_array(P.x, order); permute_array(P.v, order); permute_array(P.w, order);
  permute_array(P.force, order); permute_array(P.torque, order); permute_array(P.id, order);

  // Pairs: new slots, then (i, j) order again, which the rebuild's history lookup needs.
  const size_t m = pairs.size();
  for (size_t p = 0; p < m; ++p) { pairs.i[p] = slot_of_old[pairs.i[p]]; pairs.j[p] = slot_of_old[pairs.j[p]]; }
  std::vector<int> by(m);
  std::iota(by.begin(), by.end(), 0);
  std::sort(by.begin(), by.end(), [&](int a, int b) {
    return pairs.i[a] != pairs.i[b] ? pairs.i[a] < pairs.i[b] : pairs.j[a] < pairs.j[b];
  });
  permute_array(pairs.i, by); permute_array(pairs.j, by); permute_array(pairs.image, by); permute_array(pairs.history, by);
  permute_array(pairs.force_on_i, by);
  if (!pairs.torques.empty()) permute_array(pairs.torques, by);
  // The rebuild that follows makes these again (mix_pairs; the lists: prepare_gather).
  pairs.kn.clear(); pairs.cn.clear();
  pairs.gather_offset.clear(); pairs.gather_entry.clear();

  // Wall contacts: only the slots change; the list stays in (wall, id) order.
  for (auto& p : walls.particle) p = slot_of_old[p];
}

}  // namespace ee
