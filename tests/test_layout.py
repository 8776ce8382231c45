"""The package's layout: imports flow one way between the stages, and no modules import each
other (docs/architecture.md)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import handgrasp

ROOT = Path(handgrasp.__file__).parent
ARCHITECTURE = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def stated_ranks(text: str) -> dict[str, int]:
    """The ranks docs/architecture.md states: its first code block, one ``rank N`` line per
    rank: ``rank N``, the folders of that rank, then what they do, columns apart by 3 or more
    spaces (the last column describes the folders)."""
    block = text.split("```")[1]
    ranks = {}
    for line in block.strip().splitlines():
        m = re.match(r"rank (\d+)\s+(.*)", line)
        assert m, f"not a rank line: {line!r}"
        cells = re.split(r"\s{3,}", m.group(2).strip())
        assert len(cells) >= 2, f"a rank line names folders and what they do: {line!r}"
        for folder in cells[:-1]:
            assert re.fullmatch(r"[a-z_]+", folder), f"not a folder name: {folder!r}"
            assert folder not in ranks, f"{folder} stated twice"
            ranks[folder] = int(m.group(1))
    return ranks


#: Rank of each subpackage, as docs/architecture.md states it: a module may import from its
#: own folder or from lower ranks only.
RANKS = stated_ranks(ARCHITECTURE.read_text())


def _modules() -> dict[str, Path]:
    mods = {}
    for f in ROOT.rglob("*.py"):
        parts = list(f.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = f
    return mods


def _imports(name: str, path: Path, mods: dict[str, Path]) -> set[str]:
    """Modules of the package that ``name`` imports (anywhere in it, functions included)."""
    is_pkg = path.name == "__init__.py"
    pkg = name.split(".") if is_pkg else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = pkg[: len(pkg) - (node.level - 1)] if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            for cand in [target, *(f"{target}.{a.name}" for a in node.names)]:
                if cand in mods and cand != name:
                    out.add(cand)
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in mods}
    return out


def _folder(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in RANKS else None


def test_every_folder_has_a_rank_and_a_paragraph():
    for d in ROOT.iterdir():
        if (d / "__init__.py").exists():
            assert d.name in RANKS, f"{d.name}/ has no place in the layout"
            doc = ast.get_docstring(ast.parse((d / "__init__.py").read_text()))
            assert doc and len(doc.split()) > 20, f"{d.name}/__init__ says what it owns"


def test_imports_flow_one_way_between_folders():
    mods = _modules()
    wrong = []
    for name, path in mods.items():
        src = _folder(name)
        for target in _imports(name, path, mods):
            dst = _folder(target)
            if src is None or dst is None or src == dst:
                continue
            if RANKS[dst] >= RANKS[src]:
                wrong.append(f"{name} -> {target}")
    assert not wrong, wrong


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Cycles found by a depth-first search (each as the path that closes it)."""
    state: dict[str, int] = {}
    cycles = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t, stack + [t])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    return cycles


def test_the_cycle_finder_finds_cycles():
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert find_cycles({"a": {"b", "c"}, "b": {"c"}, "c": set()}) == []


def test_no_import_cycles_between_modules():
    mods = _modules()
    graph = {m: _imports(m, p, mods) for m, p in mods.items()}
    assert not find_cycles(graph)


def test_nothing_imports_the_command_line():
    mods = _modules()
    for name, path in mods.items():
        if _folder(name) != "cli":
            assert not any(_folder(t) == "cli" for t in _imports(name, path, mods)), name


def folder_imports() -> dict[str, set[str]]:
    """For each folder of the package, the other folders its modules import."""
    mods = _modules()
    edges: dict[str, set[str]] = {f: set() for f in RANKS}
    for name, path in mods.items():
        src = _folder(name)
        for target in _imports(name, path, mods):
            dst = _folder(target)
            if src is not None and dst is not None and dst != src:
                edges[src].add(dst)
    return edges


