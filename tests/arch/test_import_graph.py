"""The import graph, read from the AST of every module of fvs_rsi and sim (imports inside
functions count; those under ``if TYPE_CHECKING:`` do not, they never run):

    3  commands on top          fvs_rsi.cli, fvs_rsi.__main__, fvs_rsi.commands
    2  beneath them             fvs_rsi.service, fvs_rsi.scan, fvs_rsi.analysis, sim
    1  the ground               fvs_rsi.protocol, .control, .vision and the root modules
                                (config, pose, logs, realtime, errors; the package facade)

No arrow runs up a level, the ground's three rooms do not import one another, and no module
imports itself round a circle.
"""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
TOP = {"cli", "__main__", "commands"}
MIDDLE = {"service", "scan", "analysis", "doctor", "calibrate"}
GROUND_ROOMS = {"protocol", "control", "vision"}


def module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def level(module: str) -> int:
    parts = module.split(".")
    if parts[0] == "sim":
        return 2
    room = parts[1] if len(parts) > 1 else ""
    return 3 if room in TOP else 2 if room in MIDDLE else 1


def room(module: str) -> str:
    parts = module.split(".")
    return parts[0] if parts[0] == "sim" or len(parts) == 1 else parts[1]


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports_of(tree: ast.AST, known: set[str]) -> set[str]:
    """The project modules imported (``from a.b import c`` is a.b.c when that is a module)."""
    found: set[str] = set()
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node):
            stack.extend(node.orelse)
            continue
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
        stack.extend(ast.iter_child_nodes(node))
    return {m for m in found if m in known}


def graph() -> dict[str, set[str]]:
    paths = [*REPO.joinpath("fvs_rsi").rglob("*.py"), *REPO.joinpath("sim").rglob("*.py")]
    names = {module_name(p): p for p in paths}
    known = set(names)
    return {m: imports_of(ast.parse(p.read_text()), known) - {m} for m, p in names.items()}


GRAPH = graph()


def test_the_graph_covers_the_project() -> None:
    assert "fvs_rsi.service.core" in GRAPH and "fvs_rsi.commands.serve" in GRAPH
    assert "fvs_rsi.service.core" in GRAPH["fvs_rsi.service.runner"]


def test_no_arrow_runs_up() -> None:
    up = [
        f"{a} -> {b}"
        for a, targets in GRAPH.items()
        for b in targets
        if level(b) > level(a) and b != "fvs_rsi"  # the package itself is the ground's facade
    ]
    assert up == []


def test_the_ground_rooms_do_not_import_one_another() -> None:
    across = [
        f"{a} -> {b}"
        for a, targets in GRAPH.items()
        for b in targets
        if room(a) in GROUND_ROOMS and room(b) in GROUND_ROOMS and room(a) != room(b)
    ]
    assert across == []


def _cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One circle in the graph, or None (depth-first search, iterative)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for start in sorted(edges):
        if start in state:
            continue
        path = [start]
        iters = [iter(sorted(edges[start]))]
        state[start] = 1
        while iters:
            nxt = next(iters[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                iters.pop()
            elif state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                iters.append(iter(sorted(edges.get(nxt, ()))))
    return None


def test_no_module_and_no_room_imports_round_a_circle() -> None:
    assert _cycle(GRAPH) is None
    rooms: dict[str, set[str]] = {}
    for a, targets in GRAPH.items():
        rooms.setdefault(room(a), set()).update(room(b) for b in targets if room(b) != room(a))
    assert _cycle(rooms) is None


def test_the_circle_finder_finds_one() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
