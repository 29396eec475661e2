"""The command line: thin shell, exit status 2 and one line on stderr for bad input."""

import subprocess
import sys

import pytest

import passivearm as pa
from passivearm.cli import main


def test_coupling_command_prints_the_law_at_the_seed_start(capsys):
    assert main(["coupling"]) == 0
    out = capsys.readouterr().out
    arm = pa.TwoLinkArm()
    q = pa.inverse_kinematics(arm, (0.4, 0.0), elbow="down")
    for name in ("x", "y"):
        tau = pa.coupling_torque(arm, q, [0.0, 0.0], [1.0], controlled=(name,))[0]
        s = pa.dynamic_singularity(arm, q, controlled=(name,))
        assert f"{tau:.6f}" in out and f"{s:.6f}" in out


@pytest.mark.parametrize("argv, fragment", [
    (["coupling", "--x", "1.0"], "outside the workspace"),
    (["coupling", "--elbow", "sideways"], "invalid choice"),
    (["coupling", "--payload", "-1"], "payload"),
    (["nonsense"], "invalid choice"),
])
def test_bad_arguments_exit_2_with_one_line(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_console_script_runs_as_a_module():
    result = subprocess.run([sys.executable, "-m", "passivearm", "coupling", "--x", "2"], capture_output=True, text=True)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1
