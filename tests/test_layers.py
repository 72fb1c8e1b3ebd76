"""The package's architecture, checked: imports go down the layers, never up, no cycles;
functions stay short enough to follow in one sitting, or say why not. Module size follows
the concept a module holds, not a number.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "capaman_nlp"

#: Layer of each top-level module or subpackage (lower imports nothing higher).
LAYERS = {
    "exceptions": 0,
    "units": 0,
    "interrupts": 0,
    "model": 1,
    "problem": 2,
    "records": 3,
    "reports": 4,
    "transcription": 5,
    "planning": 6,
    "studies": 7,
    "apps": 8,
    "sim": 8,
}
#: The entry points sit above everything.
EXEMPT = {"cli", "cli_args", "__main__", "__init__"}
#: A function a reader follows in one sitting: about a screen of logic, counted in
#: statements so that the layout (one argument a line) does not move it.
MAX_FUNCTION_STATEMENTS = 45


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def imports_of(name: str, path: Path) -> set[str]:
    """Every capaman_nlp module ``name`` imports, at module level or inside functions."""
    is_pkg = path.name == "__init__.py"
    here = name.split(".") if is_pkg else name.split(".")[:-1]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("capaman_nlp"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            elif node.module and node.module.startswith("capaman_nlp"):
                mod = node.module
            else:
                continue
            out.add(mod)
            for a in node.names:  # "from . import x" may name a submodule
                if f"{mod}.{a.name}" in MODULES:
                    out.add(f"{mod}.{a.name}")
    return {m for m in out if m in MODULES and m != name}


GRAPH = {name: imports_of(name, path) for name, path in MODULES.items()}


def layer(name: str) -> int | None:
    parts = name.split(".")
    if len(parts) == 1:
        return None  # the package itself
    top = parts[1]
    return None if top in EXEMPT else LAYERS[top]


def test_every_module_has_a_layer():
    for name in MODULES:
        parts = name.split(".")
        assert len(parts) == 1 or parts[1] in LAYERS or parts[1] in EXEMPT, f"{name} has no layer"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_go_down(name):
    mine = layer(name)
    if mine is None:
        return
    for dep in GRAPH[name]:
        theirs = layer(dep)
        assert theirs is not None and theirs <= mine, (
            f"{name} (layer {mine}) imports {dep} (layer {theirs})"
        )
        if theirs == mine:
            assert dep.split(".")[1] == name.split(".")[1] or mine == 0, (
                f"{name} imports {dep}: sibling subpackages of one layer stay apart"
            )


def test_no_import_cycles():
    """Depth-first search over the import graph of the layered modules."""
    graph = {
        n: {d for d in deps if layer(d) is not None}
        for n, deps in GRAPH.items()
        if layer(n) is not None
    }
    state: dict[str, int] = {}

    def visit(n: str, stack: list[str]) -> None:
        state[n] = 1
        for d in graph.get(n, ()):
            if state.get(d) == 1:
                raise AssertionError(
                    "import cycle: " + " -> ".join(stack[stack.index(d) :] + [n, d])
                )
            if d not in state:
                visit(d, stack + [n])
        state[n] = 2

    for n in graph:
        if n not in state:
            visit(n, [])


def test_the_checker_sees_a_violation():
    """The parser resolves relative and deferred imports (so the tests above can fail)."""
    assert "capaman_nlp.model.kinematics" in GRAPH["capaman_nlp.problem.poses"]
    deferred = GRAPH["capaman_nlp.reports.robustness_files"]  # imports figures in a function only
    assert "capaman_nlp.reports.figures" in deferred
    assert layer("capaman_nlp.planning.planner") > layer("capaman_nlp.records")


def statements(node: ast.AST) -> int:
    """The statements in a function's body, nested ones included (its docstring too)."""
    return sum(isinstance(n, ast.stmt) for n in ast.walk(node)) - 1


@pytest.mark.parametrize("name", sorted(MODULES))
def test_functions_are_short(name):
    """A long function says why in its docstring ("Long because ...")."""
    tree = ast.parse(MODULES[name].read_text())
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            size = statements(node)
            why = "Long because" in (ast.get_docstring(node) or "")
            assert size <= MAX_FUNCTION_STATEMENTS or why, f"{name}.{node.name}: {size} statements"


def test_the_size_check_counts_statements_not_lines():
    """Laying a call out one argument a line changes nothing; another statement counts."""
    one = "def f(x):\n    'Doc.'\n    return g(x, 1, 2)\n"
    spread = "def f(x):\n    'Doc.'\n    return g(\n        x,\n        1,\n        2,\n    )\n"
    two = "def f(x):\n    'Doc.'\n    y = x\n    if y:\n        return g(y)\n"
    size = [statements(ast.parse(src).body[0]) for src in (one, spread, two)]
    assert size == [2, 2, 4]
