"""The shape the maintainers keep (issues 20 and 22), checked on the source: the command line is a
thin shell (620 lines in all -- 600, and the imports each handler makes of what it runs, issue
33 -- no function over 60), ``simulate`` and ``run_loop`` drive the one
sample cycle in under 80 lines each, and one place in the package builds a process pool."""

import ast
import pathlib

SRC = pathlib.Path(__file__).resolve().parents[1] / "src" / "passivearm"


def _functions(path: pathlib.Path) -> dict:
    """``{name: lines}`` of every function defined in ``path`` (nested ones too)."""
    tree = ast.parse(path.read_text())
    return {node.name: node.end_lineno - node.lineno + 1 for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))}


def test_the_command_line_is_short_and_made_of_small_functions():
    files = sorted((SRC / "cli").glob("*.py"))
    lines = {path.name: len(path.read_text().splitlines()) for path in files}
    assert len(files) >= 3 and sum(lines.values()) <= 620, lines
    long = {f"{path.name}:{name}": n for path in files for name, n in _functions(path).items() if n > 60}
    assert not long, long


def test_simulate_and_run_loop_are_drivers_of_the_one_cycle():
    assert _functions(SRC / "sim" / "loop.py")["simulate"] < 80
    assert _functions(SRC / "safety.py")["run_loop"] < 80


def test_one_process_pool_construction_in_the_package():
    built = [f"{path.relative_to(SRC)}:{node.lineno}" for path in SRC.rglob("*.py")
             for node in ast.walk(ast.parse(path.read_text()))
             if isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None))
             == "ProcessPoolExecutor"]
    assert len(built) == 1, built
