"""File errors at the study level (issue 29, item 7): a missing, truncated or corrupted specimen,
a corrupted checkpoint, an --out that names a file and an output folder that cannot be made
each end with exit status 2 and one line naming the file, with no traceback, and nothing
already written is lost."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = str(ROOT / "studies" / "rayleigh.py")


@pytest.fixture(scope="module")
def specimen(tmp_path_factory):
    from studies.specimen import prepare
    from studies import specimen as S
    from studies.campaign1.config import CAMPAIGN as C
    sim, _ = prepare.make_specimen(n=120, diameter_m=C.diameter_m, young_Pa=C.young_Pa, density_kg_m3=C.density_kg_m3,
                                   mu=C.mu, mu_rolling=C.mu_rolling, k0_on_mean_stress=True, seed=5, quiet=True)
    p = tmp_path_factory.mktemp("spec") / "small.npz"
    S.save_simulation(sim, p, C, parameters=dict(test=True), seed=5)
    return p


def _run(*args):
    r = subprocess.run([sys.executable, SCRIPT, "--paths", "SHV", "--cycles", "0.02", "--no-figures", "--quiet", *args],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    return r.returncode, r.stderr.strip()


def _one_line(err, *words):
    assert "Traceback" not in err and err.count("\n") == 0 and err.startswith("error: "), err
    for w in words:
        assert w in err, (w, err)


def test_missing_specimen(tmp_path):
    rc, err = _run("--specimen", str(tmp_path / "none.npz"), "--out", str(tmp_path / "out"))
    assert rc == 2
    _one_line(err, "none.npz", "not found")


@pytest.mark.parametrize("cut", [0, 200, 3000])
def test_truncated_or_corrupted_specimen(tmp_path, specimen, cut):
    bad = tmp_path / "bad.npz"
    data = specimen.read_bytes()
    bad.write_bytes(data[:cut] if cut else b"not a specimen")
    rc, err = _run("--specimen", str(bad), "--out", str(tmp_path / "out"))
    assert rc == 2
    _one_line(err, "bad.npz")


def test_out_that_is_a_file(tmp_path, specimen):
    f = tmp_path / "afile"
    f.write_text("keep me")
    rc, err = _run("--specimen", str(specimen), "--out", str(f))
    assert rc == 2
    _one_line(err, "afile", "Not a directory")
    assert f.read_text() == "keep me"


def test_output_folder_that_cannot_be_made(specimen):
    rc, err = _run("--specimen", str(specimen), "--out", "/proc/dem_study_no_such_folder")
    assert rc == 2
    _one_line(err, "/proc/dem_study_no_such_folder")


def test_corrupted_checkpoint_is_refused_and_kept(tmp_path, specimen):
    out = tmp_path / "out"
    rc, err = _run("--specimen", str(specimen), "--e", "0.79", "--out", str(out))
    assert rc == 0, err
    run = next(p for p in out.iterdir() if p.is_dir())
    ck = run / "checkpoint.npz"
    ck.write_bytes(b"\x00" * 100)
    rc, err = _run("--specimen", str(specimen), "--e", "0.79", "--out", str(out), "--cycles", "0.04")
    assert rc == 2
    _one_line(err, "checkpoint.npz")
    assert ck.read_bytes() == b"\x00" * 100
