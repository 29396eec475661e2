"""What starting costs: the modules ``import passivearm`` and ``passivearm --help`` load (a budget of
modules, not of time: the machine's speed is not the code's), and every lazily declared name found."""

import json
import subprocess
import sys

import pytest

#: What neither ``import passivearm`` nor ``passivearm --help`` / ``--version`` may load.
HEAVY = ("numpy", "scipy", "numba", "pinocchio", "mujoco", "casadi", "dask", "distributed", "matplotlib", "pandas",
         "pyarrow", "tqdm", "passivearm._law", "passivearm.sim.compiled", "passivearm.sim.compiled_tree",
         "passivearm.models", "passivearm.sim.loop")

LOADED = ("import json, sys; print(json.dumps(sorted(name for name, module in sys.modules.items()"
          " if type(module).__name__ != '_LazyModule')))")  # a module lazy_loader.load holds is not loaded yet


def loaded(code: str) -> set:
    """The modules a fresh interpreter holds after ``code``."""
    out = subprocess.run([sys.executable, "-c", f"{code}\n{LOADED}"], capture_output=True, text=True, check=True)
    return set(json.loads(out.stdout.splitlines()[-1]))


def heavy(modules: set) -> list:
    return sorted(m for m in modules if any(m == h or m.startswith(h + ".") for h in HEAVY))


def test_import_passivearm_loads_names_not_the_physics():
    modules = loaded("import passivearm")
    assert "passivearm" in modules and "lazy_loader" in modules
    assert heavy(modules) == []


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["sweep", "--help"], ["ptp", "--help"]])
def test_the_command_lines_help_loads_no_physics(argv):
    code = ("import contextlib, io\nfrom passivearm.cli import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            f"    try:\n        main({argv!r})\n    except SystemExit as exit:\n        assert exit.code == 0\n"
            "assert 'passivearm' in out.getvalue() or 'usage' in out.getvalue()")
    assert heavy(loaded(code)) == []


def test_a_name_loads_its_own_module_and_what_it_needs_only():
    """The seed's arm does not bring the numba kernels, MuJoCo, CasADi, Dask or matplotlib."""
    modules = loaded("import passivearm as pa\narm = pa.TwoLinkArm()\narm.mass_matrix([0.1, 0.2])")
    assert "passivearm.models.two_link" in modules
    assert not {"numba", "mujoco", "casadi", "dask", "matplotlib", "passivearm._law"} & modules


@pytest.mark.parametrize("package", ["passivearm", "passivearm.sim", "passivearm.control", "passivearm.plan",
                                     "passivearm.models", "passivearm.experiments", "passivearm.analysis",
                                     "passivearm.viz"])
def test_every_name_a_package_declares_is_found(package):
    """Each lazily declared name resolves to an object of its module (a typo in a declaration
    would only fail on first use otherwise)."""
    import importlib

    module = importlib.import_module(package)
    found = {name: getattr(module, name) for name in module.__all__}
    assert found and all(value is not None for value in found.values())
    assert set(module.__all__) <= set(dir(module))
