// bench/stream_floor.py runs this. The least a pair loop can touch per Verlet pair and step: its identity and constants (read),
// its history (read and written) and its force (written). ns per pair at a working set of the
// 2000- and 64,000-particle bench cases (3.33 pairs per particle), best of several sweeps.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>
struct Ident { int i, j; double kn, cn; };        // 24 B (the engine: 27 B)
struct Hist { double h[9]; };                      // 72 B
struct Force { double f[3]; };                     // 24 B
int main(int argc, char** argv) {
  const long n_particles = std::atol(argv[1]);
  const long m = static_cast<long>(n_particles * 3.33);
  const int sweeps = std::atoi(argv[2]);
  std::vector<Ident> id(m);
  std::vector<Hist> h(m);
  std::vector<Force> f(m);
  for (long p = 0; p < m; ++p) { id[p] = {int(p % n_particles), int((p * 7) % n_particles), 1.0 + p % 3, 0.5}; for (auto& v : h[p].h) v = 1e-3 * (p % 11); }
  double best = 1e30, sink = 0;
  for (int s = 0; s < sweeps; ++s) {
    const auto t0 = std::chrono::steady_clock::now();
    for (long p = 0; p < m; ++p) {
      const double a = id[p].kn * 1e-9, b = id[p].cn * 1e-9;
      double acc = 0;
      for (int k = 0; k < 9; ++k) { h[p].h[k] = h[p].h[k] * (1.0 - a) + b; acc += h[p].h[k]; }
      f[p].f[0] = acc; f[p].f[1] = -acc; f[p].f[2] = a * acc;
    }
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (dt < best) best = dt;
    sink += f[m / 2].f[0];
  }
  std::printf("particles %ld pairs %ld working set %.1f MB: %.2f ns per pair (best of %d) %g\n", n_particles, m,
              m * 120.0 / 1e6, best / m * 1e9, sweeps, sink);
}
