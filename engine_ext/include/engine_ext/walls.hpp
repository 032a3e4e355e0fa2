// Rigid walls (the Ig2 step for particle-wall contacts, in YADE's terms): their shapes, their
// controllers, their contact list and the geometry each contact hands to the kernel.
//   plane      any unit normal, pointing into the particle side; moves rigidly.
//   cell_face  the face s_axis = side of the cell H along a non-periodic axis; it moves and
//              turns with the cell, so six of them make a box that deforms with F(t).
//   cylinder   a thin tube of finite length (axis, radius, length): its inner and outer faces
//              and its two rim circles are contact surfaces; moves rigidly.
#pragma once
#include <limits>
#include <string>
#include <variant>
#include <vector>

#include "controllers.hpp"

#include "cell_kinematics.hpp"
#include "contact_kernel.hpp"
#include "scene.hpp"

namespace ee {

enum class WallShape : int { plane = 0, cell_face = 1, cylinder = 2 };

struct Wall {
  WallShape shape = WallShape::plane;
  Vec3 point_m = Vec3::Zero();   // plane: a point on it; cylinder: the centre of its lower rim
  Vec3 normal = Vec3::UnitZ();   // plane: into the particle side; cylinder: the axis (lower -> upper rim)
  int axis = 2, side = 0;        // cell_face: the face s_axis = side (0: normal along +grad s, 1: along -)
  double radius_m = 0.0;         // cylinder
  double length_m = std::numeric_limits<double>::infinity();  // cylinder, along the axis from point_m
  double young_Pa = 1e9;         // k_n,b = E_b d (Eq. 3.9)
  double mu = 0.0, mu_rolling = 0.0;
  bool no_slip = false, no_roll = false;  // particles touching it neither slide / roll on it
  Vec3 velocity_m_per_s = Vec3::Zero();   // plane, cylinder: over the coming step (set by the controller)
  double area_m2 = -1.0;         // for the wall stress; <= 0: derived where the geometry defines it
  void validate(const std::string& name) const;
};

// Wall controllers (WallVelocity, WallHold, WallProgram, WallServo): controllers.hpp, beside the
// cell's.

struct WallState {
  Wall wall;                        // geometry now and velocity of the coming step
  WallControl control = WallVelocity{};
  Vec3 point_prev_m = Vec3::Zero(); // point_m one step ago (plane, cylinder)
  Vec3 point_at_build_m = Vec3::Zero();
  // Sums over its contacts at the last force evaluation.
  Vec3 force_on_wall_N = Vec3::Zero();
  double normal_force_N = 0.0;      // sum of the normal components pushing on the wall (>= 0)
  double stiffness_N_per_m = 0.0;   // sum of k_n over touching contacts
  double area_m2 = -1.0;            // the area used for its stress (derived or given; <= 0: none)
};

// Typed identity of a contact, for messages and measures.
struct ContactRef {
  enum class Kind { none, pair, wall } kind = Kind::none;
  long index = -1;  // into the pair list or the wall-contact list
};

// Particle-wall candidates within reach at the last rebuild, sorted by (wall, particle). The
// history is carried across rebuilds by that identity.
struct WallContactList {
  std::vector<int> wall, particle;
  std::vector<ContactHistory> history;
  std::vector<Vec3> force_on_particle;  // at the last evaluation (the energy bookkeeping uses it)
  size_t size() const { return wall.size(); }
};

// The part of d across a unit axis (a cylinder's radial vector).
inline Vec3 across_axis(const Vec3& d, const Vec3& axis) { return d - d.dot(axis) * axis; }

// The plane of a cell face, from H and H^-1: unit normal into the cell and a point on it.
struct FacePlane { Vec3 normal, point_m; };
FacePlane cell_face_plane(const Mat3& H, const Mat3& H_inv, int axis, int side);

// Where a wall's surface is now and was one step ago, computed once per wall and step (a cell
// face's plane from H now and from E^-1 H before), so the contacts do not each recompute it.
struct WallPlacement {
  Vec3 point_now, point_before;    // plane, cell face: a point on it; cylinder: its lower rim's centre
  Vec3 normal_now, normal_before;  // plane, cell face: unit normal into the particle side; cylinder: its axis
};
WallPlacement wall_placement(const WallState& w, const PeriodicCell& cell);

// Geometry of particle (x, v fluctuating, spin, radius r) against one wall, over the last
// step. Returns false (g filled as far as known) when it is not touching.
bool wall_contact_geometry(const WallState& w, const WallPlacement& at, const PeriodicCell& cell, const Vec3& x,
                           const Vec3& v, const Vec3& spin, double r, double dt, ContactGeometry& g);

// Overlap of a particle with a wall now (<= 0: apart or out of the wall's reach).
double wall_overlap_m(const Wall& w, const WallPlacement& at, const Vec3& x, double r);

// A wall contact's arm now: from the particle's centre to the contact point (the middle of the overlap).
Vec3 wall_contact_arm_m(const Wall& w, const WallPlacement& at, const Vec3& x, double r);

// Candidates within r + skin of each wall (cylinders: radially, whatever the height), history
// carried from `old`; the list is in (wall, particle id) order.
void build_wall_contacts(const std::vector<WallState>& walls, const PeriodicCell& cell, const std::vector<Vec3>& x,
                         const std::vector<double>& radii, const std::vector<int>& id, double skin_m,
                         WallContactList& list);

// Upper bound of how far any point of wall w has moved towards or away from particles since the
// last rebuild (cell faces: from the cell columns then and now).
double wall_drift_since_build_m(const WallState& w, const Mat3& H, const Mat3& H_at_build);

// The area a wall's stress is taken over: given, else a cell face's parallelogram, or a plane's
// section of a cell periodic along two axes; <= 0 if neither.
double wall_area_m2(const Wall& w, const PeriodicCell& cell);


}  // namespace ee
