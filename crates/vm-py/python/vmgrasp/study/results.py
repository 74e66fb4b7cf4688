"""The results file (CSV, one row per trial, appended as trials finish) and the objective.

CSV rather than Parquet (issue 17 allows either): each row is appended and flushed as its
trial finishes, so a killed study loses at most the line being written (skipped on reading,
redone on resume); a Parquet file cannot be appended to and is unreadable until its footer is
written at close. ``pandas.read_csv`` reads it as it is.

Columns: ``study, point, object, trial, seed``, the varied profile keys (their values), then
:data:`.trial.RESULT_COLUMNS`. Floats are written with ``repr`` so that a value read back is
the one that ran. A row's identity is (point, object, trial): a rerun skips those present.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple

from .trial import RESULT_COLUMNS

ID_COLUMNS = ("study", "point", "object", "trial", "seed")
#: The file ``validate`` writes beside ``trials.csv`` (the same columns; :mod:`.validate`).
VALIDATION_CSV = "validation.csv"
#: Result columns of earlier versions, read (not written) so that their reports still work:
#: ``grip_force_n`` was always empty (replaced by the two ``grip_*_total_N`` columns).
LEGACY_COLUMNS = ("grip_force_n",)
#: The grip column of the objective's grip term: the fingers' total normal force on the
#: object, mean over the hold phase (N): the force that holds it lifted, support off.
OBJECTIVE_GRIP_COLUMN = "grip_held_total_N"
_INT_COLUMNS = ("point", "trial", "seed", "contacts_closed")
_FLOAT_COLUMNS = ("score", "drop_time_s", "max_slip_mm", "max_slip_deg", "grip_closed_total_N", "grip_held_total_N",
                  "grip_force_n", "max_penetration_mm", "size_factor", "mass_kg", "friction", "sim_time_s",
                  "wall_time_s", "cpu_time_s")


class ResultsError(ValueError):
    """A results file that does not belong to the study (names the file and the column)."""


def is_result_column(name: str) -> bool:
    """A column of the file's own (identity, result, legacy result), not a varied key."""
    return name in ID_COLUMNS or name in RESULT_COLUMNS or name in LEGACY_COLUMNS


def columns(keys: Sequence[str]) -> List[str]:
    return list(ID_COLUMNS) + list(keys) + list(RESULT_COLUMNS)


def _cell(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return "" if v is None else str(v)


def _parse_param(text: str) -> Any:
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    if text in ("true", "false"):
        return text == "true"
    return text


def read_rows(path: Path) -> Tuple[List[str], List[Dict[str, Any]]]:
    """(header, rows) with numbers converted; an empty cell (but a varied value's) → None.
    No file: ([], [])."""
    path = Path(path)
    if not path.is_file():
        return [], []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        header = list(reader.fieldnames or [])
        rows = []
        params = [c for c in header if not is_result_column(c)]
        for raw in reader:
            if None in raw or any(v is None for v in raw.values()):
                continue  # a line cut short by an interruption
            row: Dict[str, Any] = {}
            for k, v in raw.items():
                if k in _INT_COLUMNS:
                    row[k] = int(v) if v != "" else None
                elif k in _FLOAT_COLUMNS:
                    row[k] = float(v) if v != "" else None
                elif k in params:
                    row[k] = _parse_param(v)
                else:
                    row[k] = v if v != "" else None
            rows.append(row)
    return header, rows


class ResultsWriter:
    """Appends rows to the CSV (header written once), flushed after each row."""

    def __init__(self, path: Path, keys: Sequence[str]):
        self.path = Path(path)
        self.columns = columns(keys)
        header, _ = read_rows(self.path)
        if header and header != self.columns:
            raise ResultsError(f"{self.path}: its columns {header} are not this study's {self.columns} (another study's results? use another --out)")
        fresh = not self.path.is_file() or self.path.stat().st_size == 0
        if not fresh:
            # a line cut short by a kill has no newline: start on a new line
            with open(self.path, "rb") as f:
                f.seek(-1, 2)
                cut = f.read(1) != b"\n"
        self._f = open(self.path, "a", newline="")
        self._w = csv.DictWriter(self._f, fieldnames=self.columns, extrasaction="ignore")
        if fresh:
            self._w.writeheader()
        elif cut:
            self._f.write("\n")
        self._f.flush()

    def write(self, row: Dict[str, Any]) -> None:
        self._w.writerow({k: _cell(row.get(k)) for k in self.columns})
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def point_objective(rows: Iterable[Dict[str, Any]], aggregate: str, slip_weight: float = 0.0, grip_weight: float = 0.0) -> Optional[float]:
    """The objective of one point's trials (maximised): the mean or the minimum ("worst", over
    objects and trials) of the 0–5 scores, a trial that raised counting as 0, minus
    ``slip_weight`` × the mean of the trials' max slip (mm) and ``grip_weight`` × the mean
    held grip force (:data:`OBJECTIVE_GRIP_COLUMN`, N) of the trials that report one (a
    trial that dropped before the hold has none). None without rows."""
    rows = list(rows)
    if not rows:
        return None
    scores = [0.0 if (r.get("error") or r.get("score") is None) else float(r["score"]) for r in rows]
    value = min(scores) if aggregate == "worst" else sum(scores) / len(scores)
    if slip_weight:
        slips = [r["max_slip_mm"] for r in rows if r.get("max_slip_mm") is not None]
        if slips:
            value -= slip_weight * sum(slips) / len(slips)
    if grip_weight:
        grips = [r[OBJECTIVE_GRIP_COLUMN] for r in rows if r.get(OBJECTIVE_GRIP_COLUMN) is not None]
        if grips:
            value -= grip_weight * sum(grips) / len(grips)
    return value


def by_point(rows: Iterable[Dict[str, Any]]) -> Dict[int, List[Dict[str, Any]]]:
    out: Dict[int, List[Dict[str, Any]]] = {}
    for r in rows:
        out.setdefault(int(r["point"]), []).append(r)
    return out


def finite(v: Optional[float]) -> bool:
    return v is not None and math.isfinite(v)
