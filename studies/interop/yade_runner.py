"""Plain-python wrappers that run YADE scripts in a subprocess and parse their output.

    run_yade_cyclic_shear(packing_npz, threads, params, timeout_s=900) -> dict
    run_yade_dump1(packing_npz, out_npz, params=None, threads=1, timeout_s=300) -> dict
    make_test_packing(out_npz, n=2000, threads=1, timeout_s=300, **params) -> dict
    run_yade_script(script, args, threads=1, timeout_s=600) -> subprocess.CompletedProcess
    yade_available() -> bool

The YADE side is studies/interop/yade_reference.py (runs inside `yade -n -jT -x`); the throughput
command line is bench/yade_runner.py (docs/yade_reference.md). Stresses in every result are
compression-positive.
"""
import json
import os
import shutil
import subprocess
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
REFERENCE_SCRIPT = os.path.join(HERE, "yade_reference.py")
YADE = os.environ.get("YADE_EXECUTABLE", "yade")


class YadeRunError(RuntimeError):
    """A yade subprocess failed, timed out, or wrote no result."""


def yade_available(yade=None):
    return shutil.which(yade or YADE) is not None


def _tail(text, n=3000):
    text = text or ""
    if isinstance(text, bytes):
        text = text.decode("utf-8", "replace")
    return text[-n:]


def run_yade_script(script, args, threads=1, timeout_s=600, yade=None, cwd=None, env=None):
    """Run `yade -n -j{threads} -x script args...`; raise YadeRunError with the tail of
    yade's stderr/stdout on a non-zero exit or a timeout."""
    exe = yade or YADE
    if not yade_available(exe):
        raise YadeRunError("yade executable %r not found on PATH" % exe)
    cmd = [exe, "-n", "-j%d" % int(threads), "-x", os.path.abspath(script)] + [str(a) for a in args]
    e = dict(os.environ)
    e["OMP_NUM_THREADS"] = str(int(threads))
    if env:
        e.update(env)
    try:
        cp = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s,
                            cwd=cwd or REPO, env=e)
    except subprocess.TimeoutExpired as ex:
        raise YadeRunError("yade timed out after %s s: %s\n--- stderr tail ---\n%s\n--- stdout tail ---\n%s"
                           % (timeout_s, " ".join(cmd), _tail(ex.stderr), _tail(ex.stdout)))
    if cp.returncode != 0:
        raise YadeRunError("yade exited with %d: %s\n--- stderr tail ---\n%s\n--- stdout tail ---\n%s"
                           % (cp.returncode, " ".join(cmd), _tail(cp.stderr), _tail(cp.stdout)))
    return cp


def _read_json(path, cp, cmd_desc):
    if not os.path.exists(path):
        raise YadeRunError("yade wrote no result %s (%s)\n--- stderr tail ---\n%s\n--- stdout tail ---\n%s"
                           % (path, cmd_desc, _tail(cp.stderr), _tail(cp.stdout)))
    with open(path) as fh:
        return json.load(fh)


def _run_reference(mode, args, params, threads, timeout_s, yade, result):
    """Runs studies/interop/yade_reference.py --mode `mode` with `params` in a temp folder; returns
    the JSON it wrote (`result`: 'out' for the bench result, 'json' for the summary)."""
    with tempfile.TemporaryDirectory(prefix="yade_ref_") as td:
        js = os.path.join(td, "result.json")
        pj = os.path.join(td, "params.json")
        with open(pj, "w") as fh:
            json.dump(params or {}, fh)
        extra = ["--out", js] if result == "out" else ["--json", js]
        cp = run_yade_script(REFERENCE_SCRIPT, ["--mode", mode, "--params", pj] + list(args) + extra,
                             threads=threads, timeout_s=timeout_s, yade=yade)
        return _read_json(js, cp, mode)


def run_yade_cyclic_shear(packing_npz, threads, params, timeout_s=900, yade=None):
    """Constant-volume cyclic simple shear in YADE (CohFrictMat, thesis mapping) on the
    packing npz; returns the JSON dict of studies/interop/yade_reference.py --mode bench:
    n_particles, n_steps, threads, wall_s, particle_steps_per_s, stress_final_Pa
    (compression-positive), n_contacts, volume_rel_change, peak_rss_kB, yade_version, ...
    params: see studies.interop.yade_reference.DEFAULTS (young, poisson=r_k, density, mu, mu_r, dt or
    dt_N, n_steps, warmup, gamma0, freq, ramp_cycles, damping, twist)."""
    return _run_reference("bench", ["--packing", os.path.abspath(packing_npz)], params, threads, timeout_s,
                          yade, "out")


def run_yade_dump1(packing_npz, out_npz, params=None, threads=1, timeout_s=300, yade=None):
    """One YADE step from the packing's positions/velocities; per-contact arrays to out_npz
    (see studies.interop.yade_reference.dump_interactions). Returns the summary dict."""
    return _run_reference("dump1", ["--packing", os.path.abspath(packing_npz), "--out", os.path.abspath(out_npz)],
                          params, threads, timeout_s, yade, "json")


def make_test_packing(out_npz, n=2000, threads=1, timeout_s=300, yade=None, **params):
    """Dense periodic monodisperse packing made in YADE (d = 1.8 mm, E = 1e9 Pa, isotropic
    servo to 100 kPa by default; see studies.interop.yade_reference.MAKEPACK_DEFAULTS), written as the
    packing npz (positions_m, radii_m, cell_H_m, velocities_m_per_s, spins_rad_per_s, plus
    stress_Pa/p_Pa compression-positive). Returns the summary dict (wall_s, p_Pa, ...)."""
    return _run_reference("makepack", ["--out", os.path.abspath(out_npz)], dict(params, n=int(n)), threads,
                          timeout_s, yade, "json")
