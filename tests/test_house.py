"""The house stays clean: the rules of issue 10, measured from the code's own imports and tokens.

* no import cycle between modules of ``ruledsl`` and ``plants`` (imports inside functions count;
  imports under ``if TYPE_CHECKING:`` do not);
* ``ruledsl`` imports nothing of ``plants``; ``plants`` take from ``ruledsl`` only the plant
  interface, the errors, the file helpers and the generic figure helpers (:data:`PLANT_MAY_IMPORT`);
  no private name (``_x``) is imported from another module;
* no module over 600 lines, no folder with more than 10 modules side by side;
* no wheel-loader word in the framework's code (names and strings; comments and docstrings may):
  the headline KPIs come from the plant's spec, the default plant from the registry.

``python tests/test_house.py`` prints the measurements.
"""

from __future__ import annotations

import ast
import io
import re
import sys
import tokenize
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOPS = ("ruledsl", "plants")
MAX_LINES = 600
MAX_MODULES = 10
WORDS = re.compile(r"wheel|bucket|payload|fuel|lumped|planar|\bloader|tyre", re.IGNORECASE)


def modules() -> dict[str, Path]:
    """Every module of the two top packages: dotted name -> file."""
    out = {}
    for top in TOPS:
        for p in sorted((ROOT / top).rglob("*.py")):
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = p
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return skip


def imports(mods: dict[str, Path]) -> list[tuple[str, str, str]]:
    """(importer, imported module, name or '') for every import of a module of ours."""
    out = []
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_checking_nodes(tree)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                out += [(name, a.name, "") for a in node.names if a.name in mods]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.split(".")[0] not in TOPS:
                    continue
                for a in node.names:
                    sub = f"{target}.{a.name}"
                    out.append((name, sub, "") if sub in mods else (name, target, a.name))
    return out


def cycles(edges: list[tuple[str, str, str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    graph = defaultdict(set)
    for a, b, _ in edges:
        if a != b:
            graph[a].add(b)
    index, low, stack, on, comps = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(comps)


def private_imports(edges) -> list[str]:
    return sorted(f"{a} <- {b}.{n}" for a, b, n in edges if n.startswith("_") and not n.startswith("__"))


def framework_imports_of_plants(edges) -> list[str]:
    return sorted({f"{a} -> {b}" for a, b, _ in edges if a.split(".")[0] == "ruledsl" and b.split(".")[0] == "plants"})


#: What the plants may take from the framework: the plant interface (the package ``ruledsl.plant``),
#: the errors, the file helpers and the generic figure helpers.
PLANT_MAY_IMPORT = ("ruledsl.plant", "ruledsl.errors", "ruledsl.files", "ruledsl.report.figures")


def plants_imports_beyond_the_interface(edges) -> list[str]:
    def allowed(b: str) -> bool:
        return any(b == m or b.startswith(m + ".") for m in PLANT_MAY_IMPORT)

    return sorted({f"{a} -> {b}" for a, b, _ in edges
                   if a.split(".")[0] == "plants" and b.split(".")[0] == "ruledsl" and not allowed(b)})


def long_modules(mods) -> list[str]:
    counts = {n: len(p.read_text(encoding="utf-8").splitlines()) for n, p in mods.items()}
    return sorted(f"{n}: {c}" for n, c in counts.items() if c > MAX_LINES)


def crowded_folders(mods) -> list[str]:
    per = defaultdict(int)
    for p in mods.values():
        if p.name != "__init__.py":
            per[p.parent.relative_to(ROOT).as_posix()] += 1
    return sorted(f"{d}: {n}" for d, n in per.items() if n > MAX_MODULES)


def domain_words(mods) -> list[str]:
    """Wheel-loader words in the framework's names and strings, docstrings aside."""
    found = []
    for name, path in mods.items():
        if name.split(".")[0] != "ruledsl":
            continue
        text = path.read_text(encoding="utf-8")
        docstrings = set()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                body = node.body
                if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                        and isinstance(body[0].value.value, str):
                    docstrings.add(body[0].value.lineno)
        for tok in tokenize.generate_tokens(io.StringIO(text).readline):
            if tok.type == tokenize.STRING and tok.start[0] in docstrings:
                continue
            if tok.type in (tokenize.NAME, tokenize.STRING) and WORDS.search(tok.string):
                found.append(f"{path.relative_to(ROOT)}:{tok.start[0]}: {WORDS.search(tok.string).group(0)}")
    return found


MODS = modules()
EDGES = imports(MODS)


def test_no_import_cycle():
    assert cycles(EDGES) == []


def test_the_framework_imports_nothing_of_the_plants():
    assert framework_imports_of_plants(EDGES) == []


def test_the_plants_take_from_ruledsl_only_the_interface_errors_files_and_figure_helpers():
    assert plants_imports_beyond_the_interface(EDGES) == []


def test_no_private_name_is_imported_from_another_module():
    assert private_imports(EDGES) == []


def test_no_module_over_600_lines_and_no_crowded_folder():
    assert long_modules(MODS) == []
    assert crowded_folders(MODS) == []


def test_no_wheel_loader_word_in_the_framework():
    assert domain_words(MODS) == []


def test_the_measures_see_what_they_should():
    """The measures themselves, on a small tree of their own: a cycle, a private import, a word."""
    edges = [("a", "b", ""), ("b", "c", ""), ("c", "a", ""), ("c", "d", "_x"), ("d", "e", "")]
    assert cycles(edges) == [["a", "b", "c"]]
    assert private_imports(edges) == ["c <- d._x"]
    into = [("plants.a", "ruledsl.plant.interface", ""), ("plants.b", "ruledsl.report.figures", ""),
            ("plants.c", "ruledsl.interop.fmu_plant", ""), ("plants.d", "ruledsl.report", "operability"),
            ("plants.e", "ruledsl.planting", "")]
    assert plants_imports_beyond_the_interface(into) == ["plants.c -> ruledsl.interop.fmu_plant",
                                                         "plants.d -> ruledsl.report", "plants.e -> ruledsl.planting"]
    assert WORDS.search("payload_kg") and WORDS.search('"Lumped"') and WORDS.search("a config loader")
    assert not WORDS.search("compiled config_loader")  # a name that ends in loader is not the machine


if __name__ == "__main__":
    for title, found in [("import cycles", cycles(EDGES)), ("ruledsl -> plants", framework_imports_of_plants(EDGES)),
                         ("plants -> ruledsl beyond the interface", plants_imports_beyond_the_interface(EDGES)),
                         ("private names imported", private_imports(EDGES)), ("modules over 600 lines", long_modules(MODS)),
                         ("folders over 10 modules", crowded_folders(MODS)), ("wheel-loader words in ruledsl", domain_words(MODS))]:
        print(f"{title}: {len(found)}")
        for f in found:
            print("   ", f)
    per = defaultdict(int)
    for p in MODS.values():
        per[p.parent.relative_to(ROOT).as_posix()] += p.name != "__init__.py"
    print("modules per folder:", dict(sorted(per.items())))
