"""Campaign 1 in the thesis's own specimen (issue 27): the driver of the study in
results/campaign1_box/.

    /usr/bin/python3 -m studies.campaign1.box_study specimens --size quick        # both e, mu_r,c searched
    /usr/bin/python3 -m studies.campaign1.box_study matched --size quick          # periodic twins of the cubes
    /usr/bin/python3 -m studies.campaign1.box_study delivered --size quick        # nine paths, two boundaries
    /usr/bin/python3 -m studies.campaign1.box_study tables --size quick           # yade-batch tables of the runs
    yade-batch -j 2 studies/tables/campaign1_thesisbox_quick.table studies/rayleigh.py
    /usr/bin/python3 -m studies.campaign1.box_report                              # report.json, README figures

The specimens are studies.campaign1.thesis_search's; the runs are campaign 1's own runner with
--specimen FILE (the box measures follow the file's six walls), so they checkpoint and resume
as any campaign-1 run does, locally, under yade-batch or as a Slurm array (studies.cluster.slurm)."""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from engine_ext.atomic_io import atomic_write_text

from studies import REPO_ROOT as ROOT
from studies.campaign1 import delivered, thesis_search
from studies.campaign1 import thesis_specimen as T
from studies.campaign1.config import FAMILIES
from studies.campaign1.paths import path_amplitudes, quick_frequency
from studies.specimen import format as specimen_format

E_LABELS = (0.79, 0.75)
PATHS = [p for fam in ("sh", "love", "rayleigh") for p in FAMILIES[fam]]
OUT = ROOT / "results" / "campaign1_box"
WALL_SPEED_FACTOR = 50.0
REFERENCE_PATHS = ("Rayleigh_RSN0", "SHV", "Rayleigh_RSN1", "Love_AR1")   # RSN 0 first: the shortest, so a stop leaves one whole


def box_specimens(size, cache=None):
    """{label: path} of the thesis-way box specimens made at this size (thesis_search.index)."""
    f = thesis_search.folder(cache, size)
    return {label: f / rec["file"] for label, rec in sorted(thesis_search.index(cache, size).items())}


def box_report(size, label, cache=None):
    p = box_specimens(size, cache)[label].with_suffix(".report.json")
    return json.loads(p.read_text())


def e_box(size, label, cache=None):
    return float(box_report(size, label, cache)["regions"]["box"]["e"])


def matched_e(size, label, cache=None):
    """The periodic twin's e: the box's measurement-cube e (by volume), to 3 decimals."""
    return round(float(box_report(size, label, cache)["regions"]["cube"]["e"]), 3)


def periodic_twin(size, label, cache=None, threads=1):
    """(path, Specimen, state) of the periodic specimen at the box cube's e (2000 particles
    quick; the box's count at reference size)."""
    from studies.campaign1.specimens import target_specimen
    from studies.specimen.cache import SpecimenCache
    mode = "quick" if size == "quick" else "reference"
    n = 2000 if size == "quick" else int(box_report(size, label, cache)["recipe"]["n"])
    return target_specimen(matched_e(size, label, cache), mode, n, 0,
                           SpecimenCache.at(cache) if cache else None, threads)


def _load(path):
    from studies import specimen as S
    spec = specimen_format.load_specimen(str(path))
    return spec, S.exact_state(path, spec)


def delivered_table(size, cache=None, paths=PATHS, labels=None, cycles=2, out=None, quiet=False):
    """delivered[boundary][label][path] for the box specimens and their periodic twins; written
    as OUT/delivered_<size>.json after each path (so a stopped table keeps what it has)."""
    from studies.campaign1.specimens import make_simulation
    out = Path(out or OUT / f"delivered_{size}.json")
    table = json.loads(out.read_text()) if out.is_file() else {}
    f_hz, _ = quick_frequency()
    specimens = box_specimens(size, cache)
    for label in labels or list(specimens):
        sources = {"six_walls": specimens[label], "periodic": periodic_twin(size, label, cache)[0]}
        for boundary, path in sources.items():
            spec, state = _load(path)
            for key in paths:
                slot = table.setdefault(boundary, {}).setdefault(label, {})
                if key in slot:
                    continue
                sim = make_simulation(spec, state)
                res, p_end = delivered.measure(sim, path_amplitudes(key), f_hz, cycles=cycles)
                slot[key] = dict(regions=res, p_end_of_cycle_kPa=p_end, specimen=str(path), frequency_hz=f_hz,
                                 cycles=cycles, ramp_cycles=0.0)
                last = res["cube9"][str(cycles)]
                if not quiet:
                    print(f"[delivered] {boundary:9s} {label} {key:17s} gamma {last['gamma_ratio']}  eps "
                          f"{last['eps_ratio']}  p' {p_end}", flush=True)
                out.parent.mkdir(parents=True, exist_ok=True)
                atomic_write_text(out, json.dumps(table, indent=1))
    return table


TABLE_HEAD = """# Campaign 1 in the thesis's own specimen (issue 27), {size} size: {what}.
# Written by `/usr/bin/python3 -m studies.campaign1.box_study tables --size {size}{args}`; run with
#   cd <repo> && yade-batch -j 2 {name} studies/rayleigh.py
# (or /usr/bin/python3 -m studies.cluster.slurm submit {name} studies/rayleigh.py). A job stopped by
# max_wall keeps its checkpoint; running the table again resumes it. Columns: studies/tables/campaign1.table.
"""


