"""The library's packages and modules import one another without cycles (vision -> sim -> vision,
bus -> record -> bus were cycles through benchmarks and tools), and nothing in the library imports the
benchmarks (tplfd.bench) or the tools (tplfd.tools): only the commands and the tests do."""

import ast
import collections
import pathlib
import re

import tplfd

ROOT = pathlib.Path(tplfd.__file__).parent
OUTSIDE = {"bench", "tools", "commands", "cli"}   # the top: may import anything, imported by nothing below


def package_imports() -> dict[str, set[tuple[str, str]]]:
    """{package or top-level module: {(imported package, importing file)}}, lazy imports included."""
    edges: dict[str, set[tuple[str, str]]] = collections.defaultdict(set)
    for path in ROOT.rglob("*.py"):
        parts = path.relative_to(ROOT).parts
        source = parts[0] if len(parts) > 1 else parts[0][:-3]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module == "tplfd":     # from tplfd import limits
                names = [f"tplfd.{alias.name}" for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            for name in names:
                segments = name.split(".")
                if segments[0] == "tplfd" and len(segments) > 1 and segments[1] != source:
                    edges[source].add((segments[1], str(path.relative_to(ROOT))))
    return edges


def architecture_layers() -> list[set[str]]:
    """The packages of each row of docs/architecture.md's layer table, top row first."""
    text = (ROOT.parents[1] / "docs" / "architecture.md").read_text(encoding="utf-8")
    section = text.split("## The layers", 1)[1].split("\n## ", 1)[0]
    rows = [line.split("|")[2] for line in section.splitlines() if line.startswith("| ") and "`" in line]
    return [set(re.findall(r"`tplfd\.(\w+)", row)) for row in rows]


def test_every_import_goes_down_the_layers_of_the_architecture_page():
    layers = architecture_layers()
    row = {name: index for index, names in enumerate(layers) for name in names}
    edges = package_imports()
    names = set(edges) | {target for targets in edges.values() for target, _ in targets}
    assert sorted(name for name in names if name not in row and name != "__version__") == [], \
        "add these to docs/architecture.md's layer table"
    upward = sorted(f"{where} (tplfd.{source}) imports tplfd.{target}, a layer above it"
                    for source, targets in edges.items() for target, where in targets
                    if target in row and row[target] < row[source])
    assert upward == []


def test_nothing_in_the_library_imports_the_benchmarks_or_the_tools():
    offenders = sorted(f"{where} imports tplfd.{target}" for source, targets in package_imports().items()
                       if source not in OUTSIDE for target, where in targets if target in OUTSIDE)
    assert offenders == []


def test_no_package_imports_itself_through_others():
    edges = {source: {target for target, _ in targets} for source, targets in package_imports().items()}

    def reachable(start: str) -> set[str]:
        seen, todo = set(), [start]
        while todo:
            for target in edges.get(todo.pop(), ()):
                if target not in seen:
                    seen.add(target)
                    todo.append(target)
        return seen

    assert sorted(name for name in edges if name in reachable(name)) == []


def test_every_bench_area_names_a_benchmark_with_a_main():
    import importlib

    from tplfd.commands.bench import AREAS

    modules = {area: importlib.import_module(name) for area, name in AREAS.items()}
    assert all(name.startswith("tplfd.bench.") for name in AREAS.values())
    assert sorted(area for area, module in modules.items() if not callable(getattr(module, "main", None))) == []
