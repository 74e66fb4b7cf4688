"""``report RESULTS``: markdown and PNG plots of a study's results; ``export``: the best point
as a profile TOML.

The best point is the complete point (every object × trial finished) with the highest
objective; ties (scores are 0–5, so many points may tie) go to the higher mean score, then
the lower mean slip, then the lower point number.
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Sequence, Tuple

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from .profile_edit import set_values
from .results import VALIDATION_CSV, by_point, is_result_column, point_objective, read_rows
from .trial import GRIP_COLUMNS
from .warm_start import read_warm_start


class ReportError(ValueError):
    """Results that cannot be reported (names the file)."""


@dataclass
class PointSummary:
    point: int
    params: Dict[str, Any]
    objective: Optional[float]
    mean_score: float
    worst_score: float
    mean_slip_mm: Optional[float]
    trials: int
    errors: int
    complete: bool

    def sort_key(self) -> Tuple:
        slip = self.mean_slip_mm if self.mean_slip_mm is not None else math.inf
        return (-(self.objective if self.objective is not None else -math.inf), -self.mean_score, slip, self.point)


@dataclass
class Results:
    folder: Path
    csv: Path
    name: str
    design: str
    keys: List[str]
    rows: List[Dict[str, Any]]
    aggregate: str
    slip_weight: float
    grip_weight: float
    objects: List[str]
    per_point: int
    base_profile: Optional[Path]

    def points(self) -> List[PointSummary]:
        out = []
        for p, rows in sorted(by_point(self.rows).items()):
            scores = [0.0 if (r.get("error") or r.get("score") is None) else float(r["score"]) for r in rows]
            slips = [r["max_slip_mm"] for r in rows if r.get("max_slip_mm") is not None]
            out.append(PointSummary(
                point=p, params={k: rows[0].get(k) for k in self.keys},
                objective=point_objective(rows, self.aggregate, self.slip_weight, self.grip_weight),
                mean_score=sum(scores) / len(scores), worst_score=min(scores),
                mean_slip_mm=sum(slips) / len(slips) if slips else None,
                trials=len(rows), errors=sum(1 for r in rows if r.get("error")),
                complete=len(rows) >= self.per_point,
            ))
        return out

    def best(self) -> PointSummary:
        ranking = ranked(self.points())
        if not ranking:
            raise ReportError(f"{self.csv}: no point has all its {self.per_point} trials yet")
        return ranking[0]


def ranked(points: Iterable[PointSummary]) -> List[PointSummary]:
    """The complete points that have an objective, best first (ties as the module says)."""
    return sorted((p for p in points if p.complete and p.objective is not None), key=PointSummary.sort_key)


def load_results(path, aggregate: Optional[str] = None) -> Results:
    """A results folder (or its ``trials.csv``) with the study file ``run`` copied beside it."""
    path = Path(path)
    folder = path.parent if path.suffix == ".csv" else path
    csv_path = path if path.suffix == ".csv" else folder / "trials.csv"
    if not csv_path.is_file():
        raise ReportError(f"{csv_path}: no results file (run the study first)")
    header, rows = read_rows(csv_path)
    if not rows:
        raise ReportError(f"{csv_path}: no trials")
    keys = [c for c in header if not is_result_column(c)]
    doc: Dict[str, Any] = {}
    study_toml = folder / "study.toml"
    if study_toml.is_file():
        with open(study_toml, "rb") as f:
            doc = tomllib.load(f)
    obj = doc.get("objective", {})
    agg = aggregate or obj.get("aggregate", "mean")
    if agg not in ("mean", "worst"):
        raise ReportError(f"objective {agg!r}: one of mean, worst")
    objects = sorted({str(r["object"]) for r in rows}, key=[str(r["object"]) for r in rows].index)
    trials = int(doc.get("study", {}).get("trials", max(int(r["trial"]) for r in rows) + 1))
    base = folder / "base_profile.toml"
    return Results(
        folder=folder, csv=csv_path, name=str(doc.get("study", {}).get("name", rows[0].get("study", folder.name))),
        design=str(doc.get("design", {}).get("kind", "grid")), keys=keys, rows=rows, aggregate=agg,
        slip_weight=float(obj.get("slip_weight", 0.0)), grip_weight=float(obj.get("grip_weight", 0.0)),
        objects=objects, per_point=len(objects) * trials, base_profile=base if base.is_file() else None,
    )


def _mean_of(rows: Sequence[Dict[str, Any]], column: str) -> Optional[float]:
    """Mean of a column over the rows that have a value (None: none has)."""
    vals = [r[column] for r in rows if r.get(column) is not None]
    return sum(vals) / len(vals) if vals else None


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "–" if v is None else str(v)


def _md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(_fmt(v) for v in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _short(key: str) -> str:
    return key.split(".")[-1]


def _is_log(values: Sequence[Any]) -> bool:
    nums = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
    return len(nums) == len(values) and min(nums) > 0 and max(nums) / min(nums) > 20


def plot_heatmap(res: Results, png: Path, x: str, y: str) -> None:
    """The objective over two parameters: a cell per (x, y) value pair when both take few
    values (mean over the other parameters' values), else a scatter of every point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [p for p in res.points() if p.objective is not None]
    xs = sorted({p.params[x] for p in pts}, key=lambda v: (str(type(v)), v))
    ys = sorted({p.params[y] for p in pts}, key=lambda v: (str(type(v)), v))
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    if len(xs) <= 12 and len(ys) <= 12:
        import numpy as np

        grid = np.full((len(ys), len(xs)), np.nan)
        for j, yv in enumerate(ys):
            for i, xv in enumerate(xs):
                vals = [p.objective for p in pts if p.params[x] == xv and p.params[y] == yv]
                if vals:
                    grid[j, i] = sum(vals) / len(vals)
        im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto", vmin=np.nanmin(grid), vmax=np.nanmax(grid))
        for j in range(len(ys)):
            for i in range(len(xs)):
                if not np.isnan(grid[j, i]):
                    ax.text(i, j, f"{grid[j, i]:.2f}", ha="center", va="center", color="w", fontsize=8)
        ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs])
        ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys])
    else:
        im = ax.scatter([p.params[x] for p in pts], [p.params[y] for p in pts], c=[p.objective for p in pts], cmap="viridis", s=30)
        if _is_log(xs):
            ax.set_xscale("log")
        if _is_log(ys):
            ax.set_yscale("log")
    fig.colorbar(im, ax=ax, label=f"objective ({res.aggregate} score)")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"{res.name}: {res.aggregate} score")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def grip_means(res: Results) -> Dict[int, Tuple[Optional[float], Optional[float]]]:
    """Per point: the mean hand-on-object normal force (N) at the end of closing and while
    held (``GRIP_COLUMNS``, over the point's trials that report it)."""
    by: Dict[int, List[Dict[str, Any]]] = {}
    for r in res.rows:
        by.setdefault(int(r["point"]), []).append(r)
    return {p: (_mean_of(rs, GRIP_COLUMNS[0]), _mean_of(rs, GRIP_COLUMNS[1])) for p, rs in by.items()}


