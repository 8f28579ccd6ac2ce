"""The house's shape, checked on the import graph (grimp) and the syntax trees of our packages."""

from __future__ import annotations

import ast
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("gcs", "sitl", "missions", "planning")  # each may import only those after it
# typeshed's only name for what add_subparsers returns; not one of our modules' private names
ALLOWED_PRIVATE = {"argparse._SubParsersAction"}


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    return grimp.build_graph(*LAYERS)


def test_no_import_circles(graph):
    circles = set()
    for module in graph.modules:
        for imported in graph.find_modules_directly_imported_by(module):
            chain = graph.find_shortest_chain(importer=imported, imported=module)
            if chain:
                circles.add(" -> ".join((module, *chain)))
    assert not circles, "import circles:\n" + "\n".join(sorted(circles))


def test_layers_import_one_way(graph):
    upward = []
    for i, lower in enumerate(LAYERS):
        for higher in LAYERS[:i]:
            chain = graph.find_shortest_chain(importer=lower, imported=higher, as_packages=True)
            if chain:
                upward.append(" -> ".join(chain))
    assert not upward, "imports against the layers:\n" + "\n".join(upward)


def _private_reads(path: Path, root: Path = ROOT) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            base = node.value
            if isinstance(base, ast.Name) and base.id in ("self", "cls"):
                continue
            if isinstance(base, ast.Call) and isinstance(base.func, ast.Name) and base.func.id == "super":
                continue  # a subclass extending its base's step
            if ast.unparse(node) not in ALLOWED_PRIVATE:
                found.append(f"{path.relative_to(root)}:{node.lineno}: {ast.unparse(node)}")
        elif isinstance(node, ast.ImportFrom):
            found += [f"{path.relative_to(root)}:{node.lineno}: from {node.module} import {a.name}"
                      for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    return found


def test_no_module_reads_another_modules_underscore_names():
    found = [hit for layer in LAYERS for path in sorted((ROOT / layer).rglob("*.py"))
             for hit in _private_reads(path)]
    assert not found, "underscore names read from outside their class or module:\n" + "\n".join(found)


def test_the_private_name_check_sees_a_private_read(tmp_path):
    (tmp_path / "m.py").write_text("from a import _b\nx = flight._hold\ny = self._own\n")
    assert [h.split(": ", 1)[1] for h in _private_reads(tmp_path / "m.py", tmp_path)] == ["from a import _b",
                                                                                    "flight._hold"]


def _flight_writes(path: Path) -> list[str]:
    """Assignments to a field of the flight (`f.x = ...`, `f.x += ...`) in a module acting on a
    FlightView."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        targets = node.targets if isinstance(node, ast.Assign) else (
            [node.target] if isinstance(node, ast.AugAssign | ast.AnnAssign) else [])
        for t in targets:
            for sub in ast.walk(t):
                if isinstance(sub, ast.Attribute) and isinstance(sub.value, ast.Name) and sub.value.id == "f":
                    found.append(f"{path.name}:{node.lineno}: f.{sub.attr}")
    return found


def test_the_ladder_asks_the_flight_to_apply_what_it_decided_instead_of_setting_its_fields(tmp_path):
    acting = [p for p in sorted((ROOT / "gcs" / "flight").glob("*.py"))
              if "f: FlightView" in p.read_text(encoding="utf-8")]
    assert {p.name for p in acting} >= {"ladder.py", "hold.py", "prediction.py"}
    found = [hit for path in acting for hit in _flight_writes(path)]
    assert not found, "fields of the flight set outside it:\n" + "\n".join(found)
    (tmp_path / "m.py").write_text("f.holding = None\nf.tries += 1\nf.adopt(p)\ng.x = 1\n")
    assert [h.split(": ", 1)[1] for h in _flight_writes(tmp_path / "m.py")] == ["f.holding", "f.tries"]
