// bench/stream_floor.py runs this. What a pair loop must touch per Verlet pair and step, and no
// more: stream the pair's identity (8 B) and constants (16 B), read and write its history (72 B),
// write its force (24 B) and torques (48 B); with particle reads on, also read x, v, w of i and j
// (72 B each) through the engine's own pair list (a file: n, m, then m (i, j), then m flags).
// Usage: pair_stream_floor PAIRS_FILE SWEEPS PARTICLE_READS(0|1); prints ns per pair, best of SWEEPS.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>
struct V { double a[3]; };
struct Hist { double h[9]; };
struct Tq { V ti, tj; };
int main(int argc, char** argv) {
  FILE* f = std::fopen(argv[1], "rb");
  int hdr[2]; if (std::fread(hdr, 4, 2, f) != 2) return 1;
  const int n = hdr[0], m = hdr[1];
  std::vector<int> ij(2 * m), act(m);
  if (std::fread(ij.data(), 4, 2 * m, f) != size_t(2 * m)) return 1;
  if (std::fread(act.data(), 4, m, f) != size_t(m)) return 1;
  std::fclose(f);
  const int sweeps = std::atoi(argv[2]);
  const bool particles = std::atoi(argv[3]) != 0;
  std::vector<V> x(n), v(n), w(n);
  for (int p = 0; p < n; ++p) for (int c = 0; c < 3; ++c) { x[p].a[c] = 1e-3 * ((p * 7 + c) % 101); v[p].a[c] = 1e-4 * c; w[p].a[c] = 1e-2 * c; }
  std::vector<double> kn(m, 1.0), cn(m, 0.5);
  std::vector<Hist> h(m); std::vector<V> fo(m); std::vector<Tq> tq(m);
  for (auto& q : h) for (auto& e : q.h) e = 1e-3;
  double best = 1e30, sink = 0;
  for (int s = 0; s < sweeps; ++s) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int p = 0; p < m; ++p) {
      const int i = ij[2 * p], j = ij[2 * p + 1];
      double a = kn[p] * 1e-9, b = cn[p] * 1e-9;
      if (particles) {
        double d2 = 0, dv = 0, dw = 0;
        for (int c = 0; c < 3; ++c) {
          const double l = x[j].a[c] - x[i].a[c];
          d2 += l * l; dv += l * (v[j].a[c] - v[i].a[c]); dw += w[j].a[c] + w[i].a[c];
        }
        if (d2 > 1e9) continue;  // never: keeps the reads
        a += 1e-12 * dv; b += 1e-12 * dw;
      }
      double acc = 0;
      for (int k = 0; k < 9; ++k) { h[p].h[k] = h[p].h[k] * (1.0 - a) + b; acc += h[p].h[k]; }
      fo[p].a[0] = acc; fo[p].a[1] = -acc; fo[p].a[2] = a * acc;
      tq[p].ti.a[0] = acc; tq[p].tj.a[2] = b;
    }
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (dt < best) best = dt;
    sink += fo[m / 2].a[0];
  }
  std::printf("%s particles %d pairs %d particle reads %d: %.2f ns per pair %g\n", argv[1], n, m, int(particles), best / m * 1e9, sink);
}
