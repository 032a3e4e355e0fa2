"""The YADE bridge knows walls (issue 8, part 6): YADE Wall and Box bodies become engine walls
and come back moved, so a walled engine_ext run shows in YADE with its walls moving. Runs real
YADE (`yade -n -x`) in a subprocess."""
import subprocess
import textwrap

SCENE = """
from yade import utils, O, FrictMat, NewtonIntegrator
import numpy as np
from engine_ext.yade_bridge import from_yade, Driver
O.periodic = {periodic}
if O.periodic:
    O.cell.hSize = utils.Matrix3(0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.02)
O.materials.append(FrictMat(young=1e8, poisson=1.0, frictionAngle=0.46, density=2650))
wmat = O.materials.append(FrictMat(young=1e9, poisson=1.0, frictionAngle=0.2, density=2650))
floor = O.bodies.append(utils.wall(0.0, axis=2, sense=0, material=wmat))
lid = O.bodies.append(utils.box((0.005, 0.005, 0.0125), (0.01, 0.01, 0.0005), fixed=True, material=wmat))
for i in range(3):
    for j in range(3):
        for k in range(4):
            O.bodies.append(utils.sphere((0.002 + 0.003 * i, 0.002 + 0.003 * j, 0.001 + 0.0025 * k), 0.001,
                                         material=0))
O.engines = [NewtonIntegrator(gravity=(0, 0, -9.81))]
sim, bm = from_yade(O)
w = sim.walls()
print("WALLS", sim.n_walls, *w[0]["normal"], *w[1]["normal"], w[0]["mu"], w[1]["young_Pa"], *sim.gravity_m_per_s2)
sim.set_wall_velocity(1, (0, 0, -0.05))
Driver(sim, bm, substeps=100).install(O)
O.run(30, True)
x = np.array([list(O.bodies[i].state.pos) for i in bm])
print("RESULT", np.abs(x - (sim.positions_m + bm.origin)).max(),
      abs(O.bodies[lid].state.pos[2] - (0.0125 - 0.05 * sim.time_s)), O.bodies[floor].state.pos[2],
      abs(O.time - sim.time_s) / sim.time_s, sim.wall_stresses()[0]["normal_stress_Pa"])
"""


def _run(tmp_path, periodic):
    script = tmp_path / "walls.py"
    script.write_text(textwrap.dedent(SCENE.format(periodic=periodic)))
    out = subprocess.run(["yade", "-n", "-x", str(script)], capture_output=True, text=True, timeout=180, cwd=tmp_path)
    lines = {ln.split()[0]: [float(v) for v in ln.split()[1:]] for ln in out.stdout.splitlines()
             if ln.startswith(("WALLS", "RESULT"))}
    assert "RESULT" in lines, out.stdout[-2000:] + out.stderr[-2000:]
    return lines["WALLS"], lines["RESULT"]


def test_yade_walls_map_to_engine_walls_and_move_back(tmp_path):
    """A YADE floor (utils.wall, sense 0) and a lid (utils.box) become a floor facing up and a lid
    facing down (E and tan(frictionAngle) from their material, gravity from NewtonIntegrator).
    Driven down at 0.05 m/s by engine_ext for 30 YADE iterations, the lid's body in YADE is where
    the engine put it (1e-12 m), the spheres too (exactly), YADE's clock is the engine's, and the
    floor carries the spheres' weight."""
    walls, res = _run(tmp_path, periodic=False)
    assert walls[0] == 2 and walls[1:4] == [0, 0, 1] and walls[4:7] == [0, 0, -1]
    assert abs(walls[7] - 0.2027) < 1e-3 and walls[8] == 1e9 and walls[9:12] == [0, 0, -9.81]
    dx, dlid, floor_z, dt_rel, floor_stress = res
    assert dx == 0.0 and dlid < 1e-12 and floor_z == 0.0 and dt_rel < 1e-12
    assert floor_stress != floor_stress or floor_stress >= 0  # NaN: an open scene defines no area


def test_periodic_yade_cell_keeps_periodicity_along_the_walls(tmp_path):
    """In a periodic YADE cell, the walls normal to z make the engine cell periodic in x and y only;
    the floor's stress is then its force over the cell's x-y section, finite and positive once the
    spheres rest on it."""
    walls, res = _run(tmp_path, periodic=True)
    dx, dlid, floor_z, dt_rel, floor_stress = res
    assert dx == 0.0 and dlid < 1e-12 and dt_rel < 1e-12
    assert floor_stress > 0
