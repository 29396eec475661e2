"""`passivearm reproduce`: metrics.json schema, figures, and the HTML report in a real browser."""

import json
import shutil
import subprocess

import pytest
from tolerances import ROUND_OFF

from passivearm.analysis import eq14_multiplications, literal_eq14_multiplications, singularity_map
from passivearm.cli import main
from passivearm.models import TwoLinkArm

#: Every test here runs reproduce --quick (a minute) or waits on its output.
pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--quick", "--quiet", "--out", str(out)]) == 0
    return out


def test_metrics_json_has_the_contracted_keys(quick_run):
    metrics = json.loads((quick_run / "metrics.json").read_text())
    paper = {"step_y": 0.14e-3, "step_x": 0.08e-3, "step_y_payload": 0.24e-3, "step_x_payload": 0.18e-3}
    for key, value in paper.items():
        assert metrics[key]["paper"]["final_error"] == pytest.approx(value)  # seed sections 5.2 and 5.4
        for variant in ("ideal", "realistic"):
            assert set(metrics[key][variant]) >= {"final_error", "settling_time", "overshoot", "max_abs_torque"}
            assert metrics[key][variant]["final_error"] >= 0
    for key in ("tracking_y", "tracking_x"):
        for variant in ("ideal", "realistic"):
            assert metrics[key][variant]["rms_error"] <= metrics[key][variant]["max_error"]
    for variant in ("ideal", "realistic"):
        assert set(metrics["ptp"][variant]) >= {"passive_error", "repeatability_std", "runs"}
    assert metrics["ptp"]["paper"] == {"passive_error": 1.3e-3, "repeatability_std": 1.7e-4}
    assert metrics["ptp"]["realistic"]["runs"] == 4
    # The beyond-the-seed scenarios are in the report too.
    assert metrics["switching"]["y_alone_stopped"] and metrics["switching"]["switching_final_error"] < 1e-5
    for controlled in ("y", "x"):
        assert metrics["adaptive"][controlled]["controlled_transient_ratio"] < 1.0
        assert metrics["adaptive"][controlled]["compensating_deviation_ratio"] < 1.0
    assert metrics["robustness"]["max_final_error"] < 1e-5
    # The ideal model converges far below the hardware figures.
    assert metrics["step_y"]["ideal"]["final_error"] < 1e-6
    # The calibrated hardware scenario (issue 14): per step the true median, the encoder-measured
    # median and its 10-90 % range over the runs; the point-to-point study.
    for key in paper:
        hardware = metrics[key]["hardware"]
        assert set(hardware) >= {"final_error", "measured_error", "p10", "p90", "runs"}
        assert hardware["runs"] == 3
        assert 0 <= hardware["p10"] <= hardware["measured_error"] <= hardware["p90"]
        observer = metrics[key]["observer_spread"]
        assert observer["runs"] == 3 and observer["measured_error"]["median"] >= 0
    assert set(metrics["ptp"]["hardware"]) >= {"passive_error", "repeatability_std", "runs", "measured_passive_error"}
    assert set(metrics["ptp"]["realistic"]) >= {"measured_passive_error", "measured_repeatability_std"}
    assert metrics["ptp"]["hardware"]["runs"] == 3
    # Stick-slip on psi and its coarser encoder leave the passive joint further from its goal.
    assert metrics["ptp"]["hardware"]["passive_error"] > metrics["ptp"]["realistic"]["passive_error"]
    assert "passive encoder" in metrics["hardware_assumptions"]


def test_every_figure_is_written(quick_run):
    names = ["step_y", "step_x", "step_y_payload", "step_x_payload", "tracking_y", "tracking_x", "fig7_ramp",
             "fig2_ptp_stick", "ptp_joints", "ptp_repeatability", "fig8_singularity", "operation_count",
             "switching", "adaptive_y", "adaptive_x", "robustness", "hardware"]
    for name in names:
        assert (quick_run / f"{name}.png").stat().st_size > 10_000, name
    assert not [p for p in quick_run.iterdir() if p.name.startswith(".") and p.name != ".passivearm-files"]  # no half-written files


def test_seed_observation_on_singular_points_holds_in_numbers():
    # Seed section 5.3: where one coordinate is not controllable, the other is.
    checks = singularity_map(TwoLinkArm(), resolution=301).complementarity(threshold=0.02)
    assert checks["min_other_where_y_singular"] > 0.05
    assert checks["min_other_where_x_singular"] > 0.05
    assert 0.0 < checks["y_near_singular_fraction"] < 0.2


