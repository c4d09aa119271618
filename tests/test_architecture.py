"""The package's architecture: imports run one way (no cycles), layers are respected, the core
never imports an extra, and nothing forces a matplotlib backend."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "tbgcontrol"

#: Layers, bottom first. A module may import only from its own layer or the ones below.
LAYERS = [
    {"errors", "_validate", "io", "_progress", "_jit"},
    {"timebase", "clock", "geometry", "law", "plant"},
    {"controllers"},
    {"robot"},
    {"simulation"},
    {"analysis"},
    {"physics", "viz", "paper"},
    {"ros"},
    {"cli", "__main__", "__init__"},
]
#: Upward imports that are allowed: a result's ``.plot()`` hands off to its figure module
#: lazily (inside the method), as python-control's results do.
LAZY_UPWARD = {("tbgcontrol.simulation.result", "tbgcontrol.viz.plotting")}
EXTRAS = {"pybullet", "rclpy", "numba", "geometry_msgs", "nav_msgs", "std_msgs"}


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["tbgcontrol", *parts])


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
    )


def _imports(path: Path) -> set[str]:
    """Every tbgcontrol module imported by ``path``, function-local imports included."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    me = _module_name(path)
    pkg = me if path.name == "__init__.py" else me.rsplit(".", 1)[0]
    out: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                continue
            if isinstance(child, ast.ImportFrom):
                if child.level:
                    base = pkg.split(".")
                    base = base[: len(base) - (child.level - 1)]
                    mod = ".".join(base + ([child.module] if child.module else []))
                else:
                    mod = child.module or ""
                if mod.startswith("tbgcontrol"):
                    out.add(mod)
                    for alias in child.names:
                        out.add(f"{mod}.{alias.name}")
            elif isinstance(child, ast.Import):
                out.update(a.name for a in child.names if a.name.startswith("tbgcontrol"))
            visit(child)

    visit(tree)
    return out


def _graph() -> dict[str, set[str]]:
    files = {_module_name(p): p for p in SRC.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        graph[name] = {m for m in _imports(path) if m in files and m != name}
    return graph


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _layer(module: str) -> int:
    top = _top(module)
    for i, layer in enumerate(LAYERS):
        if top in layer:
            return i
    raise AssertionError(f"{module} is in no layer: add it to LAYERS in this test")


def test_no_import_cycles() -> None:
    graph = _graph()
    # a package's __init__ re-exports its modules: the edge module -> its own package's
    # __init__ (by `from . import x`) is not an import of the package's contents
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(n: str) -> None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if n.startswith(m + ".") or m == "tbgcontrol":
                continue  # a module importing from its parent package's __init__
            if state.get(m) == 1:
                cycle = [*stack[stack.index(m) :], m]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if state.get(m) is None:
                dfs(m)
        stack.pop()
        state[n] = 2

    for node in sorted(graph):
        if state.get(node) is None:
            dfs(node)


def test_imports_run_down_the_layers() -> None:
    bad = []
    for mod, deps in _graph().items():
        if mod == "tbgcontrol":
            continue
        for d in deps:
            if d == "tbgcontrol":
                continue
            if _layer(d) > _layer(mod) and (mod, d) not in LAZY_UPWARD:
                bad.append(f"{mod} imports {d}")
    assert not bad, "upward imports:\n" + "\n".join(sorted(bad))


def test_core_never_imports_an_extra() -> None:
    bad = []
    for path in SRC.rglob("*.py"):
        top = _top(_module_name(path))
        if top in {"physics", "ros"}:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [node.module]
            bad += [f"{path.name}: {n}" for n in names if n.split(".")[0] in EXTRAS]
    # the compiled kernel is optional: it may be imported only inside a try/except fallback
    # (_kernel) or lazily behind a check that numba is installed (_jit)
    bad = [b for b in bad if not ("numba" in b and ("_kernel" in b or b.startswith("_jit.py")))]
    assert not bad, bad


def test_package_never_sets_the_matplotlib_backend() -> None:
    for path in SRC.rglob("*.py"):
        assert "matplotlib.use(" not in path.read_text(encoding="utf-8"), path


@pytest.mark.parametrize("module", ["tbgcontrol", "tbgcontrol.cli"])
def test_import_does_not_change_the_users_backend(module: str) -> None:
    code = (
        "import matplotlib; matplotlib.use('svg'); "
        f"import {module}; import tbgcontrol.viz.plotting; "
        "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend()"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_readme_python_uses_top_level_imports_only() -> None:
    readme = (SRC.parents[1] / "README.md").read_text(encoding="utf-8")
    blocks = readme.split("```python")[1:]
    assert blocks, "the README shows Python"
    for block in blocks:
        code = block.split("```")[0]
        for line in code.splitlines():
            if line.startswith(("from tbgcontrol", "import tbgcontrol")):
                assert line.startswith("from tbgcontrol import"), line
