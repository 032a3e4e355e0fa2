// Measures of model.md section 6 that need the contact network: stress, coordination,
// fabric, sliding and rolling fractions, overlaps, energies. Computed on demand.
#pragma once
#include <vector>

#include "types.hpp"

namespace ee {

class Simulation;

struct ContactStats {
  long n_particles = 0, n_contacts = 0;  // force-carrying particle-particle contacts
  long n0 = 0, n1 = 0;                   // particles with 0 or 1 contact
  double Z = 0.0;                        // 2 Nc / Np (Eq. 2.6)
  double Zm = 0.0;                       // (2 Nc - N1) / (Np - N1 - N0) (Eq. 4.22)
  double sliding_fraction = 0.0, rolling_limit_fraction = 0.0;
  Mat3 fabric = Mat3::Zero();            // (1/Nc) sum n n (Eq. 2.8)
  double mean_overlap_ratio = 0.0, max_overlap_ratio = 0.0;  // s_n / d, d = mean pair diameter
  double mean_normal_force_N = 0.0;
  std::vector<int> contacts_per_particle;
};
ContactStats contact_stats(const Simulation& sim);

// Mean |net force| (contacts and gravity) over particles divided by the mean contact force
// (YADE's definition).
double unbalanced_force_ratio(const Simulation& sim);

// d sigma_aa / d eps_aa (Pa) of an affine deformation of the contact network:
// (1/V) sum_c k_n l_a^2 n_a^2. An upper bound of the true stiffness (no relaxation).
Vec3 affine_stiffness(const Simulation& sim);

// Love-Weber stress (compression-positive, Pa) of the particles whose centres lie in a region:
// -(1/V_region) sum over those particles of sum over their contacts (pairs and walls) of
// f (x) (x_contact - x_centre). The region is a box [lo, hi] in fractional coordinates of the
// cell (it deforms with the cell; a layer is lo = (0, 0, a), hi = (1, 1, b)) or, with
// fractional = false, in Cartesian coordinates (m).
struct Region {
  Vec3 lo = Vec3::Zero(), hi = Vec3::Ones();
  bool fractional = true;
};
struct RegionStress {
  Mat3 stress_Pa = Mat3::Zero();
  double volume_m3 = 0.0;
  long n_particles = 0;
};
RegionStress region_stress(const Simulation& sim, const Region& region);

// Stress from the walls of a closed box (every non-periodic axis bounded by two cell faces, no
// periodic axis): -(1/V) sum over wall contacts of f (x) x_contact, symmetrised; the average
// stress of the body the walls enclose. Throws InputError on another scene.
Mat3 boundary_stress(const Simulation& sim);

// Per wall: compression-positive normal stress F_n / A (NaN without an area) and the force on it.
struct WallStress {
  double normal_stress_Pa;
  double area_m2;
  Vec3 force_on_wall_N;
};
std::vector<WallStress> wall_stresses(const Simulation& sim);

struct EnergyState {
  double kinetic_J = 0.0;          // of the fluctuating motion, translation + rotation
  double elastic_J = 0.0;          // normal + tangential + rolling springs
  double elastic_normal_J = 0.0, elastic_tangential_J = 0.0, elastic_rolling_J = 0.0;
};
EnergyState energy_state(const Simulation& sim);

}  // namespace ee
