"""CSV export: a header row of the joints, a row a sample (or a frame at --fps), degrees."""
import csv

import numpy as np
import pytest

from puppet.cli import main
from shared import DEMO
from takes.format import Take
from takes.reader import read_take
from takes.writer import write_take


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], float)


def test_a_row_a_sample_and_a_column_a_joint(tmp_path, capsys):
    out = tmp_path / "demo.csv"
    assert main(["export-csv", str(DEMO), str(out)]) == 0
    header, table = read_csv(out)
    demo = read_take(DEMO)
    assert header == ["t", *demo.joints]
    np.testing.assert_allclose(table[:, 0], demo.t, atol=1e-6)
    np.testing.assert_allclose(table[:, 1:], demo.q, atol=1e-4)
    assert "400 rows" in capsys.readouterr().out


def test_resampled_rows_are_interpolated(tmp_path):
    take = Take.from_arrays(["a", "b"], [0.0, 1.0], [[0.0, 10.0], [90.0, -10.0]])
    out = tmp_path / "r.csv"
    assert main(["export-csv", str(write_take(take, tmp_path / "r.take.jsonl")), str(out),
                 "--fps", "4"]) == 0
    _, table = read_csv(out)
    np.testing.assert_allclose(table, [[0, 0, 10], [0.25, 22.5, 5], [0.5, 45, 0],
                                       [0.75, 67.5, -5], [1.0, 90, -10]])


def test_a_cut_short_take_exports_with_a_warning(tmp_path, capsys):
    lines = DEMO.read_text().splitlines()
    torn = tmp_path / "torn.take.jsonl"
    torn.write_text("\n".join(lines[:51]) + "\n" + lines[51][:30])
    out = tmp_path / "torn.csv"
    assert main(["export-csv", str(torn), str(out)]) == 0
    err = capsys.readouterr().err
    assert "torn last line" in err and "no end line" in err
    samples = sum('"q"' in line for line in lines[1:51])   # the demo's swap lines are not samples
    assert samples >= 45 and len(read_csv(out)[1]) == samples


@pytest.mark.parametrize("args,message", [
    (["export-csv", "nope.take.jsonl", "x.csv"], "no such file"),
    (["export-csv", str(DEMO), "/nonexistent/dir/x.csv"], "no such folder"),
])
def test_bad_paths_are_one_line_and_status_2(args, message, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