def derived_ranks(edges: dict[str, set[str]]) -> dict[str, int]:
    """Each folder's lowest possible rank: 0 if it imports no other folder, else one more than
    the highest rank among those it imports (the longest import path down from it)."""
    ranks: dict[str, int] = {}

    def rank(f: str, seen: tuple[str, ...]) -> int:
        assert f not in seen, f"folders import each other: {seen + (f,)}"
        if f not in ranks:
            ranks[f] = 1 + max((rank(g, seen + (f,)) for g in edges[f]), default=-1)
        return ranks[f]

    for f in edges:
        rank(f, ())
    return ranks


def test_the_rank_parser_reads_the_block():
    text = "intro\n```\nrank 1   b   c      what b and c do | more\nrank 0   a      base\n```\n"
    assert stated_ranks(text) == {"a": 0, "b": 1, "c": 1}


def test_ranks_are_derived_from_a_chain_of_imports():
    edges = {"a": set(), "b": {"a"}, "c": {"a", "b"}, "d": {"a"}}
    assert derived_ranks(edges) == {"a": 0, "b": 1, "c": 2, "d": 1}


def test_the_documented_ranks_are_the_ones_the_imports_give():
    """docs/architecture.md states each folder at the rank its imports give it, no higher: a
    folder stated above what it imports says it depends on something it does not."""
    derived = derived_ranks(folder_imports())
    folders = {d.name for d in ROOT.iterdir() if (d / "__init__.py").exists()}
    assert set(RANKS) == folders, "docs/architecture.md's rank block names every folder"
    assert derived == RANKS, {f: (RANKS[f], derived[f]) for f in RANKS if RANKS[f] != derived[f]}


# ------------------------------------------------------------------ what every module keeps to
#: Functions longer than 60 lines and modules longer than 350, each with the reason it stays.
LONG_FUNCTIONS = {
    "hcnn/robust.py::run_robust_trials": "its 26-line docstring and the two phases in order "
    "(63 lines when split into buffers, stop rule and results, which take robust.py past 350)",
}
LONG_MODULES: dict[str, str] = {}
MAX_FUNCTION_LINES, MAX_MODULE_LINES = 60, 350


def _trees() -> dict[str, ast.Module]:
    return {str(p.relative_to(ROOT)): ast.parse(p.read_text()) for p in sorted(ROOT.rglob("*.py"))}


