// Periodic triclinic cell: H (columns = cell vectors), its velocity gradient, the exact
// step map, image shifts, wrapping and re-flipping (model.md section 4). Each axis is periodic
// or not; along a non-periodic axis the cell is the domain (and its faces may be walls), and
// the particles are not carried by the affine field: a wall moves them.
#pragma once
#include <array>

#include "types.hpp"

namespace ee {

// exp(A) for a 3x3 matrix by scaling and squaring with a Taylor series.
Mat3 matrix_exponential(const Mat3& A);

class PeriodicCell {
 public:
  PeriodicCell() = default;
  PeriodicCell(const Mat3& H, std::array<bool, 3> periodic);

  const Mat3& H() const { return H_; }
  const Mat3& H_inv() const { return H_inv_; }
  double volume_m3() const { return H_.determinant(); }
  const std::array<bool, 3>& periodic() const { return periodic_; }

  // The map E of the last step (x_new = E x_old for the affine field) and its inverse.
  const Mat3& step_map() const { return E_; }
  const Mat3& step_map_inv() const { return E_inv_; }
  const Mat3& velocity_gradient() const { return L_; }
  bool fully_periodic() const { return all_periodic_; }

  // The particles' affine map over the last step: E on a fully periodic cell; otherwise E's block
  // of periodic axes (identity along the others). The same objects as E, E^-1 when fully periodic.
  const Mat3& particle_map() const { return all_periodic_ ? E_ : Ep_; }
  const Mat3& particle_map_inv() const { return all_periodic_ ? E_inv_ : Ep_inv_; }
  // The frame the affine field carries (for the rebuild criterion): H on a fully periodic cell,
  // otherwise the product of the particle maps since the cell was made.
  const Mat3& affine_frame() const { return all_periodic_ ? H_ : G_; }
  const Mat3& affine_frame_inv() const { return all_periodic_ ? H_inv_ : G_inv_; }

  // Prepares the step map for the coming step from a velocity gradient: E = exp(L dt),
  // rescaled so that det E = exp(tr L dt) to round-off (exactly 1 when tr L = 0).
  void set_velocity_gradient(const Mat3& L, double dt_s);
  // Prepares an explicit step map (strain-path controllers prescribe F(t+dt) F(t)^-1).
  // det_factor: the exact det E when the caller knows it (1 for isochoric paths); <= 0: det E.
  void set_step_map(const Mat3& E, double dt_s, double det_factor = -1.0);
  // H <- E H, then H is rescaled by the cube root of (prescribed volume / det H), a
  // correction of one round-off, so det H does not drift over 10^7 steps.
  // Called once per step after the particles moved.
  void advance();

  // Perpendicular width of the cell along axis a: V / |b x c|.
  double width_m(int axis) const;
  Vec3 fractional(const Vec3& x) const { return H_inv_ * x; }

  // Re-skews H by integer column operations to the least skewed equivalent cell
  // (as YADE's flipCell). Returns true if H changed. Physics is unchanged; the caller
  // must rewrap positions and rebuild image lists.
  bool flip();

  // Exact restore for checkpoints: H, the last step map, the prescribed volume and the frame.
  void restore(const Mat3& H, const Mat3& H_inv, const Mat3& E, double volume_target_m3, const Mat3& G,
               const Mat3& G_inv);
  double volume_target_m3() const { return volume_target_m3_; }
  void set_reported_velocity_gradient(const Mat3& L) { L_ = L; }  // checkpoints
  const Mat3& affine_frame_raw() const { return G_; }      // for checkpoints
  const Mat3& affine_frame_inv_raw() const { return G_inv_; }

  // A velocity gradient or step map may stretch and shear along non-periodic axes, but must
  // not carry the periodic vectors out of their plane: throws InputError naming the entry.
  void check_block_form(const Mat3& A, const char* what) const;

 private:
  void set_particle_map();

  Mat3 H_ = Mat3::Identity(), H_inv_ = Mat3::Identity();
  Mat3 L_ = Mat3::Zero(), E_ = Mat3::Identity(), E_inv_ = Mat3::Identity();
  Mat3 Ep_ = Mat3::Identity(), Ep_inv_ = Mat3::Identity(), G_ = Mat3::Identity(), G_inv_ = Mat3::Identity();
  std::array<bool, 3> periodic_{true, true, true};
  bool all_periodic_ = true;
  double volume_target_m3_ = 1.0;  // det H as the step maps prescribe it
  double det_factor_ = 1.0;        // prescribed det E of the coming step
};

}  // namespace ee
