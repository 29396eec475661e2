"""The rooms import downward only (DESIGN.md section 2), checked on the source: every module-level
import of the package is compared against the rank of its room."""

import ast
import pathlib

SRC = pathlib.Path(__file__).resolve().parents[1] / "src" / "passivearm"

#: Rank of each room: a module may import rooms of a lower or equal rank only.
RANKS = {
    "errors": 0, "_checks": 0, "_atomic": 0, "_numba_cache": 0, "_defaults": 0, "_signals": 0, "_pool": 0, "_forms": 0, "_version": 0, "progress": 0,
    "_law": 2,
    "models": 1, "coordinates": 2, "coupling": 3, "references": 3, "supervisor": 4,
    "sim": 5, "control": 6, "safety": 6, "plan": 7,
    "analysis": 8, "viz": 8, "report": 8,
    "experiments": 9, "bench": 10, "cli": 11, "_warm": 11, "__main__": 12, "__init__": 12,
}


def room(module: str) -> str:
    return module.split(".")[0]


def imports(path: pathlib.Path, package: str):
    """(line, imported room) of every module-level ``from .x import`` / ``import passivearm.x``."""
    tree = ast.parse(path.read_text())
    for node in tree.body:  # module level only: function-level imports are named in FUNCTION_LEVEL
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package.split(".")[: len(package.split(".")) - node.level + 1]
            target = ".".join(base[1:] + ([node.module] if node.module else []))
            if target:
                yield node.lineno, room(target)
            else:
                for alias in node.names:
                    yield node.lineno, room(alias.name)


#: Function-level imports of the package that remain, each for a stated reason.
FUNCTION_LEVEL = {}


def test_no_room_imports_a_room_above_it():
    checked, upward = 0, []
    for path in sorted(SRC.rglob("*.py")):
        relative = path.relative_to(SRC).with_suffix("")
        parts = list(relative.parts)
        package = ".".join(["passivearm"] + parts[:-1]) if parts[-1] != "__init__" else ".".join(["passivearm"] + parts[:-1])
        source = room(".".join(parts))
        if parts[-1] == "__init__" and len(parts) > 1:
            source = parts[0]
        for line, target in imports(path, package + ("" if parts[-1] == "__init__" else "")):
            if target not in RANKS or source not in RANKS:
                continue
            checked += 1
            if RANKS[target] > RANKS[source]:
                upward.append(f"{relative}:{line} imports {target}")
    assert not upward, "upward imports:\n" + "\n".join(upward)
    assert checked >= 100


def test_function_level_imports_of_the_package_are_only_the_named_ones():
    found = set()
    for path in sorted(SRC.rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        source = parts[0] if len(parts) > 1 else parts[0]
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for inner in ast.walk(node):
                    if isinstance(inner, ast.ImportFrom) and inner.level and inner.module:
                        depth = len(parts) - 1
                        target = inner.module.split(".")[0] if inner.level > depth else parts[0]
                        if target in RANKS and source in RANKS and RANKS[target] > RANKS[source]:
                            found.add((source, target))
    assert found <= set(FUNCTION_LEVEL), f"upward function-level imports: {sorted(found - set(FUNCTION_LEVEL))}"


def test_no_module_outside_models_branches_on_the_arm_type_or_reads_its_private_fields():
    """Issue 13: the closed-form arm's fast paths are behind ``Arm.kernels``; nothing outside
    ``models/`` asks ``isinstance(..., TwoLinkArm)``, reads an arm's ``_field`` or writes its ``__dict__``."""
    checked = 0
    for path in sorted(SRC.rglob("*.py")):
        if path.relative_to(SRC).parts[0] == "models":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) in ("isinstance", "hasattr") and len(node.args) == 2:
                assert "TwoLinkArm" not in ast.unparse(node.args[1]), f"{path.name}:{node.lineno}: {ast.unparse(node)}"
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and "arm" in node.value.id.lower():
                private = node.attr.startswith("_") and not node.attr.startswith("__")
                assert not private and node.attr != "__dict__", f"{path.name}:{node.lineno}: {ast.unparse(node)}"
        checked += 1
    assert checked >= 40


def _module_graph() -> dict:
    """Every module of the package and the package modules it imports anywhere: at module level,
    inside functions and under ``TYPE_CHECKING`` (a cycle through any of them is a cycle)."""
    names = {}
    for path in SRC.rglob("*.py"):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        names[".".join(["passivearm"] + (parts[:-1] if is_package else parts))] = (path, is_package)
    graph = {}
    for name, (path, is_package) in names.items():
        package = name if is_package else name.rpartition(".")[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.ImportFrom) and node.level):
                continue
            base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
            target = f"{base}.{node.module}" if node.module else base
            for alias in node.names:  # `from . import x` names a module; `from .m import f` names m
                edges.add(f"{target}.{alias.name}" if f"{target}.{alias.name}" in names else target)
        graph[name] = {edge for edge in edges if edge in names and edge != name}
    return graph


def test_no_module_of_the_package_imports_itself_through_others():
    """No cycle of imports between the package's modules, with function-level and type-checking
    imports counted (a cycle is what makes a module's import order matter)."""
    graph = _module_graph()
    cycles, state = [], {}

    def visit(module, path):
        state[module] = "open"
        for target in sorted(graph[module]):
            if state.get(target) == "open":
                cycles.append(" -> ".join(path[path.index(target):] + [target]))
            elif target not in state:
                visit(target, path + [target])
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert len(graph) > 80 and sum(map(len, graph.values())) > 250
    assert not cycles, "import cycles:\n" + "\n".join(cycles)
