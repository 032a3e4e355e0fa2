// Central-difference (leapfrog) update of velocities, spins and positions
// (thesis Eq. 3.3-3.5) in the deforming periodic cell.
#pragma once
#include "cell_kinematics.hpp"
#include "scene.hpp"

namespace ee {

struct IntegrationSums {
  double max_fluct_disp2_m2 = 0.0;  // max |x - F x_build|^2, for the rebuild criterion
  long first_nonfinite = -1;        // lowest particle index with a non-finite state
  double gravity_work_J = 0.0;
  double damping_work_J = 0.0;      // removed by local damping (numerical)
};

// v' += dt F/m (+ gravity), w += dt T/I, x = E_p x + dt v' (E_p: the cell's particle map). The fluctuating velocity v' is
// advanced by the contact forces alone: the affine field L x is imposed by the cell
// (the usual quasi-static DEM choice, also YADE's), so the kinetic energy in the energy
// balance is that of the fluctuations.
IntegrationSums integrate(Particles& P, const PeriodicCell& cell, const Mat3& F_since_build,
                          const std::vector<Vec3>& x_at_build, const Options& opt, double dt_s);

}  // namespace ee
