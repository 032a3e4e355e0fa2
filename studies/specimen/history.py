"""Contact history between an engine state and a specimen file's contact table, both ways.

history_from_state(state): the force-carrying pairs of Simulation.get_state() as the
specimen's ContactHistory (i, j, image shift, tangential force and rolling moment on i,
sliding / rolling-limit flags).

state_with_history(sim, spec): the engine state of `sim` (built from spec's positions,
radii and cell, so its pair list comes from the engine's own neighbour search) with spec's
velocities, spins, stress and contact history put back. A contact is matched to a pair as
(i, j, shift) or, reversed, as (j, i, -shift), with the force and moment then acting on the
other particle (sign -1). Each matched pair gets its tangential force, rolling moment and
flags, and its previous normal force k_n * overlap (the normal force it carried; the
dashpot's overlap rate starts at 0). The specimen's stress is what stress_Pa() reports until
the first step recomputes it. This is close to the saved state but not bitwise: the exact
restart is the engine-state sidecar (studies.specimen.files).
"""
from __future__ import annotations

import warnings

import numpy as np

from engine_ext import state_io
from studies.specimen.format import FLAG_ROLLING_LIMIT, FLAG_SLIDING, ContactHistory

ACTIVE, SLIDING, ROLLING_LIMIT = 1, 2, 4      # engine pair_flags bits


def history_from_state(state: dict) -> ContactHistory:
    """The contact history of an engine state: active pairs, shift = image, ft/mr on i, flags."""
    act = (np.asarray(state["pair_flags"]) & ACTIVE) == ACTIVE
    fl = np.asarray(state["pair_flags"])[act]
    flags = np.where(fl & SLIDING, FLAG_SLIDING, 0) | np.where(fl & ROLLING_LIMIT, FLAG_ROLLING_LIMIT, 0)
    ij = np.asarray(state["pair_ij"])[act]
    return ContactHistory(i=ij[:, 0].astype(np.int64), j=ij[:, 1].astype(np.int64),
                          shift=np.asarray(state["pair_image"])[act],
                          ft_N=np.asarray(state["pair_tangential_force_N"])[act],
                          mr_Nm=np.asarray(state["pair_rolling_moment_Nm"])[act], flags=flags)


def state_with_history(sim, spec, warn: bool = True) -> dict:
    """sim.get_state() with spec's velocities, spins, stress and contact history (module doc).
    Particle-wall contacts are not pairs and are left out; a particle contact with no pair in
    the rebuilt list is dropped with a warning."""
    st = state_io.in_particle_order(sim.get_state())
    st["velocities_m_per_s"] = np.array(spec.velocities_m_per_s)
    st["spins_rad_per_s"] = np.array(spec.spins_rad_per_s)
    c = spec.contacts
    ij, img = np.asarray(st["pair_ij"]), np.asarray(st["pair_image"])
    index = {(int(a), int(b), *map(int, k)): p for p, (a, b, k) in enumerate(zip(ij[:, 0], ij[:, 1], img))}
    flags, scal = np.array(st["pair_flags"]), np.array(st["pair_scalars"])
    ft, mr = np.array(st["pair_tangential_force_N"]), np.array(st["pair_rolling_moment_Nm"])
    x, r, H = spec.positions_m, spec.radii_m, spec.cell_H_m
    miss = 0
    for q in range(len(c)):
        i, j, k = int(c.i[q]), int(c.j[q]), tuple(int(s) for s in c.shift[q])
        if j < 0:
            continue
        p, sign = index.get((i, j, *k)), 1.0
        if p is None:
            p, sign = index.get((j, i, *(-s for s in k))), -1.0
        if p is None:
            miss += 1
            continue
        f = int(c.flags[q])
        flags[p] = ACTIVE | (SLIDING if f & FLAG_SLIDING else 0) | (ROLLING_LIMIT if f & FLAG_ROLLING_LIMIT else 0)
        ft[p], mr[p] = sign * c.ft_N[q], sign * c.mr_Nm[q]
        a, b = int(ij[p, 0]), int(ij[p, 1])
        branch = x[b] + H @ np.asarray(img[p], float) - x[a]
        scal[p, 0] = max(0.0, scal[p, 2] * (r[a] + r[b] - np.linalg.norm(branch)))
        scal[p, 1] = 0.0
    if miss and warn:
        warnings.warn(f"{miss} of {len(c)} specimen contacts have no pair in the rebuilt list; history dropped")
    st.update(pair_flags=flags, pair_scalars=scal, pair_tangential_force_N=ft, pair_rolling_moment_Nm=mr)
    if spec.stress_Pa is not None:
        st["stress_Pa"] = np.array(spec.stress_Pa)
    return st
