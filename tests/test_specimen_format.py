"""Specimen file format, grading and VTK export (no engine run, no YADE needed)."""
import io
import json
import os
import zipfile

import numpy as np
import pytest

from studies.interop import vtk_export
from studies.physics import grading
from studies.specimen import format as specimen_format
from studies.specimen.format import (FLAG_ROLLING_LIMIT, FLAG_SLIDING, ContactHistory, Specimen, SpecimenFileError,
                                     UnsupportedVersionError, load_specimen, make_provenance)


def make_spec(n=50, seed=0, walls=False):
    rng = np.random.default_rng(seed)
    H = np.array([[0.010, 0.001, 0.0], [0.0, 0.011, 0.0005], [0.0, 0.0, 0.012]])
    per = (True, True, not walls)
    wl = []
    if walls:
        wl = [{"axis": 2, "sense": 1, "position_m": 0.0, "young_Pa": 1e11, "no_slip": True, "name": "bottom",
               "velocity_m_per_s": (1e-3, 0.0, 0.0)},
              {"axis": 2, "sense": -1, "position_m": 0.012, "young_Pa": 1e11, "name": "top"}]
    c = 7
    contacts = ContactHistory(i=rng.integers(0, n // 2, c), j=rng.integers(n // 2, n, c),
                              shift=np.array([[0, 0, 0], [1, 0, 0], [0, -1, 0], [0, 0, 0], [1, 1, 0], [0, 0, 0],
                                              [-1, 0, 0]]),
                              ft_N=rng.normal(size=(c, 3)), mr_Nm=rng.normal(size=(c, 3)) * 1e-6,
                              flags=[0, FLAG_SLIDING, FLAG_ROLLING_LIMIT, 3, 0, 0, 1])
    if walls:  # last contact: particle against the bottom wall (j = -(0 + 1)), no image shift
        contacts.j[-1] = -1
        contacts.shift[-1] = 0
    return Specimen(
        positions_m=rng.random((n, 3)) @ H.T,
        radii_m=rng.uniform(4e-4, 6e-4, n),
        cell_H_m=H,
        velocities_m_per_s=rng.normal(size=(n, 3)) * 1e-3,
        spins_rad_per_s=rng.normal(size=(n, 3)),
        density_kg_m3=np.full(n, 2650.0) + rng.random(n),
        periodic=per,
        cell_L_per_s=np.array([[0, 0, 0], [0.1, 0, 0], [0, 0, 0]], dtype=float),
        stress_Pa=np.diag([1e5, 1.1e5, 0.9e5]),
        walls=wl,
        material={"young_Pa": 1e8, "poisson_nu": 0.3, "mu": 0.5, "restitution": 0.3, "stiffness_ratio": 1.0,
                  "mu_rolling": 0.35, "density_kg_m3": 2650.0, "list": (1, 2.5)},
        contacts=contacts,
        provenance=make_provenance("unit-test", {"alpha": 0.1}, seed=seed, engine_version="none"),
    )


def assert_same(a: Specimen, b: Specimen):
    for name in ("positions_m", "radii_m", "velocities_m_per_s", "spins_rad_per_s", "density_kg_m3",
                 "cell_H_m", "cell_origin_m", "cell_L_per_s", "stress_Pa"):
        x, y = getattr(a, name), getattr(b, name)
        if x is None or y is None:
            assert x is None and y is None, name
            continue
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name  # bitwise
    for name in ("i", "j", "shift", "ft_N", "mr_Nm", "flags"):
        assert getattr(a.contacts, name).tobytes() == getattr(b.contacts, name).tobytes(), name
    assert a.periodic == b.periodic
    assert a.walls == b.walls
    assert a.material == b.material
    assert a.provenance == b.provenance
    assert a.equals(b)


# ----------------------------------------------------------------------------- round trip

@pytest.mark.parametrize("walls", [False, True])
def test_round_trip_bitwise(tmp_path, walls):
    s = make_spec(walls=walls)
    p = tmp_path / "spec.npz"
    s.save(str(p))
    t = Specimen.load(str(p))
    assert_same(s, t)
    meta = specimen_format.read_meta(str(p))
    assert meta["format"] == "dem-specimen" and meta["format_version"] == specimen_format.FORMAT_VERSION
    assert meta["arrays"]["positions_m"] == {"dtype": "<f8", "shape": [50, 3]}
    assert len(meta["checksum"]["hexdigest"]) == 64
    assert "COMPRESSION-POSITIVE" in meta["conventions"]["stress"]
    # no pickle needed
    with np.load(str(p), allow_pickle=False) as z:
        assert set(z.files) == set(meta["arrays"]) | {"__meta__"}


def test_minimal_specimen_defaults(tmp_path):
    s = Specimen(positions_m=[[0.001, 0.002, 0.003]], radii_m=[0.0005], cell_H_m=np.eye(3) * 0.01)
    p = str(tmp_path / "m.npz")
    s.save(p)
    t = load_specimen(p)
    assert_same(s, t)
    assert t.density_kg_m3 is None and t.stress_Pa is None and len(t.contacts) == 0
    assert t.provenance["procedure"] == "unspecified"


def test_summary_void_ratio_periodic_and_walls():
    s = make_spec()
    sm = s.summary()
    V = abs(np.linalg.det(s.cell_H_m))
    vs = np.sum(4 / 3 * np.pi * s.radii_m ** 3)
    assert sm["n_particles"] == 50
    assert sm["void_ratio"] == pytest.approx((V - vs) / vs, rel=1e-12)
    w = make_spec(walls=True)
    sw = w.summary()
    # x-y area of the tilted cell (|h1 x h2|_z) times the wall gap 0.012 m
    area = np.cross(w.cell_H_m[:, 0], w.cell_H_m[:, 1])[2]
    assert sw["volume_m3"] == pytest.approx(area * 0.012, rel=1e-12)
    assert "wall gap" in sw["volume_basis"]
    assert sw["d_min_m"] <= sw["d50_mass_m"] <= sw["d_max_m"]
    assert sm["mean_stress_Pa_compression_positive"] == pytest.approx(1e5)


def test_inspect_command(tmp_path, capsys):
    """`python3 -m studies.specimen inspect FILE` prints the summary, material and provenance."""
    from studies.specimen.cli import main
    p = tmp_path / "spec.npz"
    make_spec().save(str(p))
    assert main(["inspect", str(p)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"summary", "material", "provenance"} and out["provenance"]["procedure"] == "unit-test"
    assert main(["inspect", str(tmp_path / "missing.npz")]) == 4


# ----------------------------------------------------------------------------- corruption

def _saved(tmp_path):
    p = str(tmp_path / "spec.npz")
    make_spec().save(p)
    return p


@pytest.mark.parametrize("member", ["positions_m.npy", "radii_m.npy", "__meta__.npy"])
def test_flipped_byte_detected(tmp_path, member):
    """Flip the middle byte of a member's stored data (the positions array, ...)."""
    p = _saved(tmp_path)
    raw = bytearray(open(p, "rb").read())
    info = zipfile.ZipFile(p).getinfo(member)
    name_len, extra_len = int.from_bytes(raw[info.header_offset + 26:info.header_offset + 28], "little"), \
        int.from_bytes(raw[info.header_offset + 28:info.header_offset + 30], "little")
    start = info.header_offset + 30 + name_len + extra_len
    raw[start + info.compress_size // 2] ^= 0xFF
    open(p, "wb").write(bytes(raw))
    with pytest.raises(SpecimenFileError) as ei:
        load_specimen(p)
    assert p in str(ei.value)


def test_no_single_byte_flip_goes_unnoticed(tmp_path):
    """Flip bytes all over the file: each load either fails with SpecimenFileError or (a flip
    in a field without meaning, e.g. a zip timestamp) returns exactly the saved specimen."""
    s = make_spec()
    p = str(tmp_path / "spec.npz")
    s.save(p)
    raw = open(p, "rb").read()
    detected = harmless = 0
    # a sample over the whole file, and every 3rd byte of the tail (central directory)
    for pos in sorted(set(range(0, len(raw), 61)) | set(range(max(0, len(raw) - 300), len(raw), 3))):
        for mask in (0x01, 0xFF):
            b = bytearray(raw)
            b[pos] ^= mask
            open(p, "wb").write(bytes(b))
            try:
                t = load_specimen(p)
            except SpecimenFileError:
                detected += 1
                continue
            assert t.equals(s), f"byte {pos} ^ {mask:#x} changed the content without an error"
            harmless += 1
    assert detected > 0.5 * (detected + harmless)  # most bytes matter; the rest must be truly inert


@pytest.mark.parametrize("keep", [0.95, 0.5, 0.01])
def test_truncated_file_detected(tmp_path, keep):
    p = _saved(tmp_path)
    raw = open(p, "rb").read()
    open(p, "wb").write(raw[: int(len(raw) * keep)])
    with pytest.raises(SpecimenFileError, match="truncated|corrupted|zip"):
        load_specimen(p)


def test_empty_and_missing_file(tmp_path):
    p = tmp_path / "empty.npz"
    p.write_bytes(b"")
    with pytest.raises(SpecimenFileError, match="empty"):
        load_specimen(str(p))
    with pytest.raises(SpecimenFileError, match="not found"):
        load_specimen(str(tmp_path / "nope.npz"))


def _rewrite(p, mutate):
    """Re-pack a valid archive after mutate(arrays, meta) (a valid zip with altered content)."""
    with np.load(p, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("__meta__")[0]))
    mutate(arrays, meta)
    arrays["__meta__"] = np.array([json.dumps(meta)])
    with open(p, "wb") as fh:
        np.savez(fh, **arrays)


def test_checksum_detects_modified_array_in_valid_zip(tmp_path):
    p = _saved(tmp_path)

    def mutate(arrays, meta):
        r = arrays["radii_m"].copy()
        r[3] = np.nextafter(r[3], 1.0)  # one ulp
        arrays["radii_m"] = r
    _rewrite(p, mutate)
    with pytest.raises(SpecimenFileError, match="checksum mismatch"):
        load_specimen(p)


def test_checksum_covers_material_and_provenance(tmp_path):
    p = _saved(tmp_path)

    def mutate(arrays, meta):
        meta["material"]["mu"] = 0.6
    _rewrite(p, mutate)
    with pytest.raises(SpecimenFileError, match="checksum mismatch"):
        load_specimen(p)


def test_layout_mismatch_detected(tmp_path):
    p = _saved(tmp_path)
    _rewrite(p, lambda a, m: a.pop("spins_rad_per_s"))
    with pytest.raises(SpecimenFileError, match="missing"):
        load_specimen(p)


def test_wrong_format_name(tmp_path):
    p = _saved(tmp_path)
    _rewrite(p, lambda a, m: m.update(format="something-else"))
    with pytest.raises(SpecimenFileError, match="something-else"):
        load_specimen(p)


# ----------------------------------------------------------------------------- versions

@pytest.mark.parametrize("version", [3, 99, -1, "1"])
def test_unknown_version_refused_naming_it(tmp_path, version):
    p = _saved(tmp_path)
    _rewrite(p, lambda a, m: m.update(format_version=version))
    with pytest.raises(UnsupportedVersionError) as ei:
        load_specimen(p)
    msg = str(ei.value)
    assert repr(version) in msg and "supported versions: [0, 1, 2]" in msg
    if version == 3:
        assert "newer" in msg


def _as_version1(arrays, meta):
    """Rewrite a version-2 archive as the version-1 writer made it (its names, its checksum)."""
    for new, old in (("density_kg_m3", "density_kg_per_m3"), ("wall_young_Pa", "wall_E_Pa")):
        if new in arrays:
            arrays[old] = arrays.pop(new)
            meta["arrays"][old] = meta["arrays"].pop(new)
    meta["format_version"] = 1
    meta["material"] = {"E_Pa": 1e8, "nu": 0.3, "mu_s": 0.5, "mu_d": 0.5, "restitution": 0.3, "r_k": 1.0,
                        "mu_r": 0.35, "density_kg_per_m3": 2650.0, "wall_E_Pa": 1e9, "list": [1, 2.5]}
    content = {"material": meta["material"], "provenance": meta["provenance"], "wall_names": meta["wall_names"]}
    meta["checksum"]["hexdigest"] = specimen_format._checksum(arrays, content)


@pytest.mark.parametrize("walls", [False, True])
def test_version1_file_loads_under_the_new_names(tmp_path, walls):
    """A file of the version-1 writer (density_kg_per_m3, wall_E_Pa, material E_Pa, nu, mu_s, mu_d,
    r_k, mu_r, wall_E_Pa) loads with one spelling per quantity; saved again it is version 2."""
    p = str(tmp_path / "v1.npz")
    s = make_spec(walls=walls)
    s.save(p)
    _rewrite(p, _as_version1)
    t = load_specimen(p)
    assert t.provenance["format_migrations"] == ["1->2"]
    assert t.material == {"young_Pa": 1e8, "poisson_nu": 0.3, "mu": 0.5, "restitution": 0.3, "stiffness_ratio": 1.0,
                          "mu_rolling": 0.35, "density_kg_m3": 2650.0, "wall_young_Pa": 1e9, "list": [1, 2.5]}
    assert t.density_kg_m3.tobytes() == s.density_kg_m3.tobytes()
    assert [w["young_Pa"] for w in t.walls] == [w["young_Pa"] for w in s.walls]
    q = str(tmp_path / "v2.npz")
    t.save(q)
    meta = specimen_format.read_meta(q)
    assert meta["format_version"] == 2 and "density_kg_m3" in meta["arrays"] and "density_kg_per_m3" not in meta["arrays"]


def test_material_names_read_both_write_new():
    """The legacy names are renamed on construction; mu_static = mu_dynamic become one mu; two
    spellings of one quantity with different values are refused, naming both."""
    s = Specimen(positions_m=[[0.001, 0.002, 0.003]], radii_m=[0.0005], cell_H_m=np.eye(3) * 0.01,
                 material={"E_Pa": 2e8, "mu_s": 0.4, "mu_d": 0.3, "r_k": 0.5})
    assert s.material == {"young_Pa": 2e8, "mu_static": 0.4, "mu_dynamic": 0.3, "stiffness_ratio": 0.5}
    assert specimen_format.friction(s.material) == (0.4, 0.3)
    assert specimen_format.friction(specimen_format.canonical_material({"mu_s": 0.5, "mu_d": 0.5})) == (0.5, 0.5)
    with pytest.raises(ValueError, match=r"'E_Pa' and 'young_Pa' name the same quantity"):
        specimen_format.canonical_material({"young_Pa": 1e8, "E_Pa": 2e8})
    w = Specimen(positions_m=[[0.001, 0.002, 0.003]], radii_m=[0.0005], cell_H_m=np.eye(3) * 0.01,
                 periodic=(True, True, False), walls=[{"axis": 2, "position_m": 0.0, "E_Pa": 1e9}])
    assert w.walls[0]["young_Pa"] == 1e9 and "E_Pa" not in w.walls[0]


def test_version0_interchange_packing_migrates(tmp_path):
    rng = np.random.default_rng(3)
    p = str(tmp_path / "legacy.npz")
    pos, rad = rng.random((10, 3)) * 0.01, rng.uniform(4e-4, 5e-4, 10)
    vel = rng.normal(size=(10, 3))
    np.savez(p, positions_m=pos, radii_m=rad, cell_H_m=np.eye(3) * 0.01, velocities_m_per_s=vel)
    s = load_specimen(p)
    assert s.positions_m.tobytes() == pos.tobytes() and s.radii_m.tobytes() == rad.tobytes()
    assert s.velocities_m_per_s.tobytes() == vel.tobytes()
    assert np.all(s.spins_rad_per_s == 0) and s.periodic == (True, True, True)
    assert s.provenance["format_migrations"] == ["0->1", "1->2"]
    assert s.provenance["procedure"] == "legacy-interchange-v0"
    # saved again, it is a current-version file
    q = str(tmp_path / "upgraded.npz")
    s.save(q)
    assert specimen_format.read_meta(q)["format_version"] == specimen_format.FORMAT_VERSION


def test_fabricated_v2_to_v3_upgrade_chain(tmp_path, monkeypatch):
    """A future v3 reader must load v2 files through an explicit upgrade function."""
    p = _saved(tmp_path)
    calls = []

    def up_2_to_3(arrays, meta):
        calls.append(2)
        meta = dict(meta)
        meta["format_version"] = 3
        meta["material"] = dict(meta["material"], added_in_v3=True)
        return arrays, meta
    monkeypatch.setattr(specimen_format, "FORMAT_VERSION", 3)
    monkeypatch.setitem(specimen_format.UPGRADERS, 2, up_2_to_3)
    assert specimen_format.supported_versions() == (0, 1, 2, 3)
    s = load_specimen(p)
    assert calls == [2]
    assert s.material["added_in_v3"] is True
    assert s.provenance["format_migrations"] == ["2->3"]
    # and a v0 file goes 0->1->2->3
    q = str(tmp_path / "v0.npz")
    np.savez(q, positions_m=np.zeros((1, 3)), radii_m=[1e-3], cell_H_m=np.eye(3))
    assert load_specimen(q).provenance["format_migrations"] == ["0->1", "1->2", "2->3"]


def test_version_gap_is_refused(tmp_path, monkeypatch):
    """Without an upgrade function for 2 -> 3, a v3 reader refuses v2 files."""
    p = _saved(tmp_path)
    monkeypatch.setattr(specimen_format, "FORMAT_VERSION", 3)
    assert specimen_format.supported_versions() == (3,)
    with pytest.raises(UnsupportedVersionError, match="format_version 2 is not supported"):
        load_specimen(p)


# ----------------------------------------------------------------------------- atomic save

def test_atomic_save_keeps_previous_file_on_failure(tmp_path, monkeypatch):
    p = str(tmp_path / "spec.npz")
    old = make_spec(seed=1)
    old.save(p)
    before = open(p, "rb").read()

    def failing_write(fh, arrays):
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        fh.write(buf.getvalue()[: len(buf.getvalue()) // 2])  # partial write, then the "crash"
        fh.flush()
        raise OSError("simulated disk failure mid-write")
    monkeypatch.setattr(specimen_format, "_write_npz", failing_write)
    with pytest.raises(OSError, match="simulated"):
        make_spec(seed=2).save(p)
    assert open(p, "rb").read() == before
    assert_same(old, load_specimen(p))
    assert os.listdir(tmp_path) == ["spec.npz"]  # temp file removed


def test_atomic_save_interrupted_by_keyboardinterrupt(tmp_path, monkeypatch):
    p = str(tmp_path / "spec.npz")
    make_spec(seed=1).save(p)
    before = open(p, "rb").read()

    def interrupted(fh, arrays):
        fh.write(b"PK\x03\x04partial")
        raise KeyboardInterrupt
    monkeypatch.setattr(specimen_format, "_write_npz", interrupted)
    with pytest.raises(KeyboardInterrupt):
        make_spec(seed=2).save(p)
    assert open(p, "rb").read() == before
    assert os.listdir(tmp_path) == ["spec.npz"]


def test_save_replaces_file_and_sets_normal_permissions(tmp_path):
    p = str(tmp_path / "spec.npz")
    make_spec(seed=1).save(p)
    s2 = make_spec(seed=2)
    s2.save(p)
    assert_same(s2, load_specimen(p))
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(p).st_mode & 0o777 == 0o666 & ~umask  # like an ordinary open(), not mkstemp's 0600


# ----------------------------------------------------------------------------- validation

@pytest.mark.parametrize("kwargs, field", [
    ({"radii_m": [0.001, -0.001]}, "radii_m"),
    ({"radii_m": [0.001, 0.0]}, "radii_m"),
    ({"positions_m": [[0, 0, 0], [np.nan, 0, 0]]}, "positions_m"),
    ({"positions_m": [[0, 0, 0], [np.inf, 0, 0]]}, "positions_m"),
    ({"positions_m": [[0, 0], [0, 0]]}, "positions_m"),
    ({"cell_H_m": [[1, 0, 0], [0, 1, 0], [1, 1, 0]]}, "cell_H_m"),
    ({"cell_H_m": [[1, 1, 0], [1, 1, 0], [0, 0, 1]]}, "cell_H_m"),
    ({"cell_H_m": np.diag([1.0, 1.0, -1.0])}, "cell_H_m"),
    ({"velocities_m_per_s": [[0, 0, 0]]}, "velocities_m_per_s"),
    ({"density_kg_m3": [2650, -1]}, "density_kg_m3"),
    ({"periodic": (True, True)}, "periodic"),
    ({"walls": [{"axis": 2, "position_m": 0.0}]}, "walls[0]['axis']"),  # periodic on z
    ({"periodic": (True, True, False), "walls": [{"axis": 3, "position_m": 0.0}]}, "walls[0]['axis']"),
    ({"periodic": (True, True, False), "walls": [{"axis": 2, "position_m": 0.0, "young_Pa": -1}]}, "walls[0]['young_Pa']"),
    ({"periodic": (True, True, False), "walls": [{"axis": 2, "position_m": 0.0, "E_Pa": -1}]}, "walls[0]['young_Pa']"),
    ({"periodic": (True, True, False), "walls": [{"axis": 2, "position_m": 0.0, "colour": 1}]}, "walls[0]"),
    ({"material": {"young_Pa": float("nan")}}, "material"),
    ({"material": {"E_Pa": float("nan")}}, "material"),
    ({"provenance": {"procedure": ""}}, "provenance['procedure']"),
    ({"contacts": {"i": [0], "j": [5]}}, "contacts.j"),
    ({"contacts": {"i": [0], "j": [0]}}, "contacts"),
    ({"contacts": {"i": [0], "j": [-1]}}, "contacts.j"),  # wall code but no walls
    ({"periodic": (True, True, False), "contacts": {"i": [0], "j": [1], "shift": [[0, 0, 1]]}}, "contacts.shift"),
])
def test_bad_input_names_the_field(kwargs, field):
    base = {"positions_m": [[0.001, 0.001, 0.001], [0.005, 0.005, 0.005]], "radii_m": [0.001, 0.001],
            "cell_H_m": np.eye(3) * 0.01}
    base.update(kwargs)
    with pytest.raises(ValueError) as ei:
        Specimen(**base)
    assert str(ei.value).startswith(field), str(ei.value)


def test_invalid_content_in_file_is_a_file_error(tmp_path):
    """A file whose checksum is right but whose content breaks validation is refused."""
    s = make_spec()
    p = str(tmp_path / "s.npz")
    s.save(p)

    def mutate(arrays, meta):
        r = arrays["radii_m"].copy()
        r[0] = -1.0
        arrays["radii_m"] = r
        meta["checksum"]["hexdigest"] = specimen_format._checksum(
            arrays, {"material": meta["material"], "provenance": meta["provenance"], "wall_names": meta["wall_names"]})
    _rewrite(p, mutate)
    with pytest.raises(SpecimenFileError, match="radii_m"):
        load_specimen(p)


# ----------------------------------------------------------------------------- grading

def test_toyoura_curve_and_campaign3_means():
    t = grading.load_toyoura()
    assert "Verdugo" in t.source and "APPROXIMATE" in t.source
    m = grading.mean_sizes(t)
    assert m["d50_mass"] == pytest.approx(0.17e-3, rel=0.01)
    assert m["Uc"] == pytest.approx(1.7, rel=0.02)
    t3, info = grading.toyoura_campaign3()
    assert t3.diameters_m[0] == pytest.approx(1.06e-3) and t3.passing_percent[0] == 0.0
    assert t3.passing_percent[-1] == 100.0
    mm = info["means_after_scale_and_cut_m"]
    # figures reported in docs/specimen_format.md
    assert mm["d50_mass"] == pytest.approx(1.764e-3, abs=2e-6)
    assert mm["mean_number_D1_0"] == pytest.approx(1.496e-3, abs=2e-6)
    for dfn in grading.MEAN_DEFINITIONS:
        t4, inf4 = grading.toyoura_campaign3(target_mean_m=1.8e-3, definition=dfn)
        assert grading.mean_sizes(t4)[dfn] == pytest.approx(1.8e-3, rel=1e-12)
        assert inf4["final_cut_m"] == pytest.approx(1.06e-3 * inf4["rescale_factor"])


def test_truncate_renormalises():
    t = grading.GradingTable([1e-3, 2e-3, 4e-3], [0.0, 50.0, 100.0])
    c = grading.truncate_below(t, 2e-3)
    assert list(c.diameters_m) == [2e-3, 4e-3] and list(c.passing_percent) == [0.0, 100.0]
    c2 = grading.truncate_below(t, np.sqrt(2) * 1e-3)  # half-way in log: 25 % removed
    assert grading.passing_at(c2, 2e-3) == pytest.approx((50 - 25) / 75 * 100)


@pytest.mark.parametrize("n, method, tol_pp", [(20000, "random", 1.5), (2000, "stratified", 0.75)])
def test_sampler_reproduces_mass_passing_curve(n, method, tol_pp):
    """Diameters are drawn by NUMBER; their mass-weighted (d^3) passing curve must match the
    table at every sieve size within tol_pp percentage points (the sampling noise measured
    is ~0.6 pp for 20000 random draws and ~0.25 pp for 2000 stratified ones)."""
    t, _ = grading.toyoura_campaign3()
    for seed in (0, 1):
        d = grading.sample_diameters(t, n, seed, method=method)
        assert d.shape == (n,) and d.min() >= t.diameters_m[0] and d.max() <= t.diameters_m[-1]
        got = grading.mass_passing_of_sample(d, t.diameters_m)
        assert np.max(np.abs(got - t.passing_percent)) < tol_pp
        assert np.mean(d) == pytest.approx(grading.mean_sizes(t)["mean_number_D1_0"], rel=0.01)


def test_naive_mass_as_number_sampling_would_fail_the_check():
    """Sanity of the test above: using mass fractions as number fractions misses by far."""
    t, _ = grading.toyoura_campaign3()
    a, b = t.diameters_m[:-1], t.diameters_m[1:]
    rng = np.random.default_rng(0)
    k = rng.choice(a.size, 20000, p=t.mass_fractions)
    d = np.exp(np.log(a[k]) + rng.random(20000) * np.log(b[k] / a[k]))
    assert np.max(np.abs(grading.mass_passing_of_sample(d, t.diameters_m) - t.passing_percent)) > 10


def test_sampler_generic_table_reproducible():
    t = grading.GradingTable([0.5e-3, 1e-3, 3e-3], [0, 30, 100])
    d1 = grading.sample_diameters(t, 1000, 42)
    d2 = grading.sample_diameters(t, 1000, np.random.default_rng(42))
    assert d1.tobytes() == d2.tobytes()
    assert not np.array_equal(d1, grading.sample_diameters(t, 1000, 43))
    # analytic number fraction of the first bin: w_k = m_k/ln(b/a) * (a^-3 - b^-3)/3
    w = np.array([0.3 / np.log(2) * (0.5e-3 ** -3 - 1e-3 ** -3), 0.7 / np.log(3) * (1e-3 ** -3 - 3e-3 ** -3)])
    frac = np.mean(grading.sample_diameters(t, 200000, 1) <= 1e-3)
    assert frac == pytest.approx(w[0] / w.sum(), abs=0.005)


def test_grading_bad_input():
    with pytest.raises(ValueError, match="^diameters_m"):
        grading.GradingTable([1e-3, 1e-3], [0, 100])
    with pytest.raises(ValueError, match="^passing_percent"):
        grading.GradingTable([1e-3, 2e-3, 3e-3], [0, 60, 50])
    with pytest.raises(ValueError, match="^passing_percent"):
        grading.GradingTable([1e-3, 2e-3], [10, 100])
    t = grading.GradingTable([1e-3, 2e-3], [0, 100])
    with pytest.raises(ValueError, match="^n:"):
        grading.sample_diameters(t, 0, 1)
    with pytest.raises(ValueError, match="^method"):
        grading.sample_diameters(t, 5, 1, method="sobol")
    with pytest.raises(ValueError, match="^definition"):
        grading.rescale_to_mean(t, 1e-3, "mode")
    with pytest.raises(ValueError, match="^d_m"):
        grading.monodisperse(5, -1.0)
    assert np.all(grading.monodisperse(4, 1.8e-3) == 1.8e-3)


# ----------------------------------------------------------------------------- VTK

@pytest.mark.parametrize("binary", [False, True])
def test_vtk_export_reparse(tmp_path, binary):
    s = make_spec(walls=True)
    p1, p2 = vtk_export.export_specimen_vtk(s, str(tmp_path / "spec"), binary=binary,
                                            scalars={"z_rel": s.positions_m[:, 2] / 0.012})
    r = vtk_export.read_legacy_vtk(p1)
    assert r["dataset"] == "POLYDATA" and r["mode"] == ("BINARY" if binary else "ASCII")
    assert r["points"].shape == (50, 3)
    assert np.array_equal(r["points"], s.positions_m)  # 17 digits / float64: exact
    assert np.array_equal(r["point_data"]["radius"], s.radii_m)
    assert np.array_equal(r["point_data"]["velocity"], s.velocities_m_per_s)
    assert np.array_equal(r["point_data"]["spin"], s.spins_rad_per_s)
    assert np.array_equal(r["point_data"]["density"], s.density_kg_m3)
    assert np.array_equal(r["point_data"]["id"], np.arange(50))
    assert np.array_equal(r["vertices"], np.column_stack([np.ones(50), np.arange(50)]))
    c = vtk_export.read_legacy_vtk(p2)
    assert c["dataset"] == "UNSTRUCTURED_GRID" and list(c["cell_types"]) == [12]
    assert list(c["cells"]) == [8, 0, 1, 2, 3, 4, 5, 6, 7]
    origin, M, _ = s.effective_box()
    assert np.allclose(c["points"][6], origin + M.sum(axis=1), rtol=0, atol=1e-18)
    assert np.allclose(c["points"][0], origin)
    assert c["cell_data"]["volume_m3"][0] == pytest.approx(s.summary()["volume_m3"], rel=1e-12)


def test_vtk_bad_names():
    with pytest.raises(ValueError, match="no spaces"):
        vtk_export.write_spheres_vtk("/tmp/never.vtk", np.zeros((1, 3)), [1.0], scalars={"bad name": [1.0]})