def plot_line(res: Results, png: Path, x: str) -> None:
    """The objective over the one varied parameter, and the mean grip force (right axis)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = sorted((p for p in res.points() if p.objective is not None), key=lambda p: p.params[x])
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    xs = [p.params[x] for p in pts]
    ax.plot(xs, [p.objective for p in pts], "o-", label="objective")
    ax.plot(xs, [p.mean_score for p in pts], "s--", alpha=0.6, label="mean score")
    if _is_log(xs):
        ax.set_xscale("log")
    ax.set_xlabel(x)
    ax.set_ylabel("score (0–5)")
    ax.set_ylim(-0.2, 5.2)
    grips = grip_means(res)
    handles, labels = ax.get_legend_handles_labels()
    if any(v is not None for p in pts for v in grips.get(p.point, (None, None))):
        force = ax.twinx()
        for i, (label, style) in enumerate((("grip closed (N)", "^:"), ("grip held (N)", "v:"))):
            ys = [grips.get(p.point, (None, None))[i] for p in pts]
            force.plot(xs, [float("nan") if y is None else y for y in ys], style, color=f"C{i + 2}", label=label)
        force.set_ylabel("mean normal force on the object (N)")
        force.set_ylim(bottom=0.0)
        h2, l2 = force.get_legend_handles_labels()
        handles, labels = handles + h2, labels + l2
    ax.legend(handles, labels, loc="lower right", fontsize="small")
    ax.set_title(f"{res.name}: {res.aggregate} score")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def plot_best_objects(res: Results, best: PointSummary, png: Path) -> None:
    """Per-object score of the best point: mean bar, min–max whiskers over the trials."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in res.rows if int(r["point"]) == best.point]
    names, means, lo, hi = [], [], [], []
    for o in res.objects:
        s = [0.0 if (r.get("error") or r.get("score") is None) else float(r["score"]) for r in rows if r["object"] == o]
        if not s:
            continue
        m = sum(s) / len(s)
        names.append(o)
        means.append(m)
        lo.append(m - min(s))
        hi.append(max(s) - m)
    fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(names) + 2), 4.0))
    ax.bar(range(len(names)), means, yerr=[lo, hi], capsize=4, color="tab:blue")
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right")
    ax.set_ylim(0, 5.3)
    ax.set_ylabel("score (0–5)")
    ax.set_title(f"best point {best.point}: " + ", ".join(f"{_short(k)}={_fmt(v)}" for k, v in best.params.items()), fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def plot_history(res: Results, png: Path) -> None:
    """Objective per point in the order the design gave them, and the best so far."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [p for p in res.points() if p.objective is not None and p.complete]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    xs = [p.point for p in pts]
    ys = [p.objective for p in pts]
    best, run = [], -math.inf
    for v in ys:
        run = max(run, v)
        best.append(run)
    ax.plot(xs, ys, "o", alpha=0.6, label="point")
    ax.step(xs, best, where="post", color="tab:red", label="best so far")
    ws = read_warm_start(res.folder)
    if ws is not None:
        ax.axvline(ws[1] - 0.5, color="grey", linestyle="--", label=f"warm start ({ws[1]} points) ends")
    ax.set_xlabel(f"point ({res.design} design order)")
    ax.set_ylabel(f"objective ({res.aggregate})")
    ax.legend()
    ax.set_title(f"{res.name}: history")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def _warm_start_lines(res: Results) -> List[str]:
    ws = read_warm_start(res.folder)
    if ws is None:
        return []
    source, n = ws
    return [f"Warm-started (`design.warm_start`): points 0–{n - 1} are `{source}`'s, copied with their trials "
            f"(the same seeds), not rerun; the sampler asked points {n} on.\n"]


def write_report(path, out: Optional[Path] = None, aggregate: Optional[str] = None, axes: Optional[Tuple[str, str]] = None) -> Path:
    """Writes ``report.md`` and its PNGs into ``out`` (default: the results folder). Returns
    the markdown's path."""
    res = load_results(path, aggregate)
    out = Path(out) if out else res.folder
    out.mkdir(parents=True, exist_ok=True)
    pts = res.points()
    best = res.best()
    errors = sum(p.errors for p in pts)
    lines = [
        f"# Study {res.name}\n",
        f"Design `{res.design}`, {len(pts)} points × {len(res.objects)} objects × {res.per_point // max(1, len(res.objects))} trial(s) "
        f"= {len(res.rows)} trials finished ({errors} raised); objective `{res.aggregate}` score (0–5)"
        + (f" − {res.slip_weight:g}/mm mean slip" if res.slip_weight else "")
        + (f" − {res.grip_weight:g}/N mean held grip force" if res.grip_weight else "")
        + f". Results: `{res.csv.name if res.csv.parent.resolve() == out.resolve() else res.csv}`.\n",
        *_warm_start_lines(res),
        f"**Best point {best.point}** (objective {best.objective:.3f}, mean score {best.mean_score:.2f}, worst {best.worst_score:g}): "
        + ", ".join(f"`{k}` = {_fmt(v)}" for k, v in best.params.items()) + ".\n",
    ]
    plots: List[Tuple[str, str]] = []
    if len(res.keys) >= 2:
        x, y = axes or (res.keys[0], res.keys[1])
        for k in (x, y):
            if k not in res.keys:
                raise ReportError(f"--axes: {k!r} is not a varied key ({', '.join(res.keys)})")
        plot_heatmap(res, out / "heatmap.png", x, y)
        plots.append(("heatmap.png", f"objective over `{x}` × `{y}`" + (" (mean over the other parameters)" if len(res.keys) > 2 else "")))
    else:
        plot_line(res, out / "objective.png", res.keys[0])
        plots.append(("objective.png", f"objective over `{res.keys[0]}`"))
    plot_best_objects(res, best, out / "best_objects.png")
    plots.append(("best_objects.png", f"per-object scores of the best point {best.point}"))
    plot_history(res, out / "history.png")
    plots.append(("history.png", "objective per point and the best so far"))
    for f, caption in plots:
        lines.append(f"![{caption}]({f})\n")
    top = sorted((p for p in pts if p.objective is not None), key=PointSummary.sort_key)[:15]
    lines.append("## Points (best first)\n")
    lines.append(_md_table(
        ["point"] + [f"`{_short(k)}`" for k in res.keys] + ["objective", "mean", "worst", "mean slip (mm)", "trials", "errors"],
        [[p.point] + [p.params[k] for k in res.keys] + [p.objective, p.mean_score, p.worst_score, p.mean_slip_mm,
                                                       f"{p.trials}/{res.per_point}", p.errors] for p in top],
    ))
    lines.append(f"## Best point {best.point} per object\n")
    brows = [r for r in res.rows if int(r["point"]) == best.point]
    orows = []
    for o in res.objects:
        rs = [r for r in brows if r["object"] == o]
        sc = [0.0 if (r.get("error") or r.get("score") is None) else float(r["score"]) for r in rs]
        drops = sorted({str(r["dropped_in"]) for r in rs if r.get("dropped_in")})
        slips = [r["max_slip_mm"] for r in rs if r.get("max_slip_mm") is not None]
        orows.append([o, sum(sc) / len(sc) if sc else None, min(sc) if sc else None, ", ".join(drops) or "–",
                      max(slips) if slips else None] + [_mean_of(rs, c) for c in GRIP_COLUMNS])
    lines.append(_md_table(["object", "mean score", "worst", "dropped in", "max slip (mm)",
                            "grip closed (N)", "grip held (N)"], orows))
    errs = [r for r in res.rows if r.get("error")]
    if errs:
        lines.append(f"## Errors ({len(errs)})\n")
        for r in errs[:10]:
            lines.append(f"* point {r['point']} {r['object']} trial {r['trial']}: {r['error']}")
        lines.append("")
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n")
    return md


def export_best(path, out: Optional[Path] = None, aggregate: Optional[str] = None, point: Optional[int] = None,
                date: Optional[str] = None, validated: bool = False) -> Path:
    """Writes the best point (or ``point``) as a profile TOML: a header comment (study,
    objective, value, date, the values set) above the base profile's text with the varied
    lines set, exactly the text the point's trials ran. Checked with vmgrasp.Profile.parse.
    ``validated``: the best of the points ``validate`` re-scored, by their scores on its
    fresh draws (:mod:`.validate`), which the header then states too."""
    res = load_results(path, aggregate)
    if res.base_profile is None:
        raise ReportError(f"{res.folder}: no base_profile.toml (written by `run`)")
    pts = {p.point: p for p in res.points()}
    validation_line = None
    if validated:
        from .validate import load_validation

        v = load_validation(path, aggregate)
        scored = {p.point: p for p in v.points}
        if point is not None and point not in scored:
            raise ReportError(f"{v.draws.csv}: point {point} was not validated")
        on_draws = v.best() if point is None else scored[point]
        point = on_draws.point
        n_draws = v.draws.per_point // max(1, len(v.draws.objects))
        validation_line = (
            f"Validated on {n_draws} fresh draw{'s' if n_draws != 1 else ''} per object (`validate`, {VALIDATION_CSV}): {v.draws.aggregate} = {on_draws.objective:.4g} "
            f"(mean score {on_draws.mean_score:.3g}, worst {on_draws.worst_score:g})"
            + (f"; the base profile on the same draws {v.base.objective:.4g} (mean {v.base.mean_score:.3g})." if v.base and v.base.objective is not None else ".")
        )
    if point is None:
        chosen = res.best()
    elif point not in pts:
        raise ReportError(f"{res.csv}: no point {point}")
    else:
        chosen = pts[point]
    text = set_values(res.base_profile.read_text(), chosen.params)
    when = date or _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    n_trials = res.per_point // max(1, len(res.objects))
    header = [
        f"Exported by `python -m vmgrasp.study export` from study {res.name} ({res.design} design), point {chosen.point}.",
        f"Objective: {res.aggregate} score (0-5) over {len(res.objects)} objects x {n_trials} trials"
        + (f" - {res.slip_weight:g}/mm slip" if res.slip_weight else "")
        + (f" - {res.grip_weight:g}/N held grip" if res.grip_weight else "")
        + f" = {chosen.objective:.4g} (mean score {chosen.mean_score:.3g}, worst {chosen.worst_score:g}).",
        f"Objects: {', '.join(res.objects)}.",
        f"Date: {when}. Results: {res.csv}.",
        "Set from the base profile: " + ", ".join(f"{k} = {_fmt(v)}" for k, v in chosen.params.items()) + ".",
    ]
    if validation_line:
        header.append(validation_line)
    header.append("")
    text = "".join(f"# {h}".rstrip() + "\n" for h in header) + text
    import vmgrasp

    dest = Path(out) if out else res.folder / "best_profile.toml"
    vmgrasp.Profile.parse(text, str(dest))
    dest.parent.mkdir(parents=True, exist_ok=True)
    dest.write_text(text)
    return dest
