#include "engine_ext/walls.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace ee {

void Wall::validate(const std::string& name) const {
  require(shape == WallShape::plane || shape == WallShape::cell_face || shape == WallShape::cylinder,
          name + ".shape", static_cast<int>(shape), "0 (plane), 1 (cell_face) or 2 (cylinder)");
  require(point_m.allFinite(), name + ".point_m", 0, "finite");
  require(velocity_m_per_s.allFinite(), name + ".velocity_m_per_s", 0, "finite");
  require(std::isfinite(young_Pa) && young_Pa > 0, name + ".young_Pa", young_Pa, "(0, inf)");
  require(std::isfinite(mu) && mu >= 0, name + ".mu", mu, "[0, inf)");
  require(std::isfinite(mu_rolling) && mu_rolling >= 0, name + ".mu_rolling", mu_rolling, "[0, inf)");
  require(!std::isnan(area_m2), name + ".area_m2", area_m2, "a number (<= 0: derived)");
  if (shape == WallShape::cell_face) {
    require(axis >= 0 && axis <= 2, name + ".axis", axis, "0, 1 or 2");
    require(side == 0 || side == 1, name + ".side", side, "0 or 1");
  } else {
    require(normal.allFinite() && std::abs(normal.norm() - 1.0) < 1e-9, name + ".normal", normal.norm(),
            "|normal| = 1");
  }
  if (shape == WallShape::cylinder) {
    require(std::isfinite(radius_m) && radius_m > 0, name + ".radius_m", radius_m, "(0, inf)");
    require(length_m > 0, name + ".length_m", length_m, "(0, inf]");
  }
}

FacePlane cell_face_plane(const Mat3& H, const Mat3& H_inv, int axis, int side) {
  // s_axis = H^-1 x: its gradient (row `axis` of H^-1) is normal to the face; side 1 passes
  // through the end of cell vector `axis`.
  const Vec3 grad = H_inv.row(axis).transpose();
  const Vec3 n = grad / grad.norm();
  if (side == 0) return {n, Vec3::Zero()};
  return {Vec3(-n), Vec3(H.col(axis))};
}

namespace {

// Signed distance of x from the wall's surface (>= 0 on the particle side) and the unit normal
// pointing from the surface into the particle side, for the surface placed at (point, normal).
// A cylinder is a tube of zero thickness: within its length a particle touches the inner or the
// outer face (whichever side its centre is on), beyond an end the rim circle of that end. The
// three meet continuously, so a particle straddling the tube below a rising rim is pushed off by
// the rim edge instead of meeting the inner face deep inside it when its centre passes the rim.
// in_reach false: a centre on a cylinder's axis (no wall point is nearest; it is R away anyway).
struct Surface {
  double gap_m;
  Vec3 normal;  // into the particle side
  bool in_reach;
};

Surface surface_at(const Wall& w, const Vec3& point, const Vec3& normal, const Vec3& x) {
  if (w.shape != WallShape::cylinder) return {(x - point).dot(normal), normal, true};  // plane, cell face
  const Vec3 d = x - point;
  const double axial = d.dot(normal);
  const Vec3 radial = across_axis(d, normal);
  const double rho = radial.norm();
  if (!(rho > 0.0)) return {w.radius_m, Vec3(Vec3::Zero()), false};
  const Vec3 u = radial / rho;
  if (axial >= 0.0 && axial <= w.length_m)
    return rho < w.radius_m ? Surface{w.radius_m - rho, Vec3(-u), true} : Surface{rho - w.radius_m, u, true};
  const double end = axial < 0.0 ? 0.0 : w.length_m;
  const Vec3 from_rim = (axial - end) * normal + (rho - w.radius_m) * u;
  const double dist = from_rim.norm();
  return {dist, dist > 0.0 ? Vec3(from_rim / dist) : Vec3(-u), true};
}

}  // namespace

WallPlacement wall_placement(const WallState& ws, const PeriodicCell& cell) {
  const Wall& w = ws.wall;
  if (w.shape != WallShape::cell_face) return {w.point_m, ws.point_prev_m, w.normal, w.normal};
  const FacePlane now = cell_face_plane(cell.H(), cell.H_inv(), w.axis, w.side);
  const FacePlane before = cell_face_plane(cell.step_map_inv() * cell.H(), cell.H_inv() * cell.step_map(), w.axis,
                                           w.side);
  return {now.point_m, before.point_m, now.normal, before.normal};
}

double wall_overlap_m(const Wall& w, const WallPlacement& at, const Vec3& x, double r) {
  const Surface s = surface_at(w, at.point_now, at.normal_now, x);
  return s.in_reach ? r - s.gap_m : 0.0;
}

Vec3 wall_contact_arm_m(const Wall& w, const WallPlacement& at, const Vec3& x, double r) {
  const Surface s = surface_at(w, at.point_now, at.normal_now, x);
  return (r - 0.5 * std::max(r - s.gap_m, 0.0)) * Vec3(-s.normal);
}

