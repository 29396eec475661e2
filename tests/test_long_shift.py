"""The hardware loop through a long shift and the inputs people have: CSV files as spreadsheets
write them, the arm's methods on non-finite input, commands that tidy up (issue: the long shift)."""

from __future__ import annotations

import numpy as np
import pytest

import passivearm as pa
from passivearm.errors import ConfigurationError
from passivearm.sim import SimulationResult
from passivearm.sim.record import result_of


def _run(rows: int = 5):
    arm = pa.TwoLinkArm()
    q = np.column_stack([np.linspace(0, 0.1, rows), np.linspace(0, -0.1, rows)])
    return result_of(arm, 0.002, q, np.zeros((rows, 2)), np.ones((rows, 1)), np.ones((rows, 1)),
                     np.array([[True], [False]] * (rows // 2) + [[True]] * (rows % 2)), np.ones((rows, 1), dtype=bool),
                     np.zeros(rows), {}, [], None, None, (), q)


def test_a_csv_as_a_spreadsheet_writes_it_reads_back(tmp_path):
    """A UTF-8 byte-order mark and blank lines at the end (what spreadsheet programs save) read as the file."""
    run = _run()
    path = run.to_csv(tmp_path / "run.csv")
    text = path.read_text()
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbf" + text.encode() + b"\n\n")
    back = SimulationResult.from_csv(tmp_path / "bom.csv")
    assert back.joints == run.joints
    np.testing.assert_array_equal(back.q, run.q)
    np.testing.assert_array_equal(back.brakes, run.brakes)
    assert back.dt == pytest.approx(0.002)


@pytest.mark.parametrize("edit, message", [
    (lambda rows: rows.__setitem__(3, "nan" + rows[3][rows[3].index(","):]), r"data row 3 has t = nan"),
    (lambda rows: rows.__setitem__(3, rows[2].split(",")[0] + rows[3][rows[3].index(","):]), r"data row 3 has the same t"),
    (lambda rows: rows.__setitem__(3, "-1.0" + rows[3][rows[3].index(","):]), r"data row 3 has a t before"),
])
def test_times_that_do_not_increase_are_refused_naming_the_row(tmp_path, edit, message):
    rows = _run().to_csv(tmp_path / "run.csv").read_text().splitlines()
    edit(rows)
    (tmp_path / "bad.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(ConfigurationError, match=message):
        SimulationResult.from_csv(tmp_path / "bad.csv")


def test_a_column_named_twice_and_a_brake_that_is_not_0_or_1_are_refused_naming_the_column(tmp_path):
    rows = _run().to_csv(tmp_path / "run.csv").read_text().splitlines()
    header = rows[0].split(",")
    twice = [header[0], header[1], header[1]] + header[3:]
    (tmp_path / "twice.csv").write_text("\n".join([",".join(twice)] + rows[1:]) + "\n")
    with pytest.raises(ConfigurationError, match=r"\['q_phi'\] appear more than once"):
        SimulationResult.from_csv(tmp_path / "twice.csv")
    brake = header.index("brake_psi")
    for value in ("0.5", "nan", "2"):
        cells = rows[2].split(",")
        cells[brake] = value
        (tmp_path / "brake.csv").write_text("\n".join(rows[:2] + [",".join(cells)] + rows[3:]) + "\n")
        with pytest.raises(ConfigurationError, match=r"column 'brake_psi' holds .* in data row 2"):
            SimulationResult.from_csv(tmp_path / "brake.csv")


def test_a_long_csv_reads_without_a_python_object_per_value(tmp_path):
    """200 000 rows: the columns come back as the arrays written, and reading them allocates about
    the table's own size (a float list per row would take several times more)."""
    import tracemalloc

    rows, columns = 200_000, 8
    table = np.random.default_rng(3).normal(size=(rows, columns))
    table[:, 0] = np.arange(rows) * 0.002
    path = tmp_path / "long.csv"
    np.savetxt(path, table, delimiter=",", header=",".join(["t"] + [f"c{i}" for i in range(1, columns)]), comments="")
    tracemalloc.start()
    columns_read = pa.sim.read_csv(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    np.testing.assert_allclose(np.column_stack(list(columns_read.values())), table, rtol=1e-15)
    assert peak < 3 * table.nbytes, (peak, table.nbytes)
