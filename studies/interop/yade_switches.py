"""Switches of YADE's reference law for the cross-engine trace (verify/crossengine_trace.py):
each turns off, on the YADE side, one term in which YADE's CohFrictMat run differs from
engine_ext (and the thesis), so that switching it off in both engines leaves the two the same.
Used inside yade by studies/interop/yade_reference.py (build_scene, CyclicShear); the defaults
there are YADE's own behaviour.

* affine_spin = False: YADE's NewtonIntegrator adds the spin of every change dL of velGrad
  (the axial vector of skew(dL), half the curl of the field dL x) to every particle's angVel
  (homoDeform >= 1). engine_ext has no such term: its spins come from the torques only.
  `remove_affine_spin` takes it off again before NewtonIntegrator.
* rolling_radius = 'levers': YADE's kr = alphaKr R1 R2 ks and its caps etaRoll R F_n use the
  radii; engine_ext's R_r comes from the lever arms l_i = R_i - s/2 (Eq. 3.18), a relative s/R.
  `LeverRollingRadius` sets engine_ext's values per contact before each InteractionLoop (a
  Python loop over the contacts: slow, for trace runs only).
"""


def remove_affine_spin(dL10):
    """Called just before NewtonIntegrator, after velGrad went from L_{n-1} to L_n with
    dL10 = L_n[1,0] - L_{n-1}[1,0] (simple shear gamma_xy: the only entry). NewtonIntegrator
    will add dSpin = (0, 0, dL10/2) to every angVel after the torques (spheres, no damping: the
    order does not matter); take it off beforehand, so that the spins hold only what the torques
    gave them, as in engine_ext."""
    import yade
    ds = 0.5 * dL10
    if ds != 0.0:
        for b in yade.Omega().bodies:
            b.state.angVel = b.state.angVel - yade.Vector3(0, 0, ds)


class LeverRollingRadius:
    """Before the InteractionLoop of step n (positions x_n, cell H_n final): for every contact
    that has its CohFrictPhys already, set kr (and ktw) = R_r^2 ks and the caps maxRollPl
    (maxTwistPl) = mu_r R_r with engine_ext's R_r = l1 l2/(l1 + l2), l_i = R_i - s/2, s from x_n
    and H_n. A contact's first step keeps YADE's own values (its phys is made in that loop)."""

    def __init__(self, mu_r, twist):
        self.mu_r = mu_r
        self.twist = twist

    def __call__(self):
        import yade
        O = yade.Omega()
        H = O.cell.hSize
        for i in O.interactions:
            if not i.isReal:
                continue
            b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
            r1, r2 = b1.shape.radius, b2.shape.radius
            c = i.cellDist
            l = b2.state.pos + H * yade.Vector3(c[0], c[1], c[2]) - b1.state.pos
            s = r1 + r2 - l.norm()
            l1, l2 = r1 - 0.5 * s, r2 - 0.5 * s
            rr = l1 * l2 / (l1 + l2)
            ph = i.phys
            ph.kr = rr * rr * ph.ks
            ph.maxRollPl = self.mu_r * rr
            if self.twist:
                ph.ktw = rr * rr * ph.ks
                ph.maxTwistPl = self.mu_r * rr


def install_lever_radius(mu_r, split):
    """Makes the LeverRollingRadius the scene's PyRunner calls (builtins._yade_ref_levers)."""
    import builtins
    builtins._yade_ref_levers = LeverRollingRadius(mu_r, split)
