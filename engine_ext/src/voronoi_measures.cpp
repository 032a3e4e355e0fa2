#include "engine_ext/voronoi_measures.hpp"

#include <voro++/voro++.hh>

#include <cmath>

#include "engine_ext/simulation.hpp"

namespace ee {

std::vector<double> centroid_distances(const Simulation& sim) {
  const auto& P = sim.P;
  const size_t n = P.size();
  std::vector<double> out(n, std::nan(""));
  const Mat3& H = sim.cell.H();
  // Rotation R with R a = (|a|, 0, 0) and R b in the xy-plane: Voro++'s periodic form.
  const Vec3 e1 = H.col(0).normalized();
  const Vec3 e2 = (H.col(1) - H.col(1).dot(e1) * e1).normalized();
  const Vec3 e3 = e1.cross(e2);
  Mat3 R;
  R.row(0) = e1.transpose(); R.row(1) = e2.transpose(); R.row(2) = e3.transpose();
  const Mat3 B = R * H;
  const int blocks = std::max(1, static_cast<int>(std::cbrt(n / 5.0)));
  voro::voronoicell c;
  if (sim.cell.periodic()[2]) {
    voro::container_periodic_poly con(B(0, 0), B(0, 1), B(1, 1), B(0, 2), B(1, 2), B(2, 2), blocks, blocks, blocks, 8);
    for (size_t p = 0; p < n; ++p) {
      const Vec3 x = R * P.x[p];
      con.put(static_cast<int>(p), x[0], x[1], x[2], P.radius_m[p]);
    }
    voro::c_loop_all_periodic loop(con);
    if (loop.start()) do {
        if (con.compute_cell(c, loop)) {
          double cx, cy, cz;
          c.centroid(cx, cy, cz);  // relative to the particle centre
          out[loop.pid()] = std::sqrt(cx * cx + cy * cy + cz * cz);
        }
      } while (loop.inc());
  } else {
    // Periodic in x and y, bounded in z by horizontal plane walls or by the cell's z faces.
    if (!sim.cell.periodic()[0] || !sim.cell.periodic()[1] || H(0, 1) != 0 || H(1, 0) != 0)
      throw InputError("centroid_distances: needs a cell periodic along all axes, or along x and y (axis-aligned) with "
                       "walls bounding z");
    double zmin = 1e300, zmax = -1e300;
    int bounds = 0;
    for (const auto& w : sim.walls) {
      double z;
      if (w.wall.shape == WallShape::plane && std::abs(std::abs(w.wall.normal[2]) - 1.0) < 1e-12) z = w.wall.point_m[2];
      else if (w.wall.shape == WallShape::cell_face && w.wall.axis == 2) z = w.wall.side == 0 ? 0.0 : H(2, 2);
      else continue;
      zmin = std::min(zmin, z);
      zmax = std::max(zmax, z);
      ++bounds;
    }
    if (bounds < 2) throw InputError("centroid_distances: a z-bounded cell needs a bottom and a top wall");
    voro::container_poly con(0.0, H(0, 0), 0.0, H(1, 1), zmin, zmax, blocks, blocks, blocks, true, true, false, 8);
    for (size_t p = 0; p < n; ++p) con.put(static_cast<int>(p), P.x[p][0], P.x[p][1], P.x[p][2], P.radius_m[p]);
    voro::c_loop_all loop(con);
    if (loop.start()) do {
        if (con.compute_cell(c, loop)) {
          double cx, cy, cz;
          c.centroid(cx, cy, cz);
          out[loop.pid()] = std::sqrt(cx * cx + cy * cy + cz * cz);
        }
      } while (loop.inc());
  }
  return out;
}

}  // namespace ee
