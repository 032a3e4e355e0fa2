"""Check registry of the verification suite.

A check is a function ``fn(quick: bool) -> dict`` registered with
``@register("name", part="...")``.  It returns a dict with
* ``"figures"``: JSON-able numbers/tables (they become ``<name>.<key>`` in the JSON);
* ``"markdown"``: text for the report, written for a reader who has not seen the spec;
* ``"plots"`` (optional): ``{png_name: callable() -> matplotlib.figure.Figure}``, called
  only when a report is written;
* ``"assertions"`` (optional): list of ``{"name", "value", "tolerance", "ok"}``; any
  ``ok == False`` makes the check's status ``"fail"``.

A check may have several parts (e.g. ``restitution`` = ``theory`` + ``simulated``); their
figures are merged into one top-level dict.  Parts expected but not registered (because the
module that provides them is missing or failed to import) show up as
``"not available: <reason>"`` -- the suite never crashes because the engine is absent.

Engine-dependent checks live in optional modules (``OPTIONAL_MODULES``), imported on first
use.  Such a module only has to do::

    from verify.registry import register
    @register("crossengine")
    def crossengine(quick): ...
    @register("restitution", part="simulated")
    def restitution_sim(quick): ...
"""
from __future__ import annotations

import importlib
import math
import time
import traceback

CHECK_NAMES = ("restitution", "timestep", "inertial", "isostatic", "wavepaths",
               "crossengine", "crosslammps", "hardcases", "speed", "walls")

# Parts each check is expected to have; a missing one is reported "not available".
EXPECTED_PARTS = {
    "restitution": ("theory", "simulated"),
    "timestep": ("theory",),
    "inertial": ("theory",),
    "isostatic": ("theory",),
    "wavepaths": ("theory",),
    "crossengine": ("main", "trace"),
    "crosslammps": ("main", "cycle", "path"),
    "hardcases": ("main",),
    "speed": ("main",),
    "walls": ("main",),
}

THEORY_MODULES = ("verify.restitution_theory", "verify.timestep_theory", "verify.inertial",
                  "verify.isostatic", "verify.wavepaths_check")
# Modules written by others (engine side).  Import failures are recorded, not raised.
OPTIONAL_MODULES = ["verify.engine_checks", "verify.walls", "verify.crosslammps", "verify.crosslammps_path",
                    "verify.crossengine_trace"]

_REGISTRY: dict = {}          # name -> {part: {"fn", "description", "module"}}
_UNAVAILABLE: dict = {}       # module name -> reason
_LOADED = False