bool wall_contact_geometry(const WallState& ws, const WallPlacement& at, const PeriodicCell& cell, const Vec3& x,
                           const Vec3& v, const Vec3& spin, double r, double dt, ContactGeometry& g) {
  const Wall& w = ws.wall;
  const Mat3& Einv = cell.particle_map_inv();
  const bool affine = !Einv.isIdentity(0.0);
  const Vec3 x_old = affine ? Vec3(Einv * (x - dt * v)) : Vec3(x - dt * v);
  const Surface now = surface_at(w, at.point_now, at.normal_now, x);
  const Surface before = surface_at(w, at.point_before, at.normal_before, x_old);
  g.overlap_ = r - now.gap_m;
  g.overlap_prev_ = r - before.gap_m;
  g.n_ = -now.normal;  // from the particle towards the wall
  g.n_old_ = before.in_reach ? Vec3(-before.normal) : g.n_;
  g.lever1_ = r - 0.5 * std::max(g.overlap_, 0.0);
  g.lever2_ = 0.0;  // the wall takes no torque
  g.rolling_radius_ = rolling_radius(g.lever1_);
  // Displacement of the wall's surface at the contact point over the step.
  const Vec3 xc = x + g.lever1_ * g.n_;
  const Vec3 wall_disp = w.shape == WallShape::cell_face ? Vec3(xc - cell.step_map_inv() * xc)
                                                         : Vec3(w.point_m - ws.point_prev_m);
  g.dl_ = wall_disp - (x - x_old);
  g.imposed_dl_ = wall_disp - ((x - dt * v) - x_old);  // the wall's motion less the particle's affine drag
  g.spin1_ = spin;
  g.spin2_.setZero();
  return now.in_reach && g.overlap_ > 0.0;
}

void build_wall_contacts(const std::vector<WallState>& walls, const PeriodicCell& cell, const std::vector<Vec3>& x,
                         const std::vector<double>& radii, const std::vector<int>& id, double skin_m,
                         WallContactList& list) {
  WallContactList next;
  std::vector<int> slot_of_id(id.size());
  for (size_t p = 0; p < id.size(); ++p) slot_of_id[id[p]] = static_cast<int>(p);
  size_t old = 0;
  for (size_t k = 0; k < walls.size(); ++k) {
    const Wall& w = walls[k].wall;
    const WallPlacement at = wall_placement(walls[k], cell);
    for (size_t pid = 0; pid < x.size(); ++pid) {  // in id order, so the list's sums are too
      const size_t p = static_cast<size_t>(slot_of_id[pid]);
      const double r = radii[p];
      bool candidate;
      if (w.shape == WallShape::cylinder) {  // radially within reach of either face, at any height (it moves
        const double rho = across_axis(x[p] - w.point_m, w.normal).norm();   // along its axis)
        candidate = std::abs(rho - w.radius_m) < r + skin_m;
      } else {
        candidate = surface_at(w, at.point_now, at.normal_now, x[p]).gap_m < r + skin_m;
      }
      if (!candidate) continue;
      next.wall.push_back(static_cast<int>(k));
      next.particle.push_back(static_cast<int>(p));
      while (old < list.size() && (list.wall[old] < static_cast<int>(k) ||
                                   (list.wall[old] == static_cast<int>(k) && id[list.particle[old]] < static_cast<int>(pid))))
        ++old;
      const bool same = old < list.size() && list.wall[old] == static_cast<int>(k) &&
                        list.particle[old] == static_cast<int>(p);
      next.history.push_back(same ? list.history[old] : ContactHistory());
      next.force_on_particle.push_back(same ? list.force_on_particle[old] : Vec3(Vec3::Zero()));
    }
  }
  list = std::move(next);
}

double wall_drift_since_build_m(const WallState& ws, const Mat3& H, const Mat3& H_at_build) {
  const Wall& w = ws.wall;
  const Vec3 d = w.point_m - ws.point_at_build_m;
  switch (w.shape) {
    case WallShape::plane:
      return std::abs(d.dot(w.normal));
    case WallShape::cylinder:
      return across_axis(d, w.normal).norm();
    case WallShape::cell_face: {
      // A face point H s (s in [0,1]^3) moved by (H - H_b) s: at most the sum of the column moves.
      double bound = 0.0;
      for (int c = 0; c < 3; ++c) bound += (H.col(c) - H_at_build.col(c)).norm();
      return bound;
    }
  }
  return 0.0;
}

double wall_area_m2(const Wall& w, const PeriodicCell& cell) {
  if (w.area_m2 > 0) return w.area_m2;
  const Mat3& H = cell.H();
  if (w.shape == WallShape::cell_face)
    return H.col((w.axis + 1) % 3).cross(H.col((w.axis + 2) % 3)).norm();
  if (w.shape == WallShape::plane) {
    int per[3], n = 0;
    for (int a = 0; a < 3; ++a) if (cell.periodic()[a]) per[n++] = a;
    if (n != 2) return -1.0;
    const Vec3 c = H.col(per[0]).cross(H.col(per[1]));
    const double cosine = std::abs(c.normalized().dot(w.normal));
    return cosine > 1e-12 ? c.norm() / cosine : -1.0;
  }
  return -1.0;
}

}  // namespace ee
