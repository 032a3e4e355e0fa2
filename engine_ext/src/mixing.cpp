#include "engine_ext/mixing.hpp"

namespace ee {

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

}  // namespace ee