def register(name, part="main", description=""):
    """Decorator: register ``fn(quick) -> dict`` as part ``part`` of check ``name``.
    Registering the same (name, part) again replaces the earlier function."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string, got {name!r}")

    def deco(fn):
        _REGISTRY.setdefault(name, {})[part] = {
            "fn": fn, "description": description or (fn.__doc__ or "").strip().split("\n")[0],
            "module": getattr(fn, "__module__", "?")}
        return fn
    return deco


def load_modules(force=False):
    """Import the theory modules (they register themselves) and the optional ones."""
    global _LOADED
    if _LOADED and not force:
        return dict(_UNAVAILABLE)
    for m in THEORY_MODULES:
        importlib.import_module(m)
    for m in OPTIONAL_MODULES:
        try:
            importlib.import_module(m)
            _UNAVAILABLE.pop(m, None)
        except ModuleNotFoundError as exc:
            if exc.name == m:
                _UNAVAILABLE[m] = f"module {m} does not exist yet"
            else:
                _UNAVAILABLE[m] = f"{m} failed to import ({exc.__class__.__name__}: {exc})"
        except Exception as exc:  # an engine module may fail in many ways; never crash
            _UNAVAILABLE[m] = f"{m} failed to import ({exc.__class__.__name__}: {exc})"
    _LOADED = True
    return dict(_UNAVAILABLE)


def registered():
    load_modules()
    return {n: sorted(p) for n, p in _REGISTRY.items()}


def _missing_reason():
    if _UNAVAILABLE:
        return "; ".join(_UNAVAILABLE.values())
    return "no module registered it (optional modules: " + ", ".join(OPTIONAL_MODULES) + ")"


def _run_part(spec, quick):
    t0 = time.perf_counter()
    try:
        out = spec["fn"](quick) or {}
    except Exception as exc:
        return {"status": f"error: {exc.__class__.__name__}: {exc}",
                "traceback": traceback.format_exc(), "figures": {}, "markdown": "",
                "plots": {}, "assertions": [], "wall_s": time.perf_counter() - t0}
    asserts = list(out.get("assertions", []))
    ok = all(bool(a.get("ok")) for a in asserts)
    return {"status": "ok" if ok else "fail", "figures": dict(out.get("figures", {})),
            "markdown": out.get("markdown", ""), "plots": dict(out.get("plots", {})),
            "assertions": asserts, "wall_s": time.perf_counter() - t0}


def run_checks(names=None, quick=False, keep_plots=False):
    """Run the named checks (default: all of CHECK_NAMES) and return a nested dict
    ``{name: {"status", "parts", "assertions", <figures...>}}``.

    status: "ok", "fail" (an assertion failed), "error: ..." (a check raised), or
    "not available: <reason>" (no part of it could run).  With keep_plots=True each entry
    also carries "_markdown" and "_plots" (not JSON-able; see `to_jsonable`)."""
    load_modules()
    names = list(names) if names else list(CHECK_NAMES)
    unknown = [n for n in names if n not in CHECK_NAMES and n not in _REGISTRY]
    if unknown:
        raise ValueError(f"names: unknown check(s) {unknown}; known: {list(CHECK_NAMES)}")
    results = {}
    for name in names:
        parts = _REGISTRY.get(name, {})
        expected = list(EXPECTED_PARTS.get(name, ())) + [p for p in parts
                                                         if p not in EXPECTED_PARTS.get(name, ())]
        entry = {"parts": {}, "assertions": []}
        md, plots, statuses = [], {}, []
        for part in expected:
            if part not in parts:
                st = f"not available: {_missing_reason()}"
                entry["parts"][part] = st
                if part != "main":
                    entry[part] = {"status": st}
                continue
            r = _run_part(parts[part], quick)
            entry["parts"][part] = r["status"]
            statuses.append(r["status"])
            for k, v in r["figures"].items():
                if k in entry and k not in ("parts", "assertions"):
                    k = f"{part}.{k}"
                entry[k] = v
            entry["assertions"] += [dict(a, part=part) for a in r["assertions"]]
            if "traceback" in r:
                entry.setdefault("tracebacks", {})[part] = r["traceback"]
            if r["markdown"]:
                md.append(r["markdown"])
            for pn, fn in r["plots"].items():
                plots[f"{name}_{pn}"] = fn
            entry.setdefault("wall_s", 0.0)
            entry["wall_s"] += r["wall_s"]
        if not statuses:
            entry["status"] = f"not available: {_missing_reason()}"
        elif any(s.startswith("error") for s in statuses):
            entry["status"] = next(s for s in statuses if s.startswith("error"))
        elif "fail" in statuses:
            entry["status"] = "fail"
        else:
            entry["status"] = "ok"
        if keep_plots:
            entry["_markdown"] = "\n\n".join(md)
            entry["_plots"] = plots
        results[name] = entry
    return results


def to_jsonable(obj):
    """Drop keys starting with '_', turn numpy scalars/arrays into Python, and non-finite
    floats into the strings 'inf', '-inf', 'nan' (strict JSON has no such numbers)."""
    try:
        import numpy as np
    except ImportError:  # pragma: no cover
        np = None
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if np is not None and isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if np is not None and isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return "nan" if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    return repr(obj)


def assertion(name, value, tolerance, ok=None, **extra):
    """Helper for check functions: ok defaults to |value| <= tolerance."""
    v = float(value)
    if ok is None:
        ok = math.isfinite(v) and abs(v) <= tolerance
    return dict(name=name, value=v, tolerance=tolerance, ok=bool(ok), **extra)