def test_operation_count_formula():
    # Seed section 5.2: eq. (14) takes n^3 - 2n^2 r + n r^2 + 7n^2 - 3nr + 2r^2 multiplications;
    # for the 2-DOF arm (n = 2, r = 1): 8 - 8 + 2 + 28 - 6 + 2 = 26.
    assert eq14_multiplications(2, 1) == 26
    assert eq14_multiplications(6, 3) == 216 - 216 + 54 + 252 - 54 + 18


class Counted:
    """A number that counts the multiplications it takes part in."""

    count = 0

    def __init__(self, value):
        self.value = value

    def _v(self, other):
        return other.value if isinstance(other, Counted) else other

    def __mul__(self, other):
        Counted.count += 1
        return Counted(self.value * self._v(other))

    __rmul__ = __mul__

    def __add__(self, other):
        return Counted(self.value + self._v(other))

    __radd__ = __add__

    def __sub__(self, other):
        return Counted(self.value - self._v(other))

    def __rsub__(self, other):
        return Counted(self._v(other) - self.value)


@pytest.mark.parametrize("n, r", [(2, 1), (3, 2), (4, 2), (6, 3)])
def test_literal_eq14_count_is_what_evaluating_it_multiplies(n, r):
    # Evaluate eq. (14) on counting numbers (M, b, H, Jdot qd and (M2 H1)^-1 given) and compare.
    import numpy as np

    rng = np.random.default_rng(n * 10 + r)
    wrap = np.vectorize(Counted, otypes=[object])
    k = n - r
    M, H = wrap(rng.normal(size=(n, n))), wrap(rng.normal(size=(n, n)))
    b, Jdqd, ydd = wrap(rng.normal(size=n)), wrap(rng.normal(size=n)), wrap(rng.normal(size=r))
    inverse = wrap(rng.normal(size=(k, k)))
    Counted.count = 0
    M1, M2, H1, H2 = M[:r], M[r:], H[:, :k], H[:, k:]
    G = (M1 @ H1) @ inverse
    M2 @ H1  # formed by eq. (14) before it is inverted
    (M1 - G @ M2) @ (H2 @ ydd - H @ Jdqd) + b[:r] - G @ b[r:]
    assert Counted.count == literal_eq14_multiplications(n, r)


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine: .ci/run installs Debian's chromium")
def test_report_renders_in_headless_chromium(quick_run, tmp_path):
    report = quick_run / "report.html"
    command = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync",
               f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", "--dump-dom",
               report.as_uri()]
    dom = subprocess.run(command, capture_output=True, text=True, timeout=120).stdout
    assert "<table id=\"results\">" in dom or "<table id='results'>" in dom or 'id="results"' in dom
    # The report's own script counts the images that loaded (complete, naturalWidth > 0).
    marker = dom.split('data-images="')[1].split('"')[0]
    loaded, total = (int(v) for v in marker.split("/"))
    assert total == len(list(quick_run.glob("*.png"))) == 17 and loaded == total
    assert "0.14 mm" in dom and "1.3 mrad" in dom and "calibrated hardware scenario" in dom


def test_joint_singularity_map_of_a_urdf_arm(planar3, tmp_path, capsys):
    import numpy as np

    import passivearm as pa
    from passivearm.analysis import joint_singularity_map

    jmap = joint_singularity_map(planar3, ("x", "z"), ("shoulder", "elbow"), base=[0.0, 0.0, 0.0], resolution=21)
    assert jmap.measure.shape == (21, 21)
    q = np.array([jmap.values[0][4], jmap.values[1][7], 0.0])
    assert jmap.measure[7, 4] == pytest.approx(pa.dynamic_singularity(planar3, q, ("x", "z")), abs=ROUND_OFF)
    # Elbow and wrist straight: the x and z rows of J are dependent, the law cannot serve, the measure is 0.
    straight = np.argmin(np.abs(jmap.values[1]))
    assert np.max(np.abs(jmap.measure[straight])) < 1e-9
    argv = ["singularity-map", "--urdf", str(planar3.source), "--passive", "elbow", "--tip", "tool", "--controlled",
            "x", "z", "--joints", "shoulder", "elbow", "--resolution", "21", "--out", str(tmp_path)]
    assert main(argv) == 0
    assert "of the grid below 0.02" in capsys.readouterr().out
    assert (tmp_path / "singularity_map.png").stat().st_size > 10_000
