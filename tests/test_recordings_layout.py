"""The data wing's shape (scenarios/data): who it may import, no circle, no function-local import, at most 8 modules."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import scenarios.data as data

WING = Path(__file__).resolve().parents[1] / "scenarios" / "data"
#: What scenarios.data may import besides the standard library (DESIGN.md, the wings).
ALLOWED = ("numpy", "scipy", "c3d", "tpinfer", "sim.constants", "sim.types", "scenarios.plugins",
           "scenarios.layout", "scenarios.generator", "scenarios.data")


def _modules() -> dict[str, ast.Module]:
    return {p.stem: ast.parse(p.read_text()) for p in sorted(WING.glob("*.py"))}


def _imported(tree: ast.AST) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module != "__future__":
            out.append((node.lineno, node.module))
    return out


def test_at_most_eight_modules_besides_the_package():
    names = sorted(m for m in _modules() if m != "__init__")
    assert len(names) <= 8, names


def test_imports_only_what_the_wing_may():
    bad = []
    for name, tree in _modules().items():
        for line, mod in _imported(tree):
            top = mod.split(".")[0]
            if top in sys.stdlib_module_names:
                continue
            if not any(mod == a or mod.startswith(a + ".") for a in ALLOWED):
                bad.append(f"{name}.py:{line} imports {mod}")
    assert not bad, bad


def test_no_function_local_imports():
    bad = []
    for name, tree in _modules().items():
        for fn in ast.walk(tree):
            if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                bad += [f"{name}.py:{n.lineno} in {fn.name}" for n in ast.walk(fn)
                        if isinstance(n, ast.Import | ast.ImportFrom)]
    assert not bad, bad


def test_no_import_circle_and_no_import_of_the_package_from_inside():
    graph = {}
    for name, tree in _modules().items():
        mods = [m for _, m in _imported(tree) if m == "scenarios.data" or m.startswith("scenarios.data.")]
        if name != "__init__":
            assert "scenarios.data" not in mods, f"{name}.py imports the package (import the module instead)"
        graph[name] = {m.split(".")[2] for m in mods if m.count(".") >= 2}
    done: set[str] = set()

    def visit(n: str, path: tuple[str, ...]) -> None:
        assert n not in path, f"import circle: {' -> '.join((*path, n))}"
        if n in done:
            return
        for m in graph.get(n, ()):
            visit(m, (*path, n))
        done.add(n)

    for n in graph:
        visit(n, ())


def test_the_package_re_exports_what_the_project_uses():
    for name in ("RecordedObject", "RecordingSpec", "RecordingError", "MappingError", "EventDetectionError",
                 "demonstration_from_recording", "import_recordings", "load_mapping", "build_recording",
                 "read_take", "Track", "Recording"):
        assert name in data.__all__ and hasattr(data, name), name
