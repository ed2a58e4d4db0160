"""The public namespace behaves as documented in a fresh interpreter, whatever was imported first.

Each check runs in its own subprocess: import order inside this pytest process (which has
imported half the package by now) must not decide whether a name is a function or a module.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "dynmodel"


def _fresh(code: str) -> str:
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    return result.stdout.strip()


def test_api_names_match_api_module():
    import dynmodel
    import dynmodel.api

    assert set(dynmodel._API_NAMES) == set(dynmodel.api.__all__)


@pytest.mark.parametrize("first_import", ["", "import dynmodel.alignment, dynmodel.rendering"])
def test_verbs_stay_functions_after_subpackage_import(first_import):
    out = _fresh(
        f"{first_import}\n"
        "import inspect, dynmodel as dm\n"
        "print(inspect.isfunction(dm.align), inspect.isfunction(dm.render))\n"
        "print(list(inspect.signature(dm.align).parameters)[:2])\n"
    )
    flags, params = out.splitlines()
    assert flags == "True True"
    assert params == "['trajectories', 'method']"


def test_engine_importable_and_its_docstring_example_runs():
    out = _fresh(
        "import numpy as np\n"
        "from dynmodel import alignment\n"
        "res = alignment.dtw(np.sin(np.linspace(0, 6, 40)), np.sin(np.linspace(0, 6, 50) ** 1.1))\n"
        "print(res.path.shape[1])\n"
    )
    assert out == "2"


def test_dir_lists_the_api():
    out = _fresh("import dynmodel as dm; print(' '.join(dir(dm)))").split()
    for name in ("align", "render", "fit_dynamics", "exaggerate", "alignment", "rendering", "load"):
        assert name in out


def test_unknown_attribute_is_an_attribute_error():
    out = _fresh(
        "import dynmodel as dm\n"
        "try:\n    dm.allign\nexcept AttributeError as e:\n    print(e)\n"
    )
    assert "allign" in out


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, modules) -> set[str]:
    """The dynmodel modules that ``path`` imports at module level (not inside functions).

    ``from package import submodule`` depends on the submodule only; ``from package import name``
    on the package's ``__init__``.
    """
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("dynmodel")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("dynmodel"):
                for alias in node.names:
                    child = f"{target}.{alias.name}"
                    found.add(child if child in modules else target)
    return found


def test_import_graph_has_no_cycles():
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph = {m: {t for t in _imports(p, modules) if t in modules and t != m} for m, p in modules.items()}
    cycles = []
    state = {}

    def visit(node, stack):
        state[node] = "open"
        stack.append(node)
        for nxt in graph[node]:
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert cycles == [], "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)