def seed_of(label):
    """The seed a specimen label names ('e0.79_s1' -> 1); the bare label is seed 0's."""
    m = re.search(r"_s(\d+)$", label)
    return int(m.group(1)) if m else 0


def write_tables(size, cache=None, cycles=100, max_wall=None, labels=None, paths=None, tag=""):
    """The box table (nine paths quick, REFERENCE_PATHS at reference size, every seed-0 specimen
    unless `labels` names others) and the periodic twins' table (the same paths at the box cube's
    e; SHV and RSN 0 at reference size; seed 0's only: the other seeds' cubes have its e). A run's e
    is the box's own e (whole box, 3 decimals) or the twin's; another seed's runs go to their own
    folder (<size>_six_walls_s<seed>). tag: appended to the tables' names."""
    mode = "quick" if size == "quick" else "reference"
    max_wall = max_wall or (7200 if size == "quick" else 36000)   # quick: 100 cycles of SH, two jobs sharing the cores
    root = f"results/campaign1_box/runs/{size}"
    freq = 240     # the quick rate at both sizes: the rate study ruled rate out (issue 27)
    dt_out = 0 if size == "quick" else repr(1.0 / (freq * 48))   # reference: quick's 48 outputs a cycle, not every 2 ms
    paths_given, paths = paths, list(paths or (PATHS if size == "quick" else REFERENCE_PATHS))
    specs = []      # (label, specimen file, box e, output root, twin's e or None: other seeds have no twin)
    for label, spec in box_specimens(size, cache).items():
        if (labels and label not in labels) or (not labels and seed_of(label)):
            continue
        rel = spec.relative_to(ROOT) if spec.is_absolute() and ROOT in spec.parents else spec
        seed = seed_of(label)
        specs.append((label, rel, round(e_box(size, label, cache), 3),
                      f"{root}_six_walls" + (f"_s{seed}" if seed else ""), None if seed else matched_e(size, label, cache)))
    twin_paths = paths if size == "quick" else [k for k in paths if k in ("SHV", "Rayleigh_RSN0")]
    # path by path, each path's specimens together
    rows_box = [f"{key}_{label}_box  '{key}'  {e:g}  '{mode}'  {cycles}  {freq}  {max_wall}  'specimen'  "
                f"'{rel}'  '{out}'  0  {dt_out}  1" for key in paths for label, rel, e, out, _ in specs]
    rows_per = [f"{key}_{label}_per  '{key}'  {em:g}  '{mode}'  {cycles}  {freq}  {max_wall}  'specimen'  ''  "
                f"'{root}_periodic'  1  {dt_out}  1" for key in twin_paths for label, _, _, _, em in specs
                if em is not None]
    if not rows_box:      # an empty table would be a file that runs nothing and reads as a campaign
        raise FileNotFoundError(f"size: no thesis-way specimen of size {size} yet (make it with `/usr/bin/python3 -m "
                                f"studies.campaign1.thesis_search --size {size} --e 0.75`); no table written")
    head = "description  path  e  mode  cycles  frequency  max_wall  e_basis  specimen  out  energy  output_interval  !THREADS"
    written = []
    for kind, rows, what in (("", rows_box, "the paths in the box of six walls"),
                             ("_periodic", rows_per, "the periodic twins at the box cube's e")):
        if not rows:
            continue
        name = f"studies/tables/campaign1_thesisbox_{size}{tag}{kind}.table"
        args = "".join(f" --{k} {' '.join(v) if isinstance(v, (list, tuple)) else v}"
                       for k, v in (("labels", labels), ("paths", paths_given), ("tag", tag)) if v)
        text = TABLE_HEAD.format(size=size, what=what, name=name, args=args) + head + "\n" + "\n".join(rows) + "\n"
        atomic_write_text(ROOT / name, text)
        written.append(name)
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(prog="studies.campaign1.box_study", description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("specimens", "matched", "delivered", "tables"))
    ap.add_argument("--size", choices=sorted(T.SIZES), default="quick")
    ap.add_argument("--e", nargs="+", type=float, default=list(E_LABELS), help="specimens: the thesis's e")
    ap.add_argument("--count-search-mu", type=float, default=None, help="specimens: hold mu_r,c and search the count")
    ap.add_argument("--labels", nargs="+", default=None, help="matched, delivered, tables: these specimens only")
    ap.add_argument("--paths", nargs="+", default=None, help="delivered, tables: these paths only (default: the nine; "
                    "tables at reference size: " + ", ".join(REFERENCE_PATHS) + ")")
    ap.add_argument("--tag", default="", help="tables: appended to the tables' names (e.g. _seeds)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--cache", default=None)
    ap.add_argument("--cycles", type=int, default=2, help="delivered: cycles at full amplitude (default 2)")
    a = ap.parse_args(argv)
    try:
        if a.what == "specimens":
            for e in a.e:
                thesis_search.make_specimen(a.size, e, 0, WALL_SPEED_FACTOR, a.workers, a.cache,
                                            count_search_mu=a.count_search_mu)
        elif a.what == "matched":
            for label in a.labels or list(box_specimens(a.size, a.cache)):
                p, spec, _ = periodic_twin(a.size, label, a.cache)
                print(f"[matched] {label}: {p} (e = {float(spec.summary()['void_ratio']):.4f})", flush=True)
        elif a.what == "delivered":
            delivered_table(a.size, a.cache, a.paths or PATHS, a.labels, a.cycles)
        else:
            for name in write_tables(a.size, a.cache, labels=a.labels, paths=a.paths, tag=a.tag):
                print(name)
        return 0
    except (T.PreparationError, FileNotFoundError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
