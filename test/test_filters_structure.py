# Copyright 2026 hppf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""The package's import structure: no circles in the core, nothing below the commands.

Walks the real source files' import statements (module level and inside functions, which
a lazy import would hide from a plain ``import``) and looks for cycles among the modules of
``hppf_ros.filters``, ``hppf_ros.motion`` and everything they reach.
"""

from __future__ import annotations

import ast
from pathlib import Path

import hppf_ros

ROOT = Path(hppf_ros.__file__).parent


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in ROOT.rglob("*.py")}


def imports_of(path: Path, known: dict[str, Path]) -> set[str]:
    """The package modules ``path`` imports (``from a.b import c`` is ``a.b.c`` if a module)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{a.name}" for a in node.names] + [node.module]
        else:
            continue
        for name in names:
            if name in known:
                out.add(name)
    return out


def import_graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports_of(path, known) for name, path in known.items()}


def cycles_from(graph: dict[str, set[str]], starts: list[str]) -> list[list[str]]:
    """Import cycles reachable from ``starts`` (package ``__init__`` edges left out).

    An ``__init__`` re-exporting its submodules imports them and they import it back (as
    a parent package); that is how packages work, not a circle between modules.
    """
    found, state = [], {}

    def visit(node: str, stack: list[str]) -> None:
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if nxt == node or node.startswith(nxt + ".") or nxt.startswith(node + "."):
                continue
            if ROOT.joinpath(*nxt.split(".")[1:], "__init__.py").is_file():
                continue
            if state.get(nxt) == "open":
                found.append([*stack[stack.index(nxt):], nxt])
            elif nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = "done"

    for start in starts:
        if start not in state:
            visit(start, [start])
    return found


def test_filters_and_motion_modules_import_no_circle():
    graph = import_graph()
    starts = sorted(m for m in graph if m.startswith(("hppf_ros.filters.", "hppf_ros.motion.")))
    assert len(starts) >= 14
    assert cycles_from(graph, starts) == []


def test_the_cycle_walker_finds_a_circle():
    graph = {"hppf_ros.a": {"hppf_ros.b"}, "hppf_ros.b": {"hppf_ros.c"},
             "hppf_ros.c": {"hppf_ros.a"}}
    assert cycles_from(graph, ["hppf_ros.a"]) == [["hppf_ros.a", "hppf_ros.b", "hppf_ros.c",
                                                  "hppf_ros.a"]]


def test_nothing_below_the_commands_imports_them():
    graph = import_graph()
    offenders = {m: sorted(d for d in deps if d.startswith("hppf_ros.commands"))
                 for m, deps in graph.items()
                 if not m.startswith("hppf_ros.commands") and m != "hppf_ros.cli"}
    assert {m: d for m, d in offenders.items() if d} == {}
