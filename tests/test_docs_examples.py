"""Every example in the README and the guide runs: the Python blocks as written, the command
blocks through the command line's own entry point (``$UR5`` is the cached stock UR5, ``--out`` a
scratch folder, ``--runs`` capped at 4 so that a 1,000-run sweep example stays a test)."""

import contextlib
import io
import pathlib
import re
import shlex

import pytest

from passivearm.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs" / "sphinx" / "guide").glob("*.md"))
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.MULTILINE | re.DOTALL)
#: Runs of a command example in the test (the command's whole path runs; the statistics shrink).
RUNS = 4


def _blocks(kind: str) -> list:
    """(page, block text) of every fenced block of ``kind`` ("python" or "shell": unlabelled blocks
    whose lines are commands)."""
    found = []
    for page in PAGES:
        for label, body in FENCE.findall(page.read_text()):
            if kind == "python" and label == "python":
                found.append((page.name, body))
            elif kind == "shell" and label == "" and ".venv/bin/passivearm" in body:
                found.append((page.name, body))
    return found


def _commands(body: str) -> list:
    """The ``passivearm`` commands of a block as argument lists (continuations joined, comments dropped)."""
    text = re.sub(r"\\\n\s*", " ", body)
    commands = []
    for line in text.splitlines():
        line = line.split("  #")[0].strip()
        if line.startswith(".venv/bin/passivearm "):
            commands.append(shlex.split(line)[1:])
    return commands


def _scratch(argv: list, ur5: str, out: pathlib.Path) -> list:
    argv = [ur5 if word == "$UR5" else word for word in argv]
    for option, value in (("--out", str(out)), ("--runs", None)):
        if option in argv:
            k = argv.index(option) + 1
            argv[k] = value if value is not None else str(min(int(argv[k]), RUNS))
    return argv


@pytest.mark.parametrize("page, body", _blocks("python"), ids=lambda v: v if isinstance(v, str) and v.endswith(".md") else "")
def test_every_python_example_runs_as_written(page, body, monkeypatch):
    monkeypatch.chdir(ROOT)  # the examples name files as a clone's root sees them
    namespace = {"__name__": "__docs__"}
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(body, page, "exec"), namespace)
    assert len(namespace) > 2  # the example defined what it shows


@pytest.mark.slow
def test_every_command_example_runs(robots, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    ur5 = str(robots.urdf("ur5"))
    ran = []
    for page, body in _blocks("shell"):
        for argv in _commands(body):
            out = tmp_path / f"{page}-{len(ran)}"
            code = main(_scratch(argv, ur5, out))
            captured = capsys.readouterr()
            assert code == 0, (page, argv, captured.err)
            assert out.is_dir() or "--out" not in argv, (page, argv)
            ran.append((page, argv[0]))
    pages = {page for page, _ in ran}
    assert len(ran) >= 7 and {"README.md", "own_arm.md", "orientation.md", "sweeps.md"} <= pages, ran
    print(f"{len(ran)} command examples ran: {ran}")
