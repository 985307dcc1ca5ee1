"""chimera.compare returns the comparison runner's timeline as numpy arrays with exactly
timeline.csv's columns and values, and its summary as summary.json's dict."""
import csv
import json

import numpy as np

import chimera


def test_compare_arrays_have_the_csv_columns_and_values(tmp_path):
    c = chimera.compare("drop", 0.8)  # past the impact: the hybrid run switches
    assert c.steps == 48 and set(c.timeline) == {"rigid", "particles", "hybrid"}
    files = c.write_report(str(tmp_path))
    assert str(tmp_path / "timeline.csv") in files
    with open(tmp_path / "timeline.csv", newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    assert header == c.columns and header[0] == "run"
    for mode, arrays in c.timeline.items():
        assert list(arrays) == header[1:]  # every CSV column, in order
        mine = [r for r in rows if r[0] == mode]
        assert len(mine) == c.steps
        for k, column in enumerate(header[1:], start=1):
            a = arrays[column]
            assert a.dtype == np.float64 and a.shape == (c.steps,)
            csv_values = np.array([float(r[k]) for r in mine])
            # The CSV prints 6 decimals (times, ms) or 9 significant digits: rounding only.
            np.testing.assert_allclose(a, csv_values, rtol=5e-9, atol=5e-7, err_msg=column)
    with open(tmp_path / "summary.json") as f:
        assert c.summary == json.load(f)
    assert c.summary["runs"]["hybrid"]["switches"]["total"] >= 1
    # The ledger columns are the step report's energy ledger: each step's change of the total
    # is what happened between steps plus the stages' entries (1e-7 J: double sums of ~40 J).
    h = c.timeline["hybrid"]
    stages = (h["ledger_commands"] + h["ledger_rigid_step"] + h["ledger_particle_step"]
              + h["ledger_write_back"])
    np.testing.assert_allclose(np.diff(h["ledger_total"]), (h["ledger_external"] + stages)[1:],
                               rtol=0, atol=1e-7)
    assert "rigid" in c.table
