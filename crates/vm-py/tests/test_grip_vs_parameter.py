"""scripts/grip_vs_parameter.py (issue 16's grip-force plot): per point the mean held grip over
the trials that reached the hold, the mean closed grip over all, one series per other value."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def _script():
    spec = importlib.util.spec_from_file_location("grip_vs_parameter", ROOT / "scripts" / "grip_vs_parameter.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_means_per_point_and_series(tmp_path, capsys):
    folder = tmp_path / "study_a"
    folder.mkdir()
    cols = ["point", "object", "parameters.base_stiffness", "actuation.mechanism_scale", "score", "grip_closed_total_N", "grip_held_total_N", "error"]
    rows = [
        (0, "can", 0.05, 1000.0, 5, 10.0, 8.0, ""),
        (0, "glass", 0.05, 1000.0, 0, 4.0, "", ""),  # dropped before the hold: no held grip
        (1, "can", 0.2, 1000.0, 5, 30.0, 20.0, ""),
        (1, "glass", 0.2, 1000.0, 5, 50.0, 40.0, ""),
        (2, "can", 0.05, 1e6, 5, 90.0, 70.0, ""),
        (2, "glass", 0.05, 1e6, 5, 0.0, 0.0, "boom"),  # a failed trial is left out
    ]
    with open(folder / "trials.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        w.writerows(rows)
    out = tmp_path / "plot.png"
    assert _script().main([str(folder), "--x", "parameters.base_stiffness", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "| study_a, mechanism_scale = 1000.0 | 0.05 | 8.0 | 1/2 | 7.0 | 2.50 |" in text
    assert "| study_a, mechanism_scale = 1000.0 | 0.2 | 30.0 | 2/2 | 40.0 | 5.00 |" in text
    assert "| study_a, mechanism_scale = 1000000.0 | 0.05 | 70.0 | 1/1 | 90.0 | 5.00 |" in text
    assert out.stat().st_size > 1000