def _functions(tree: ast.Module) -> list[tuple[str, ast.FunctionDef | ast.AsyncFunctionDef]]:
    """Every function of a module with its qualified name (``Class.method``)."""
    out = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                out.append((prefix + child.name, child))
                visit(child, prefix + child.name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")

    visit(tree, "")
    return out


def long_code(trees: dict[str, ast.Module], texts: dict[str, str]) -> list[str]:
    """Functions over :data:`MAX_FUNCTION_LINES` lines (docstring included) and modules over
    :data:`MAX_MODULE_LINES`."""
    out = [f"{m} ({len(t.splitlines())} lines)" for m, t in texts.items()
           if len(t.splitlines()) > MAX_MODULE_LINES]
    for module, tree in trees.items():
        for name, fn in _functions(tree):
            n = fn.end_lineno - fn.lineno + 1  # type: ignore[operator]
            if n > MAX_FUNCTION_LINES:
                out.append(f"{module}::{name} ({n} lines)")
    return out


def test_functions_and_modules_are_short_but_for_the_listed_exceptions():
    texts = {str(p.relative_to(ROOT)): p.read_text() for p in sorted(ROOT.rglob("*.py"))}
    found = long_code({m: ast.parse(t) for m, t in texts.items()}, texts)
    allowed = set(LONG_FUNCTIONS) | set(LONG_MODULES)
    names = {f.split(" (")[0] for f in found}
    assert names <= allowed, sorted(f for f in found if f.split(" (")[0] not in allowed)
    assert allowed <= names, f"no longer long, take off the list: {sorted(allowed - names)}"


def test_the_length_check_counts_lines():
    body = "".join(f"        x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))
    text = f"class A:\n    def f(self):\n{body}"
    assert long_code({"m.py": ast.parse(text)}, {"m.py": text}) == ["m.py::A.f (61 lines)"]
    text = "x = 1\n" * (MAX_MODULE_LINES + 1)
    assert long_code({"m.py": ast.parse(text)}, {"m.py": text}) == ["m.py (351 lines)"]


def _defined_private(tree: ast.Module) -> set[str]:
    """Private names (``_x``, not dunders) a module defines: functions, classes, assigned
    names and attributes."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            out.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            out.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            out.add(node.attr)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out.add(node.target.id)
    return {n for n in out if n.startswith("_") and not n.startswith("__")}


def seam_violations(trees: dict[str, ast.Module]) -> list[str]:
    """``hasattr`` calls, private names imported from another module of the package, and
    private attributes used on anything but ``self``/``cls`` that this module does not define
    but another one does (``obj._rows`` of another module's class)."""
    private = {m: _defined_private(t) for m, t in trees.items()}
    others = {m: set().union(*(p for n, p in private.items() if n != m)) for m in trees}
    out = []
    for module, tree in trees.items():
        for node in ast.walk(tree):
            where = f"{module}:{getattr(node, 'lineno', 0)}"
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                    and node.func.id == "hasattr":
                out.append(f"{where} hasattr")
            elif isinstance(node, ast.ImportFrom) and (node.level or (node.module or "")
                                                        .startswith("handgrasp")):
                out += [f"{where} imports {a.name}" for a in node.names
                        if a.name.startswith("_") and not a.name.startswith("__")]
            elif isinstance(node, ast.Attribute) and node.attr in others[module] \
                    and node.attr not in private[module] and not _on_self(node):
                out.append(f"{where} uses {ast.unparse(node)}")
    return out


def _on_self(node: ast.Attribute) -> bool:
    return isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")


def test_no_hasattr_dispatch_and_no_private_names_across_modules():
    assert not seam_violations(_trees())


def test_the_seam_check_finds_what_it_forbids():
    a = ast.parse("class S:\n    def _rows(self):\n        return self._rows\n")
    b = ast.parse("from .a import _helper\n\ndef f(s):\n    hasattr(s, 'x')\n"
                  "    return s._rows(1) + s._mine\n\n_mine = 1\n")
    found = seam_violations({"a.py": a, "b.py": b})
    assert found == ["b.py:1 imports _helper", "b.py:4 hasattr", "b.py:5 uses s._rows"], found


def _mentions_any(annotation: ast.expr | None) -> bool:
    if annotation is None:
        return False
    if isinstance(annotation, ast.Constant) and isinstance(annotation.value, str):
        annotation = ast.parse(annotation.value, mode="eval").body
    return any(isinstance(n, ast.Name) and n.id == "Any"
               or isinstance(n, ast.Attribute) and n.attr == "Any" for n in ast.walk(annotation))


def any_in_signatures(trees: dict[str, ast.Module]) -> list[str]:
    """``Any`` in a function's parameters or return, or in a class or module annotation."""
    out = []
    for module, tree in trees.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                a = node.args
                params = [*a.posonlyargs, *a.args, *a.kwonlyargs, a.vararg, a.kwarg]
                if any(_mentions_any(p.annotation) for p in params if p is not None) \
                        or _mentions_any(node.returns):
                    out.append(f"{module}:{node.lineno} {node.name}")
            elif isinstance(node, ast.AnnAssign) and _mentions_any(node.annotation):
                out.append(f"{module}:{node.lineno} {ast.unparse(node.target)}")
    return out


def test_no_any_in_signatures():
    assert not any_in_signatures(_trees())


def test_the_any_check_finds_any():
    tree = ast.parse("def f(x: Any, *a: int) -> int: ...\ndef g() -> dict[str, typing.Any]: ...\n"
                     "class C:\n    y: 'list[Any]'\n    z: int\ndef h(x: object) -> None: ...\n")
    assert any_in_signatures({"m.py": tree}) == ["m.py:1 f", "m.py:2 g", "m.py:4 y"]
