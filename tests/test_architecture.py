"""The layer rule of docs/architecture.md, pinned: every import of both packages (module level
and lazy imports inside functions) is parsed with ``ast``; no module imports one on a higher
floor, and no two modules import each other, directly or round a longer circle."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("staticmap", "mambamos")

# Floors, lowest first; a module sits on the floor of its longest listed prefix. The two
# package roots (``staticmap``, ``mambamos``: their ``__init__``) match only themselves, so
# there is no catch-all: a module no prefix names fails ``test_every_module_sits_on_a_floor``.
FLOORS: list[tuple[str, tuple[str, ...]]] = [
    # What both packages share, in the lower one: errors, labels, files, compiled kernels.
    ("shared", ("mambamos.errors", "mambamos.labels", "mambamos.files", "mambamos.kernels")),
    (
        "network",
        (
            "mambamos",
            "mambamos.point",
            "mambamos.ops",
            "mambamos.blocks",
            "mambamos.model",
            "mambamos.presets",
            "mambamos.data",
            "mambamos.summary",
            "mambamos.unpickle",
            "mambamos.checkpoint",
            "mambamos.weights",
            "mambamos.inference",
        ),
    ),
    (
        "ground",
        (
            "staticmap.errors",
            "staticmap.output_folder",
            "staticmap.logs",
            "staticmap.output_policy",
            "staticmap.output_mount",
            "staticmap.config_yaml",
            "staticmap.config",
            "staticmap.scan",
            "staticmap.io",
            "staticmap.datasets",
            "staticmap.progress",
            "staticmap.blas",
        ),
    ),
    (
        "stages",
        (
            "staticmap.poses",
            "staticmap.integrator",
            "staticmap.simulation",
            "staticmap.metrics",
            "staticmap.topdown",
            "staticmap.info",
            "staticmap.kept_points",
            "staticmap.local_frame",
            "staticmap.compare",
            "staticmap.crop",
        ),
    ),
    # The network's front ends: they read sequences through staticmap, lazily.
    ("network front ends", ("mambamos.frontend", "mambamos.training")),
    ("labelers", ("staticmap.labelers", "staticmap.adapt")),
    (
        "build",
        (
            "staticmap.pipeline",
            "staticmap.pipeline",
            "staticmap",
            "staticmap.viewer",
            "staticmap.viewer_window",
            "staticmap.viewer_picture",
        ),
    ),
    ("cli", ("staticmap.cli", "mambamos.cli")),
]
ROOTS = ("staticmap", "mambamos")
NETWORK_FLOORS = ("shared", "network")
# The bridges from staticmap into the network (the shared floor is open to every module).
MAMBAMOS_BRIDGES = ("staticmap.labelers.mambamos", "staticmap.adapt.network")


@functools.cache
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
            inside = module == prefix or (prefix not in ROOTS and module.startswith(prefix + "."))
            if inside and len(prefix) > best:
                best, level = len(prefix), index
    assert level is not None, (
        f"{module} sits on no floor: add it to FLOORS and docs/architecture.md"
    )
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
    assert (
        "staticmap.poses.pipeline" in graph["staticmap.pipeline.inputs"]
    )  # lazy, inside a function
    assert "staticmap.scan" in graph["staticmap.io.kitti"]  # module level
    assert (
        "mambamos.training.window_motion" in graph["mambamos.training.window_augment"]
    )  # from pkg import mod


def test_no_import_circles():
    found = circles(import_graph())
    assert not found, "modules that import each other (break the circle): " + "; ".join(
        " <-> ".join(component) for component in found
    )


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


def test_every_module_sits_on_a_floor():
    unlisted = []
    for module in modules():
        try:
            floor(module)
        except AssertionError:
            unlisted.append(module)
    assert not unlisted, f"modules on no floor (add them to FLOORS): {unlisted}"


def test_an_unlisted_module_fails_the_floor_rule():
    """The test of the test: no prefix catches a new module of either package."""
    for module in ("staticmap.brand_new", "mambamos.brand_new", "staticmap.build_new.x"):
        with pytest.raises(AssertionError, match="sits on no floor"):
            floor(module)
    assert FLOORS[floor("mambamos")][0] == "network"


def test_the_network_imports_nothing_of_staticmap():
    known = modules()
    found = sorted(
        f"{known[module].relative_to(ROOT)}:{line}: imports {target}"
        for module, edges in import_graph().items()
        if module.startswith("mambamos") and FLOORS[floor(module)][0] in NETWORK_FLOORS
        for target, line in edges.items()
        if target.startswith("staticmap")
    )
    assert not found, "the network must not import staticmap:\n" + "\n".join(found)


def test_only_the_bridges_import_the_network():
    known = modules()
    callers = sorted(
        f"{known[module].relative_to(ROOT)}:{line}"
        for module, edges in import_graph().items()
        if module.startswith("staticmap") and module not in MAMBAMOS_BRIDGES
        for target, line in edges.items()
        if target.startswith("mambamos") and FLOORS[floor(target)][0] != "shared"
    )
    assert not callers, f"only {MAMBAMOS_BRIDGES} may import the network: {callers}"


def test_no_folder_circles():
    """Folders (packages) do not import each other round a circle either."""
    folders: dict[str, dict[str, int]] = {}
    for module, edges in import_graph().items():
        source = _folder(module)
        for target in edges:
            if _folder(target) != source:
                folders.setdefault(source, {})[_folder(target)] = 1
    found = circles(folders)
    assert not found, "folders that import each other: " + "; ".join(
        " <-> ".join(component) for component in found
    )


def _folder(module: str) -> str:
    """The package a module lies in (a package's ``__init__`` lies in the package itself); a
    module at a package's root is a unit of its own (``mambamos.point``, ``staticmap.config``)."""
    parent = module.rpartition(".")[0]
    if modules()[module].name == "__init__.py" or parent in ROOTS:
        return module
    return parent


def test_the_integrator_imports_only_itself_and_the_ground_floor():
    ground = FLOORS[0][1] + FLOORS[2][1]
    outside = sorted(
        (module, target)
        for module, edges in import_graph().items()
        if module.startswith("staticmap.integrator")
        for target in edges
        if not target.startswith("staticmap.integrator") and not target.startswith(ground)
    )
    assert not outside, outside


def test_the_worker_is_the_builds():
    """The labelers label: the process that shares the free space and draws is the pipeline's."""
    assert (
        "staticmap.pipeline.worker" in modules() and "staticmap.pipeline.worker_tasks" in modules()
    )
    found = []
    for module, path in modules().items():
        if not module.startswith("staticmap.labelers"):
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = (
                [alias.name for alias in node.names]
                if isinstance(node, ast.Import)
                else [node.module]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            found += [
                f"{module}: {name}"
                for name in names
                if name.startswith(("multiprocessing", "staticmap.integrator"))
            ]
    assert not found, found
