"""One table from several bench runs, next to the thesis' real-hand shaking scores.

    python -m vmgrasp.testbed.compare OC=target/testbed/object-centric HC=target/testbed/hand-centric

Each argument is ``LABEL=DIR`` (a ``bench --out`` folder with ``trials.csv``); a column per
label: the mean score over its trials (range if they differ), then the thesis' shaking
scores (Tables 4.2-4.4 hand-centric, 5.1-5.3 object-centric) for both strategies.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from .objects import load_objects


def cell(scores: List[int]) -> str:
    if not scores:
        return "–"
    mean = sum(scores) / len(scores)
    if len(scores) == 1 or min(scores) == max(scores):
        return f"{mean:.0f}" if len(scores) == 1 else f"{mean:.0f} ({len(scores)}×)"
    return f"{mean:.1f} ({min(scores)}–{max(scores)})"


def table(runs: Dict[str, Path]) -> str:
    scores: Dict[str, Dict[str, List[int]]] = {}
    for label, d in runs.items():
        for row in csv.DictReader(open(Path(d) / "trials.csv")):
            scores.setdefault(label, {}).setdefault(row["object"], []).append(int(row["score"]))
    keys = ["Object", "Grasp", *runs, "Thesis HC", "Thesis OC"]
    out = ["| " + " | ".join(keys) + " |", "|" + "|".join("---" for _ in keys) + "|"]
    totals = {k: [] for k in runs}
    for o in load_objects():
        if not any(o.name in scores.get(k, {}) for k in runs):
            continue
        cells = [o.label, o.grasp]
        for k in runs:
            s = scores.get(k, {}).get(o.name, [])
            cells.append(cell(s))
            if s:
                totals[k].append(sum(s) / len(s))
        cells += [str(o.thesis["hand-centric"]["shaking"]), str(o.thesis["object-centric"]["shaking"])]
        out.append("| " + " | ".join(cells) + " |")
    th = {s: [o.thesis[s]["shaking"] for o in load_objects()] for s in ("hand-centric", "object-centric")}
    mean = ["**mean**", ""] + [f"**{sum(v) / len(v):.2f}**" if v else "–" for v in totals.values()]
    mean += [f"**{sum(th['hand-centric']) / len(th['hand-centric']):.2f}**", f"**{sum(th['object-centric']) / len(th['object-centric']):.2f}**"]
    out.append("| " + " | ".join(mean) + " |")
    return "\n".join(out) + "\n"


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args:
        print(__doc__, file=sys.stderr)
        return 2
    runs = {}
    for a in args:
        label, _, d = a.partition("=")
        if not d:
            print(f"compare: expected LABEL=DIR, not {a!r}", file=sys.stderr)
            return 2
        runs[label] = Path(d)
    print(table(runs), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
