"""One direction of dependency (issue 8, part 4): engine_ext <- studies <- {verify, bench}.

Every .py under engine_ext/python, studies, verify and bench is parsed (AST: module-level and
function-level imports, relative imports resolved, importlib.import_module / __import__ with a
constant name). A package may import itself and the packages to its left; nothing imports
verify or bench but themselves (tests excepted). A failure names the file, the line and the
arrow. The packages are importable through the .pth of scripts/setup.sh, so no module edits
sys.path (the one exception adds YADE's own Debian library folder, not the project's).
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PROJECT = ("engine_ext", "studies", "verify", "bench")
ALLOWED = {
    "engine_ext": {"engine_ext"},
    "studies": {"engine_ext", "studies"},
    "verify": {"engine_ext", "studies", "verify"},
    "bench": {"engine_ext", "studies", "bench"},
}
SOURCES = {"engine_ext": ROOT / "engine_ext" / "python", "studies": ROOT / "studies",
           "verify": ROOT / "verify", "bench": ROOT / "bench"}
SYS_PATH_ALLOWED = {("studies/interop/yade_io.py", "import_yade")}   # YADE's /usr/lib/.../yade-double/py


def _module_parts(path, package):
    """Dotted-name parts of a source file (engine_ext/python holds the package folder itself)."""
    parts = list(path.relative_to(SOURCES[package]).with_suffix("").parts)
    if package != "engine_ext":
        parts = [package] + parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return parts


def imported_modules(tree, module_parts, is_package):
    """(line, dotted name) of every import in the tree, relative ones made absolute."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module_parts if is_package else module_parts[:-1]
                base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.append((node.lineno, name))
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            f = node.func
            fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if fname in ("import_module", "__import__"):
                out.append((node.lineno, node.args[0].value))
    return out


def violations_in(source, filename, package, module_parts, is_package=False):
    """Arrows that run back, as 'file:line: package imports X (allowed: ...)'."""
    bad = []
    for line, name in imported_modules(ast.parse(source, filename), module_parts, is_package):
        top = name.split(".")[0]
        if top in PROJECT and top not in ALLOWED[package]:
            bad.append(f"{filename}:{line}: {package} imports {name} "
                       f"(allowed: {', '.join(sorted(ALLOWED[package]))} and outside packages)")
    return bad


def sys_path_edits_in(source, filename):
    """Calls sys.path.insert/append/extend outside SYS_PATH_ALLOWED, as 'file:line: ...'."""
    bad = []

    def visit(node, owner):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                visit(child, child.name)
                continue
            if isinstance(child, ast.Call) and isinstance(child.func, ast.Attribute) \
                    and child.func.attr in ("insert", "append", "extend") \
                    and ast.unparse(child.func.value) == "sys.path" and (filename, owner) not in SYS_PATH_ALLOWED:
                bad.append(f"{filename}:{child.lineno}: sys.path.{child.func.attr} in {owner} (the .pth of "
                           f"scripts/setup.sh makes the packages importable)")
            visit(child, owner)

    visit(ast.parse(source, filename), "<module>")
    return bad


def _files():
    for package, folder in SOURCES.items():
        for path in sorted(folder.rglob("*.py")):
            yield package, path


def test_sources_found():
    names = {str(p.relative_to(ROOT)) for _, p in _files()}
    for must in ("engine_ext/python/engine_ext/state_io.py", "studies/campaign1/__init__.py", "studies/core/runner.py",
                 "verify/wavepaths.py", "bench/__main__.py"):
        assert must in names, must


def test_no_arrow_runs_back():
    bad = []
    for package, path in _files():
        bad += violations_in(path.read_text(encoding="utf-8"), str(path.relative_to(ROOT)), package,
                             _module_parts(path, package), path.name == "__init__.py")
    assert not bad, "imports against engine_ext <- studies <- {verify, bench}:\n" + "\n".join(bad)


def test_no_sys_path_edits():
    bad = []
    for folder in list(SOURCES.values()) + [ROOT / "tests", ROOT / "results"]:
        for path in sorted(folder.rglob("*.py")):
            bad += sys_path_edits_in(path.read_text(encoding="utf-8"), str(path.relative_to(ROOT)))
    assert not bad, "\n".join(bad)


BAD_STUDY = """\
import math
from studies.physics import wavepaths


def helper():
    from verify.inertial import inertial_number_eq332   # a study taking its numbers from verify
    return inertial_number_eq332


def other():
    import importlib
    return importlib.import_module("bench.yade_runner")
"""


