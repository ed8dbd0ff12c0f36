"""The layer rule of docs/architecture.md, pinned: every import of both packages (module level
and lazy imports inside functions) is parsed with ``ast``; no module imports one on a higher
floor, and no two modules import each other, directly or round a longer circle."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("staticmap", "mambamos")

# Floors, lowest first; a module sits on the floor of its longest listed prefix.
FLOORS: list[tuple[str, tuple[str, ...]]] = [
    ("ground", ("staticmap.errors", "staticmap.atomic", "staticmap.output_folder", "staticmap.logs",
                "staticmap.output_policy", "staticmap.output_mount", "staticmap.config_yaml",
                "staticmap.config", "staticmap.scan", "staticmap.labels", "staticmap.io",
                "staticmap.datasets", "staticmap.kernels")),
    ("stages", ("staticmap.poses", "staticmap.integrator", "staticmap.simulation",
                "staticmap.metrics", "staticmap.topdown", "staticmap.info", "staticmap.kept_points",
                "staticmap.local_frame", "staticmap.compare")),
    ("mambamos", ("mambamos",)),
    ("labelers", ("staticmap.labelers",)),
    ("build", ("staticmap.build", "staticmap")),
    ("cli", ("staticmap.cli", "mambamos.cli")),
]
# The one bridge from staticmap into the network.
MAMBAMOS_BRIDGE = "staticmap.labelers.mambamos"


def modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def _resolve(name: str, known: dict[str, Path]) -> str | None:
    while name and name not in known:
        name = name.rpartition(".")[0]
    return name or None


def import_graph() -> dict[str, dict[str, int]]:
    """module -> {imported module of the two packages: line of the first such import}."""
    known = modules()
    graph: dict[str, dict[str, int]] = {}
    for module, path in known.items():
        edges: dict[str, int] = {}
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                assert node.level == 0, f"{path}:{node.lineno}: relative import"
                # ``from pkg import name`` imports the submodule pkg.name when there is one
                names = [f"{node.module}.{alias.name}" for alias in node.names]
            else:
                continue
            for name in names:
                target = _resolve(name, known)
                if target and target != module:
                    edges.setdefault(target, node.lineno)
        graph[module] = edges
    return graph


def floor(module: str) -> int:
    best, level = -1, None
    for index, (_, prefixes) in enumerate(FLOORS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, level = len(prefix), index
    assert level is not None, f"{module} sits on no floor: add it to FLOORS and docs/architecture.md"
    return level


def circles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(module: str) -> None:
        index[module] = low[module] = len(index)
        stack.append(module)
        on_stack.add(module)
        for target in graph.get(module, {}):
            if target not in index:
                visit(target)
                low[module] = min(low[module], low[target])
            elif target in on_stack:
                low[module] = min(low[module], index[target])
        if low[module] == index[module]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == module:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for module in sorted(graph):
        if module not in index:
            visit(module)
    return found


def test_the_parser_sees_module_level_and_lazy_imports():
    graph = import_graph()
    assert "staticmap.poses.pipeline" in graph["staticmap.build.inputs"]  # lazy, inside a function
    assert "staticmap.scan" in graph["staticmap.io.kitti"]  # module level
    assert "mambamos.training.window_motion" in graph["mambamos.training.window_augment"]  # from pkg import mod


def test_no_import_circles():
    found = circles(import_graph())
    assert not found, "modules that import each other (break the circle): " + "; ".join(
        " <-> ".join(component) for component in found)


def test_no_import_goes_up_a_floor():
    known = modules()
    upward = [
        f"{known[module].relative_to(ROOT)}:{line}: {module} ({FLOORS[floor(module)][0]}) imports "
        f"{target} ({FLOORS[floor(target)][0]})"
        for module, edges in sorted(import_graph().items())
        for target, line in sorted(edges.items())
        if floor(target) > floor(module)
    ]
    assert not upward, "imports against the layer rule:\n" + "\n".join(upward)


def test_only_the_labeler_bridge_imports_mambamos():
    known = modules()
    callers = sorted(
        f"{known[module].relative_to(ROOT)}:{line}"
        for module, edges in import_graph().items()
        if module.startswith("staticmap") and module != MAMBAMOS_BRIDGE
        for target, line in edges.items() if target.startswith("mambamos")
    )
    assert not callers, f"only {MAMBAMOS_BRIDGE} may import mambamos: {callers}"


def test_the_integrator_imports_only_itself_and_the_ground_floor():
    ground = FLOORS[0][1]
    outside = sorted(
        (module, target) for module, edges in import_graph().items()
        if module.startswith("staticmap.integrator")
        for target in edges
        if not target.startswith("staticmap.integrator") and not target.startswith(ground)
    )
    assert not outside, outside
