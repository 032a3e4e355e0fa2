#include "engine_ext/cell_kinematics.hpp"

#include <Eigen/LU>
#include <cmath>

namespace ee {

Mat3 matrix_exponential(const Mat3& A) {
  const double norm = A.cwiseAbs().rowwise().sum().maxCoeff();
  int squarings = 0;
  if (norm > 0.25) squarings = static_cast<int>(std::ceil(std::log2(norm / 0.25)));
  const Mat3 B = A / std::ldexp(1.0, squarings);
  Mat3 result = Mat3::Identity(), term = Mat3::Identity();
  for (int k = 1; k <= 14; ++k) {  // ||B|| <= 1/4: 14 terms reach round-off
    term = term * B / k;
    result += term;
  }
  for (int s = 0; s < squarings; ++s) result = result * result;
  return result;
}

PeriodicCell::PeriodicCell(const Mat3& H, std::array<bool, 3> periodic) : H_(H), periodic_(periodic) {
  const double det = H.determinant();
  if (!std::isfinite(det) || det <= 0.0)
    throw InputError("cell_H: determinant = " + std::to_string(det) +
                     "; the cell vectors (columns) must be finite and right-handed (det > 0)");
  H_inv_ = H_.inverse();
  volume_target_m3_ = det;
  all_periodic_ = periodic[0] && periodic[1] && periodic[2];
  // A periodic vector must not reach along a non-periodic axis (the walls there would cut it).
  for (int a = 0; a < 3; ++a)
    for (int c = 0; c < 3; ++c)
      if (periodic[a] && !periodic[c] && std::abs(H(c, a)) > 1e-12 * H.col(a).norm())
        throw InputError("cell_H: periodic cell vector " + std::to_string(a) + " has a component " +
                         std::to_string(H(c, a)) + " m along the non-periodic axis " + std::to_string(c) +
                         "; allowed: 0");
}

void PeriodicCell::check_block_form(const Mat3& A, const char* what) const {
  // Along a non-periodic axis the cell may stretch and shear over the periodic ones, but must
  // not carry the periodic vectors out of their plane (row non-periodic, column periodic = 0).
  if (all_periodic_) return;
  for (int c = 0; c < 3; ++c)
    for (int b = 0; b < 3; ++b)
      if (!periodic_[c] && periodic_[b] && A(c, b) != 0.0)
        throw InputError(std::string(what) + "(" + std::to_string(c) + ", " + std::to_string(b) + ") = " +
                         std::to_string(A(c, b)) + ": must be 0 (row of a non-periodic axis, column of a periodic one)");
}

void PeriodicCell::set_particle_map() {
  if (all_periodic_) return;
  Ep_.setIdentity();
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      if (periodic_[a] && periodic_[b]) Ep_(a, b) = E_(a, b);
  Ep_inv_ = Ep_.inverse();
}

void PeriodicCell::set_velocity_gradient(const Mat3& L, double dt_s) {
  if (!L.allFinite()) throw InputError("velocity_gradient: must be finite");
  check_block_form(L, "velocity_gradient");
  L_ = L;
  Mat3 E = matrix_exponential(L * dt_s);
  // Remove the truncation/round-off bias of det E so that det H does not drift.
  E *= std::cbrt(std::exp(L.trace() * dt_s) / E.determinant());
  E_ = E;
  E_inv_ = E.inverse();
  det_factor_ = std::exp(L.trace() * dt_s);
  set_particle_map();
}

void PeriodicCell::set_step_map(const Mat3& E, double dt_s, double det_factor) {
  if (!E.allFinite() || E.determinant() <= 0.0) throw InputError("step_map: must be finite with det > 0");
  check_block_form(E, "step_map");
  E_ = E;
  E_inv_ = E.inverse();
  L_ = (E - Mat3::Identity()) / dt_s;  // first-order estimate, for reporting only
  det_factor_ = det_factor > 0 ? det_factor : E.determinant();
  set_particle_map();
}

void PeriodicCell::advance() {
  volume_target_m3_ *= det_factor_;
  H_ = E_ * H_;
  const double fix = std::cbrt(volume_target_m3_ / H_.determinant());
  H_ *= fix;
  H_inv_ = H_inv_ * E_inv_ / fix;
  if (!all_periodic_) {
    G_ = Ep_ * G_;
    G_inv_ = G_inv_ * Ep_inv_;
  }
}

void PeriodicCell::restore(const Mat3& H, const Mat3& H_inv, const Mat3& E, double volume_target_m3, const Mat3& G,
                           const Mat3& G_inv) {
  H_ = H;
  H_inv_ = H_inv;  // as accumulated, not recomputed: keeps a resumed run bitwise identical
  E_ = E;
  E_inv_ = E.inverse();
  volume_target_m3_ = volume_target_m3;
  G_ = G;
  G_inv_ = G_inv;
  set_particle_map();
}

double PeriodicCell::width_m(int axis) const {
  const Vec3 b = H_.col((axis + 1) % 3), c = H_.col((axis + 2) % 3);
  return volume_m3() / b.cross(c).norm();
}

bool PeriodicCell::flip() {
  bool changed = false;
  for (int pass = 0; pass < 4; ++pass) {
    bool any = false;
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) {
        if (i == j || !periodic_[i] || !periodic_[j]) continue;
        const Vec3 ai = H_.col(i);
        // Flip only past a tilt of 0.55 (hysteresis), so a cell sheared back and forth
        // around 0.5 does not flip on every rebuild.
        const double ratio = H_.col(j).dot(ai) / ai.squaredNorm();
        const double n = std::abs(ratio) > 0.55 ? std::round(ratio) : 0.0;
        if (n != 0.0) {
          H_.col(j) -= n * ai;
          any = true;
        }
      }
    if (!any) break;
    changed = true;
  }
  if (changed) H_inv_ = H_.inverse();
  return changed;
}

}  // namespace ee