@pytest.mark.parametrize("package, module, source, expect", [
    ("studies", ["studies", "x"], BAD_STUDY, ["studies/x.py:6: studies imports verify.inertial",
                                              "studies/x.py:12: studies imports bench.yade_runner"]),
    ("engine_ext", ["engine_ext", "y"], "from studies.specimen import format\n", ["engine_ext/y.py:1: engine_ext imports"]),
    ("verify", ["verify", "z"], "from .registry import register\nfrom bench import yade_runner\n",
     ["verify/z.py:2: verify imports bench "]),
    ("bench", ["bench", "w"], "def f():\n    from verify import wavepaths\n", ["bench/w.py:2: bench imports verify"]),
    ("verify", ["verify", "ok"], "from . import registry\nfrom studies.physics import wavepaths\nimport engine_ext\n", []),
])
def test_checker_fails_on_a_bad_arrow(package, module, source, expect):
    """The checker itself: a deliberately bad import is reported with file and line."""
    fname = "/".join(module) + ".py"
    bad = violations_in(source, fname, package, module)
    assert len(bad) == len(expect), bad
    for got, want in zip(bad, expect):
        assert got.startswith(want), (got, want)


def test_checker_resolves_relative_imports():
    """`from ..verify import x` inside studies/campaign1/paths.py runs back; `from . import y` does not."""
    bad = violations_in("from . import config\nfrom ..physics import wavepaths\n", "studies/campaign1/paths.py", "studies",
                        ["studies", "campaign1", "paths"])
    assert bad == []
    tree = ast.parse("from ..verify import x\n")
    assert imported_modules(tree, ["studies", "campaign1", "paths"], False) == [(1, "studies.verify")]
    tree = ast.parse("from ...verify import x\n")
    assert imported_modules(tree, ["studies", "campaign1", "paths"], False) == [(1, "verify")]
    assert violations_in("from ...verify import x\n", "studies/campaign1/paths.py", "studies",
                         ["studies", "campaign1", "paths"])


def test_sys_path_checker_fails_on_an_edit():
    src = "import sys\nsys.path.insert(0, '/x')\n\ndef f():\n    sys.path.append('/y')\n"
    assert sys_path_edits_in(src, "studies/x.py") == [
        "studies/x.py:2: sys.path.insert in <module> (the .pth of scripts/setup.sh makes the packages importable)",
        "studies/x.py:5: sys.path.append in f (the .pth of scripts/setup.sh makes the packages importable)"]


def import_graph(sources):
    """{module: {project modules it imports}} from {module: (source, is_package)}; `from X import
    Y` counts as importing X.Y where that is a module. A package and its own modules are no
    circle (the package's __init__ may re-export them), so those arrows are left out."""
    graph = {}
    for mod, (src, is_pkg) in sources.items():
        deps = set()
        for node in ast.walk(ast.parse(src, mod)):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                if node.level:
                    base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
                    head = ".".join(base + ([node.module] if node.module else []))
                else:
                    head = node.module or ""
                names = [head] + [f"{head}.{a.name}" for a in node.names]
            for n in names:
                if n in sources and n != mod and not (n.startswith(mod + ".") or mod.startswith(n + ".")):
                    deps.add(n)
        graph[mod] = deps
    return graph


def circles(graph):
    """The import circles of the graph: each strongly connected set of two or more modules
    (Tarjan), sorted."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def _project_sources():
    out = {}
    for package, path in _files():
        parts = _module_parts(path, package)
        out[".".join(parts)] = (path.read_text(), path.name == "__init__.py")
    return out


def test_no_import_circle():
    """No two modules import each other, directly or round a longer loop (function-level imports
    count: they are an arrow too)."""
    found = circles(import_graph(_project_sources()))
    assert not found, "import circles: " + "; ".join(" <-> ".join(c) for c in found)


def test_circle_checker_finds_direct_and_longer_circles():
    src = {"studies.a": ("from studies import b\n", False), "studies.b": ("def f():\n    import studies.a\n", False),
           "studies.c": ("from studies.d import x\n", False), "studies.d": ("from . import e\n", False),
           "studies.e": ("import studies.c\n", False), "studies": ("from studies import a\n", True),
           "studies.f": ("import studies.a\n", False)}
    assert circles(import_graph(src)) == [["studies.a", "studies.b"], ["studies.c", "studies.d", "studies.e"]]
