"""The import graph of the project: packages layered one way, scenarios/ in wings with no import circle.

``tpinfer`` imports neither ``sim`` nor ``scenarios`` nor mujoco; ``sim`` imports neither ``tpinfer`` nor
``scenarios``; inside ``scenarios`` every wing imports only wings below it (:data:`WINGS`), never through
its own package's facade, with no circle among modules; an import inside a function is only of a heavy
optional library (rendering, the viewer, matplotlib, ray); a folder of scenarios/ holds at most 8 modules.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The wings of scenarios/ from the bottom up; a wing may import those before it (one layer may hold two
#: wings that do not import each other).
WINGS: tuple[tuple[str, ...], ...] = (
    ("plugins",), ("layout",), ("generator",), ("data",), ("tasks",), ("methods",), ("episode",), ("sweep",),
    ("report", "bench"), ("cli",),
)
#: What may be imported inside a function: heavy libraries that only some commands need.
LOCAL_OK = ("matplotlib", "mujoco.viewer", "sim.render", "ray", "imageio", "PIL")
#: Most modules a folder of the packages may hold (``__init__`` and ``__main__`` not counted).
MAX_MODULES = 8


def _modules(package: str) -> dict[str, Path]:
    out = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(path: Path, name: str) -> list[tuple[str, bool, int]]:
    """(imported module, at module level, line) of every import in a module (relative ones resolved)."""
    tree = ast.parse(path.read_text())
    typing_only = set()
    for node in ast.walk(tree):  # ``if TYPE_CHECKING:`` imports are for the type checker, not run
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.dump(node.test):
            typing_only |= {id(n) for n in ast.walk(node)}
    top = {id(n) for n in tree.body}
    for node in tree.body:  # imports under a module-level if/try count as module level
        if isinstance(node, ast.If | ast.Try):
            top |= {id(n) for n in ast.walk(node)}
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            out += [(a.name, id(node) in top, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = name.split(".") if is_pkg else name.split(".")[:-1]
                pkg = pkg[: len(pkg) - node.level + 1]
                base = ".".join([*pkg, base] if base else pkg)
            out += [(f"{base}.{a.name}", id(node) in top, node.lineno) for a in node.names]
    return out


def _resolve(target: str, modules: dict[str, Path]) -> str | None:
    """The project module ``target`` names (a module, or the package of an imported name)."""
    while target and target not in modules:
        target = target.rpartition(".")[0]
    return target or None


def _wing(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def _layer(wing: str) -> int:
    return next(i for i, layer in enumerate(WINGS) if wing in layer)


@pytest.fixture(scope="module")
def graph():
    modules = {**_modules("scenarios"), **_modules("tpinfer"), **_modules("sim")}
    edges = defaultdict(list)
    for name, path in modules.items():
        for target, at_top, line in _imports(path, name):
            edges[name].append((target, _resolve(target, modules), at_top, line))
    return modules, edges


def test_core_packages_import_one_way(graph):
    _, edges = graph
    bad = [f"{m}:{line} imports {t}" for m, es in edges.items() for t, _, _, line in es
           if (m.startswith("tpinfer") and t.split(".")[0] in ("sim", "scenarios", "mujoco", "dm_control", "mink"))
           or (m.startswith("sim") and t.split(".")[0] in ("tpinfer", "scenarios"))]
    assert not bad, "\n".join(bad)


def test_every_scenarios_module_belongs_to_a_wing(graph):
    modules, _ = graph
    wings = {w for layer in WINGS for w in layer}
    stray = [m for m in modules if m.startswith("scenarios.") and _wing(m) not in wings]
    assert not stray, f"modules outside the wings {sorted(wings)}: {stray}"


def test_wings_import_only_wings_below_them_and_never_their_own_facade(graph):
    _, edges = graph
    bad = []
    for m, es in edges.items():
        if not m.startswith("scenarios."):
            continue
        for target, mod, _, line in es:
            if mod is None or not mod.startswith("scenarios"):
                continue
            w, tw = _wing(m), _wing(mod)
            if tw is None:  # the scenarios package itself
                continue
            if _layer(tw) > _layer(w) or (_layer(tw) == _layer(w) and tw != w):
                bad.append(f"{m}:{line} imports {target} (wing {tw} is not below wing {w})")
            facade = f"scenarios.{w}"
            if tw == w and mod == facade and m not in (facade, f"{facade}.__main__"):
                bad.append(f"{m}:{line} imports {target} through its own wing's package; import the module")
    assert not bad, "\n".join(bad)


def test_no_import_circle_among_modules(graph):
    modules, edges = graph
    adj = {m: sorted({mod for _, mod, top, _ in es if top and mod and mod != m}) for m, es in edges.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for n in adj.get(m, ()):
            # a module importing a submodule of its own package goes through the package first: not a circle
            if m.startswith(n + ".") or n.startswith(m + "."):
                continue
            if state.get(n) == 1:
                cycles.append(" -> ".join([*stack[stack.index(n):], n]))
            elif n not in state:
                visit(n, [*stack, n])
        state[m] = 2

    for m in modules:
        if m not in state:
            visit(m, [m])
    assert not cycles, "import circles:\n" + "\n".join(cycles)


def test_function_local_imports_are_only_of_heavy_optional_libraries(graph):
    _, edges = graph
    bad = [f"{m}:{line} imports {t} inside a function" for m, es in edges.items() if m.startswith("scenarios")
           for t, mod, top, line in es if not top and not t.startswith(LOCAL_OK)
           and not (mod is None and t.split(".")[0] in ("typing",))]
    assert not bad, "\n".join(sorted(set(bad)))


def test_a_folder_holds_at_most_eight_modules():
    crowded = []
    for package in ("scenarios",):
        for folder in [ROOT / package, *[p for p in (ROOT / package).rglob("*") if p.is_dir()]]:
            if folder.name == "__pycache__":
                continue
            mods = [p for p in folder.glob("*.py") if p.stem not in ("__init__", "__main__")]
            if len(mods) > MAX_MODULES:
                crowded.append(f"{folder.relative_to(ROOT)}: {len(mods)} modules")
    assert not crowded, "\n".join(crowded)
