"""Issue 17: `python -m vmgrasp.study` — a tiny study (2 × 2 grid, 2 objects, the quick protocol
with a short close), serially and on a local Ray with 2 workers; resume; report; export; bad
study files. The trials are real testbed trials of the compiled object-centric controller."""

import io
import math
import os
import shutil
import subprocess
import sys
import time

import pytest

pytest.importorskip("mujoco")
vmgrasp = pytest.importorskip("vmgrasp")
try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib

from vmgrasp.study import (  # noqa: E402
    ResultsError, StudyError, export_best, load_study, point_objective, read_rows, run_study, trial_seed, validate_study, validation_seed, write_report,
)
from vmgrasp.study.__main__ import main as study_main  # noqa: E402
from vmgrasp.study.report import load_results  # noqa: E402
from vmgrasp.study.runner import Progress  # noqa: E402
from vmgrasp.study.profile_edit import ProfileEditError, read_value, set_values  # noqa: E402

from conftest import CONFIGS, REPO  # noqa: E402

BASE = CONFIGS / "object-centric_medium-wrap.toml"
#: Columns that differ between two runs of the same trial (who ran it, how long it took).
RUN_COLUMNS = ("wall_time_s", "cpu_time_s", "worker")

TINY = f"""
[study]
name = "tiny"
profile = "{BASE}"
seed = 7
trials = 1

[[vary]]
key = "parameters.base_stiffness"
values = [0.1, 0.6]

[[vary]]
key = "parameters.phalanx_ratio"
range = [0.25, 4.0]
steps = 2
log = true

[objects]
names = ["medicine_tube", "printed_cylinder"]

[uncertainty]
randomise = true

[protocol]
quick = true
close_s = 1.5
hold_s = 0.3
shake_frequencies = [2.0, 2.0, 2.0]
shake_axes = [[0.0, 0.0, 1.0]]
offset_s = 0.25

[objective]
aggregate = "worst"
"""


def _write(path, text):
    path.write_text(text)
    return path


def _ray_processes():
    """pids of Ray's daemons (raylet, gcs_server) on this machine."""
    out = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read().decode(errors="replace")
        except OSError:
            continue
        if "raylet" in cmd or "gcs_server" in cmd:
            out.append(int(pid))
    return out


def _trial_key(r):
    return (r["point"], r["object"], r["trial"])


def _comparable(rows):
    return sorted(({k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in rows), key=_trial_key)


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("study")
    study = load_study(_write(d / "tiny.toml", TINY))
    progress = io.StringIO()
    out = run_study(study, d / "serial", workers=1, progress=True, stream=progress)
    _, rows = read_rows(out / "trials.csv")
    return d, study, out, rows, progress.getvalue()


def test_tiny_study_serial_has_every_trial_with_its_own_seed(serial_run):
    _, study, _, rows, _ = serial_run
    assert len(rows) == 2 * 2 * 2
    assert len({_trial_key(r) for r in rows}) == 8
    for r in rows:
        assert r["error"] is None, r["error"]
        assert r["seed"] == trial_seed(7, r["point"], r["object"], r["trial"])
        assert 0 <= r["score"] <= 5
        assert r["parameters.base_stiffness"] in (0.1, 0.6)
        assert r["parameters.phalanx_ratio"] in (0.25, 4.0)
    # the randomisation drew from each trial's own seed: no two trials share a draw
    assert len({(r["size_factor"], r["mass_kg"], r["friction"]) for r in rows}) == 8


def _positive(v):
    return v is not None and math.isfinite(v) and v > 0


def test_trial_rows_carry_the_testbeds_grip_forces(serial_run):
    """Both grip totals of the testbed's TrialResult (the fingers' normal forces on the object,
    N) reach every row: at the end of closing for every trial, and over the hold for each that
    held its object through the hold (none for one that dropped before)."""
    _, _, _, rows, _ = serial_run
    held = [r for r in rows if r["dropped_in"] is None or r["dropped_in"].startswith("shake")]
    assert held, "no trial of the tiny study held its object through the hold"
    for r in rows:
        assert r["grip_closed_total_N"] is not None and math.isfinite(r["grip_closed_total_N"]), r
        assert r["grip_closed_total_N"] >= 0
        if r["dropped_in"] in ("close", "release", "lift"):
            assert r["grip_held_total_N"] is None, r
    for r in held:
        assert _positive(r["grip_closed_total_N"]) and _positive(r["grip_held_total_N"]), r


def test_objective_grip_term_is_the_mean_held_grip():
    """``grip_weight`` × the mean held grip (grip_held_total_N) of the trials that have one;
    the closing grip does not enter."""
    rows = [
        {"score": 5.0, "max_slip_mm": 2.0, "grip_closed_total_N": 30.0, "grip_held_total_N": 10.0},
        {"score": 3.0, "max_slip_mm": 4.0, "grip_closed_total_N": 50.0, "grip_held_total_N": 20.0},
        {"score": 0.0, "max_slip_mm": 60.0, "grip_closed_total_N": 5.0, "grip_held_total_N": None},
    ]
    assert point_objective(rows, "mean") == pytest.approx(8.0 / 3)
    assert point_objective(rows, "mean", grip_weight=0.1) == pytest.approx(8.0 / 3 - 0.1 * 15.0)
    assert point_objective(rows, "worst", grip_weight=-0.1) == pytest.approx(0.0 + 0.1 * 15.0)
    assert point_objective(rows, "worst", slip_weight=0.01, grip_weight=0.1) == pytest.approx(-0.01 * 22.0 - 0.1 * 15.0)


def test_progress_shows_done_total_eta_and_best(serial_run):
    _, _, _, _, log = serial_run
    last = log.strip().splitlines()[-1]
    assert "study tiny [####################] 8/8 trials" in last and "ETA 0s" in last, last
    assert "best " in last and "(point " in last and "best –" not in last, last
    # mid-run, resumed with 2 of 10 trials done: the rate and ETA count only the trials run now
    stream = io.StringIO()
    p = Progress("x", total=10, done=2, stream=stream)
    assert "2/10 trials" in p.line() and "ETA ?" in p.line() and "best –" in p.line()
    time.sleep(0.05)
    for _ in range(2):
        p.trial_done({"error": None})
    p.point_done(3, 2.5)
    p.trial_done({"error": "RuntimeError: boom"})
    p.draw(final=True)
    line = stream.getvalue().strip().splitlines()[-1]
    assert "[##########..........] 5/10 trials, 1 errors" in line, line
    assert "best 2.5 (point 3)" in line, line
    eta = line.split("ETA ")[1].split(",")[0]
    assert eta != "?" and eta.endswith("s"), line


def test_report_reads_results_of_the_earlier_grip_column(tmp_path):
    """A results file written before the grip columns (an empty ``grip_force_n``) is still
    reported: that column is not taken for a varied key."""
    header = ("study,point,object,trial,seed,parameters.finger_ratio,score,dropped_in,drop_time_s,max_slip_mm,"
              "max_slip_deg,grip_force_n,max_penetration_mm,contacts_closed,position_offset_mm,size_factor,"
              "mass_kg,friction,sim_time_s,wall_time_s,cpu_time_s,worker,error")
    rows = [f"old,{p},metal_can,0,{10 + p},{f},{s},,,1.5,2.0,,0.1,6,0.00/0.00/0.00,1.0,0.25,0.4,15.0,6.0,1.4,vm:1,"
            for p, (f, s) in enumerate([(0.33, 3), (1.0, 5)])]
    (tmp_path / "trials.csv").write_text("\n".join([header] + rows) + "\n")
    res = load_results(tmp_path)
    assert res.keys == ["parameters.finger_ratio"]
    assert res.best().params == {"parameters.finger_ratio": 1.0}
    assert "grip held (N)" in write_report(tmp_path).read_text()


def test_ray_two_workers_gives_the_serial_results(serial_run):
    d, study, _, serial, _ = serial_run
    before = set(_ray_processes())
    out = run_study(study, d / "ray", workers=2, progress=False)
    _, rows = read_rows(out / "trials.csv")
    assert _comparable(rows) == _comparable(serial)
    # two Ray workers ran them, neither of them this process
    workers = {r["worker"] for r in rows}
    assert len(workers) == 2, workers
    assert all(not w.endswith(f":{os.getpid()}") for w in workers)
    # no Ray process left behind
    deadline = time.time() + 20
    while set(_ray_processes()) - before and time.time() < deadline:
        time.sleep(0.5)
    assert not set(_ray_processes()) - before


def test_interrupted_study_resumes_without_redoing_trials(serial_run):
    d, study, _, serial, _ = serial_run
    out = d / "resume"
    run_study(study, out, workers=1, progress=False, max_trials=3)
    _, first = read_rows(out / "trials.csv")
    assert len(first) == 3
    # a kill in the middle of writing a row leaves a line cut short
    with open(out / "trials.csv", "a") as f:
        f.write("tiny,3,printed_cyl")
    run_study(study, out, workers=1, progress=False)
    _, rows = read_rows(out / "trials.csv")
    assert len(rows) == 8 and len({_trial_key(r) for r in rows}) == 8
    # the three finished trials were not run again: their rows (wall time included) are as they were
    assert rows[:3] == first
    assert _comparable(rows) == _comparable(serial)
    # a third run has nothing to do
    run_study(study, out, workers=1, progress=False)
    assert len(read_rows(out / "trials.csv")[1]) == 8


def test_report_writes_markdown_and_plots(serial_run):
    _, _, out, rows, _ = serial_run
    md = write_report(out)
    text = md.read_text()
    for png in ("heatmap.png", "best_objects.png", "history.png"):
        p = out / png
        assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
        assert f"]({png})" in text
    assert "Best point" in text and "medicine_tube" in text and "printed_cylinder" in text


def test_export_writes_the_best_point_as_a_profile_that_loads(serial_run, tmp_path):
    _, study, out, rows, _ = serial_run
    dest = export_best(out, tmp_path / "best.toml", date="2026-12-18 12:00 UTC")
    profile = vmgrasp.Profile.load(dest)
    assert profile.strategy == "object-centric" and profile.grasp == "medium-wrap"
    text = dest.read_text()
    header = "".join(line for line in text.splitlines(keepends=True)[:6])
    assert "study tiny" in header and "worst score" in header and "2026-12-18 12:00 UTC" in header
    # the exported values are the best point's: recompute it from the rows
    points = {}
    for r in rows:
        points.setdefault(r["point"], []).append(r)
    best_value = max(min(r["score"] for r in rs) for rs in points.values())
    doc = tomllib.loads(text)
    chosen = [p for p, rs in points.items()
              if rs[0]["parameters.base_stiffness"] == doc["parameters"]["base_stiffness"]
              and rs[0]["parameters.phalanx_ratio"] == doc["parameters"]["phalanx_ratio"]]
    assert len(chosen) == 1
    assert min(r["score"] for r in points[chosen[0]]) == best_value
    assert f"= {best_value:.4g} " in header
    # the rest of the file is the base profile with those two lines changed
    base = BASE.read_text().splitlines()
    body = text.splitlines()[6:]
    assert len(body) == len(base)
    changed = [b for a, b in zip(base, body) if a != b]
    assert [c.split("=")[0].strip() for c in changed] == ["base_stiffness", "phalanx_ratio"]


def test_cli_report_and_export(serial_run, tmp_path, capsys):
    _, _, out, _, _ = serial_run
    assert study_main(["report", str(out), "--out", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / "report.md").is_file() and (tmp_path / "rep" / "heatmap.png").is_file()
    assert study_main(["export", str(out), "--out", str(tmp_path / "p.toml")]) == 0
    vmgrasp.Profile.load(tmp_path / "p.toml")
    assert f"profile: {tmp_path / 'p.toml'}" in capsys.readouterr().out
    # a point that does not exist: exit status 2, the error on stderr
    assert study_main(["export", str(out), "--point", "99", "--out", str(tmp_path / "q.toml")]) == 2
    assert "no point 99" in capsys.readouterr().err


def _ranked(points):
    """Point numbers best first by the worst score (the tiny study's objective, no slip or
    grip term), ties to the higher mean score, the lower mean slip, the lower number."""
    def key(p):
        rs = points[p]
        slips = [r["max_slip_mm"] for r in rs if r["max_slip_mm"] is not None]
        return (-min(r["score"] for r in rs), -sum(r["score"] for r in rs) / len(rs),
                sum(slips) / len(slips) if slips else math.inf, p)
    return sorted(points, key=key)


def test_validate_rescores_the_best_points_and_the_base_profile_on_common_fresh_draws(serial_run, tmp_path, capsys):
    _, study, out, rows, _ = serial_run
    vout = tmp_path / "results"
    shutil.copytree(out, vout)  # the fixture's folder stays as the other tests read it
    md = validate_study(study, vout, top=2, draws=1, workers=1, progress=False)
    _, vrows = read_rows(vout / "validation.csv")
    study_points = {}
    for r in rows:
        study_points.setdefault(r["point"], []).append(r)
    best_two = _ranked(study_points)[:2]
    # the two best points and the base profile (point -1), on each object once
    assert len(vrows) == 3 * 2 and {r["point"] for r in vrows} == {-1, *best_two}
    # each candidate ran its study values; the base profile its own
    for r in vrows:
        ran = study_points[r["point"]][0] if r["point"] >= 0 else {
            k: read_value(BASE.read_text(), k) for k in ("parameters.base_stiffness", "parameters.phalanx_ratio")}
        assert (r["parameters.base_stiffness"], r["parameters.phalanx_ratio"]) == (ran["parameters.base_stiffness"], ran["parameters.phalanx_ratio"])
    # common draws: one seed and one drawn object per (object, draw), whatever the point ...
    by_draw = {}
    for r in vrows:
        by_draw.setdefault((r["object"], r["trial"]), set()).add((r["seed"], r["size_factor"], r["mass_kg"], r["friction"], r["position_offset_mm"]))
    assert all(len(v) == 1 for v in by_draw.values()), by_draw
    assert {next(iter(v))[0] for v in by_draw.values()} == {validation_seed(7, o, 0) for o in ("medicine_tube", "printed_cylinder")}
    # ... and fresh: none of them is a study trial's
    assert not {r["seed"] for r in vrows} & {r["seed"] for r in rows}
    # a second run has nothing to do
    before = (vout / "validation.csv").read_text()
    assert study_main(["validate", str(study.path), "--out", str(vout), "--top", "2", "--draws", "1", "--workers", "1", "--quiet"]) == 0
    assert (vout / "validation.csv").read_text() == before
    assert f"validation: {md}" in capsys.readouterr().out
    text = md.read_text()
    assert "base profile" in text and "validation objective" in text and "medicine_tube" in text
    # export --validated: the candidate best on the validation draws, said in the header
    validated = {p: [r for r in vrows if r["point"] == p] for p in best_two}
    winner = _ranked(validated)[0]
    dest = export_best(vout, tmp_path / "validated.toml", validated=True, date="2026-12-24 12:00 UTC")
    doc = tomllib.loads(dest.read_text())
    assert (doc["parameters"]["base_stiffness"], doc["parameters"]["phalanx_ratio"]) == (
        study_points[winner][0]["parameters.base_stiffness"], study_points[winner][0]["parameters.phalanx_ratio"])
    header = "".join(dest.read_text().splitlines(keepends=True)[:7])
    assert f"point {winner}." in header and "Validated on 1 fresh draw per object" in header
    line = next(h for h in header.splitlines() if h.startswith("# Validated"))
    assert f"= {min(r['score'] for r in validated[winner]):.4g} " in line and "the base profile on the same draws" in line


def test_export_validated_needs_a_validation(serial_run, tmp_path, capsys):
    _, _, out, _, _ = serial_run
    assert study_main(["export", str(out), "--validated", "--out", str(tmp_path / "p.toml")]) == 2
    assert "no validation" in capsys.readouterr().err and not (tmp_path / "p.toml").exists()


def test_a_raising_trial_is_recorded_and_the_study_goes_on(tmp_path):
    text = TINY.replace('names = ["medicine_tube", "printed_cylinder"]', 'names = ["medicine_tube"]')
    text = text.replace(
        '[[vary]]\nkey = "parameters.phalanx_ratio"\nrange = [0.25, 4.0]\nsteps = 2\nlog = true\n',
        '[[vary]]\nkey = "parameters.wrap_only_thumb"\nvalues = ["bogus", "free"]\n',
    ).replace("values = [0.1, 0.6]", "values = [0.6]")
    study = load_study(_write(tmp_path / "err.toml", text))
    out = run_study(study, tmp_path / "out", workers=1, progress=False)
    _, rows = read_rows(out / "trials.csv")
    by = {r["parameters.wrap_only_thumb"]: r for r in rows}
    assert set(by) == {"bogus", "free"}
    assert "wrap_only_thumb" in by["bogus"]["error"] and by["bogus"]["score"] == 0
    assert by["free"]["error"] is None


def test_profile_edit_sets_values_keeping_comments():
    base = BASE.read_text()
    text = set_values(base, {"parameters.base_stiffness": 0.3, "parameters.finger_ratio": 1, "parameters.contact_start": "nearest"})
    assert read_value(text, "parameters.base_stiffness") == 0.3
    # an integer where the profile has a float is written as a float
    assert read_value(text, "parameters.finger_ratio") == 1.0 and isinstance(read_value(text, "parameters.finger_ratio"), float)
    assert read_value(text, "parameters.contact_start") == "nearest"
    line = next(s for s in text.splitlines() if s.startswith("base_stiffness"))
    assert line.split("#", 1)[1].startswith(" k_b, N/m")
    vmgrasp.Profile.parse(text, "edited")
    # a key the base leaves out goes to the end of its section; a table value is refused
    text = set_values(base, {"hand.disabled_actuators_test": 1.0})
    assert read_value(text, "hand.disabled_actuators_test") == 1.0
    with pytest.raises(ProfileEditError, match="controller.nosuch|not in the profile"):
        read_value(base, "controller.nosuch")
    # a key of a dotted section: the object-centric profiles' [parameters.grip]
    grip = set_values(base, {"parameters.grip.squeeze_depth": 0.006})
    assert read_value(grip, "parameters.grip.squeeze_depth") == 0.006
    assert read_value(grip, "parameters.grip.start_s") == read_value(base, "parameters.grip.start_s")
    assert next(s for s in grip.splitlines() if s.startswith("squeeze_depth")).split("#", 1)[1].startswith(" m: the object model")
    vmgrasp.Profile.parse(grip, "edited")
    with pytest.raises(ValueError, match="parameters.grip.squeeze_depth"):  # the parser sees the edit
        vmgrasp.Profile.parse(set_values(base, {"parameters.grip.squeeze_depth": -0.001}), "edited")


def test_trial_seeds_differ_by_each_part_and_repeat():
    s = trial_seed(1, 2, "metal_can", 3)
    assert s == trial_seed(1, 2, "metal_can", 3)
    assert len({s, trial_seed(2, 2, "metal_can", 3), trial_seed(1, 3, "metal_can", 3),
                trial_seed(1, 2, "glass", 3), trial_seed(1, 2, "metal_can", 4)}) == 5


BAD = [
    ("[study]\n", '[study]\nbogus = 1\n', "study.bogus"),
    (f'profile = "{BASE}"', 'profile = "/nonexistent/p.toml"', "study.profile"),
    ("seed = 7", "seed = -1", "study.seed"),
    ("trials = 1", "trials = 0", "study.trials"),
    ('key = "parameters.base_stiffness"', 'key = "parameters.base_stifness"', "vary[0].key"),
    ("values = [0.1, 0.6]", "values = []", "vary[0] (parameters.base_stiffness).values"),
    ("range = [0.25, 4.0]", "range = [4.0, 0.25]", "vary[1] (parameters.phalanx_ratio).range"),
    ("steps = 2\n", "", "vary[1] (parameters.phalanx_ratio).steps"),
    ("log = true", "log = 1", "vary[1] (parameters.phalanx_ratio).log"),
    ("[objects]", '[design]\nkind = "sweep"\n[objects]', "design.kind"),
    ("[objects]", '[design]\nkind = "random"\n[objects]', "budget.points"),
    ("[objects]", '[design]\nsampler = "tpe"\n[objects]', "design.sampler"),
    ('names = ["medicine_tube", "printed_cylinder"]', 'names = ["medicine_tube", "tennis_bal"]', "objects"),
    ('names = ["medicine_tube", "printed_cylinder"]', 'names = ["tennis_ball"]', "objects"),
    ("randomise = true", "mass_range = [1.2, 0.8]", "uncertainty.mass_range"),
    ("randomise = true", "randomize = true", "uncertainty.randomize"),
    ("close_s = 1.5", "closing_s = 1.5", "protocol.closing_s"),
    ("[objective]", "[testbed]\nkp = 2\n[objective]", "testbed.kp"),
    ("[objective]", '[testbed]\nactuator_kp_scale = "high"\n[objective]', "testbed.actuator_kp_scale"),
    ("close_s = 1.5", 'close_s = "short"', "protocol.close_s"),
    ("shake_axes = [[0.0, 0.0, 1.0]]", "shake_axes = 1.0", "protocol.shake_axes"),
    ('aggregate = "worst"', 'aggregate = "median"', "objective.aggregate"),
    ('aggregate = "worst"', 'aggregate = "worst"\n[budget]\npoints = 3', "budget.points"),
    ("[objective]", "[extra]\n[objective]", "extra"),
    ('aggregate = "worst"', 'aggregate = "worst"\ngrip_weight = "high"', "objective.grip_weight"),
    ('aggregate = "worst"', 'aggregate = "worst"\nslip_weight = -1.0', "objective.slip_weight"),
    ('aggregate = "worst"', 'aggregate = "worst"\n[budget]\nseconds = 0', "budget.seconds"),
    ('names = ["medicine_tube", "printed_cylinder"]', 'file = "nonexistent_objects.toml"', "objects.file"),
    ("[objects]", '[design]\nkind = "optimise"\nsampler = "cmaes"\n[objects]', "vary[0] (parameters.base_stiffness).values"),
    ("[objects]", '[design]\nwarm_start = "."\n[objects]', "design.warm_start"),
]


@pytest.mark.parametrize("old,new,key", BAD, ids=[b[2] for b in BAD])
def test_bad_study_files_are_rejected_naming_the_key(tmp_path, old, new, key):
    assert old in TINY
    path = _write(tmp_path / "bad.toml", TINY.replace(old, new, 1))
    with pytest.raises(StudyError) as e:
        load_study(path)
    assert f"{path}: {key}" in str(e.value)


def test_cli_rejects_a_bad_study_file_naming_the_key(tmp_path):
    path = _write(tmp_path / "bad.toml", TINY.replace('aggregate = "worst"', 'aggregate = "median"'))
    out = subprocess.run([sys.executable, "-m", "vmgrasp.study", "run", str(path), "--workers", "1"],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert "objective.aggregate" in out.stderr and "median" in out.stderr


def test_optimise_design_replays_on_resume(tmp_path):
    """TPE, 3 points in batches of 2, one object: interrupted after one trial, resumed, the
    points asked are those of an uninterrupted run (the sampler replays the same history)."""
    text = TINY.replace('names = ["medicine_tube", "printed_cylinder"]', 'names = ["medicine_tube"]')
    text = text.replace("values = [0.1, 0.6]", "range = [0.05, 0.6]\nlog = true").replace("steps = 2\n", "")
    text += '\n[design]\nkind = "optimise"\nsampler = "tpe"\nbatch = 2\n\n[budget]\npoints = 3\n'
    study = load_study(_write(tmp_path / "opt.toml", text))
    full = run_study(study, tmp_path / "full", workers=1, progress=False)
    part = run_study(study, tmp_path / "part", workers=1, progress=False, max_trials=1)
    assert len(read_rows(part / "trials.csv")[1]) == 1
    run_study(study, part, workers=1, progress=False)
    a, b = read_rows(full / "trials.csv")[1], read_rows(part / "trials.csv")[1]
    assert len(a) == 3 and _comparable(a) == _comparable(b)
    assert len({r["parameters.base_stiffness"] for r in a}) == 3


def _warm_pair(tmp_path):
    """A `worst` TPE study of 2 points on one object, and a `mean` study of 3 points that
    warm-starts from its results."""
    text = TINY.replace('names = ["medicine_tube", "printed_cylinder"]', 'names = ["medicine_tube"]')
    text = text.replace("values = [0.1, 0.6]", "range = [0.05, 0.6]\nlog = true").replace("steps = 2\n", "")
    worst = text + '\n[design]\nkind = "optimise"\nbatch = 2\n\n[budget]\npoints = 2\n'
    mean = (text.replace('name = "tiny"', 'name = "tiny-mean"').replace('aggregate = "worst"', 'aggregate = "mean"')
            + '\n[design]\nkind = "optimise"\nbatch = 2\nwarm_start = "worst-results"\n\n[budget]\npoints = 3\n')
    return load_study(_write(tmp_path / "worst.toml", worst)), mean


def test_warm_start_copies_the_other_studys_points_and_runs_only_new_ones(tmp_path):
    """The `mean` study begins with the `worst` study's 2 points: their rows copied as they ran
    (the same seeds, the same wall times: not rerun), its sampler told them, and only its third
    point run (max_trials = 1 suffices), not one of the source's again (its sampler, seeded
    alike, would repeat them); a rerun adds nothing; the report says so."""
    from vmgrasp.study.design import Optimiser

    worst, mean_text = _warm_pair(tmp_path)
    w_out = run_study(worst, tmp_path / "worst-results", workers=1, progress=False)
    mean = load_study(_write(tmp_path / "mean.toml", mean_text))
    assert mean.warm_start == (tmp_path / "worst-results").resolve()
    m_out = run_study(mean, tmp_path / "mean-results", workers=1, progress=False, max_trials=1)
    w_rows, m_rows = read_rows(w_out / "trials.csv")[1], read_rows(m_out / "trials.csv")[1]
    assert len(w_rows) == 2 and len(m_rows) == 3
    copied = sorted((r for r in m_rows if r["point"] < 2), key=_trial_key)
    assert [dict(r, study="tiny") for r in copied] == sorted(w_rows, key=_trial_key)
    assert {r["study"] for r in m_rows} == {"tiny-mean"}
    assert all(r["seed"] == trial_seed(7, r["point"], r["object"], r["trial"]) for r in m_rows)
    new = [r for r in m_rows if r["point"] == 2]
    assert len(new) == 1 and new[0]["error"] is None
    assert new[0]["parameters.base_stiffness"] not in {r["parameters.base_stiffness"] for r in w_rows}

    run_study(mean, m_out, workers=1, progress=False)
    assert len(read_rows(m_out / "trials.csv")[1]) == 3
    md = write_report(m_out).read_text()
    assert "Warm-started" in md and "points 0–1" in md and "worst-results" in md

    # the sampler is told the copied points before it asks: the next is Optuna's trial 2
    opt = Optimiser(mean, warm_points=len(w_rows))
    for r in w_rows:
        opt.add({k: r[k] for k in mean.keys}, float(r["score"]))
    assert [t.value for t in opt.study.trials] == [float(r["score"]) for r in w_rows]
    opt.ask()
    assert opt.study.trials[-1].number == 2


def test_validating_a_warm_started_study_copies_the_sources_validation_of_its_points(tmp_path):
    """The source's validation rows of the base profile and of a candidate taken from the source
    are copied (as they ran: the validation draws do not depend on the study's points); a new
    point is run."""
    worst, mean_text = _warm_pair(tmp_path)
    w_out = run_study(worst, tmp_path / "worst-results", workers=1, progress=False)
    validate_study(worst, w_out, top=2, draws=1, workers=1, progress=False)
    w_val = {_trial_key(r): r for r in read_rows(w_out / "validation.csv")[1]}
    assert sorted(p for p, _, _ in w_val) == [-1, 0, 1]
    mean = load_study(_write(tmp_path / "mean.toml", mean_text))
    m_out = run_study(mean, tmp_path / "mean-results", workers=1, progress=False)
    validate_study(mean, m_out, top=3, draws=1, workers=1, progress=False)
    m_val = read_rows(m_out / "validation.csv")[1]
    assert sorted(r["point"] for r in m_val) == [-1, 0, 1, 2]
    for r in m_val:
        if r["point"] < 2:
            assert dict(r, study="tiny") == w_val[_trial_key(r)]  # wall time too: copied, not rerun
        else:
            assert r["study"] == "tiny-mean" and r["seed"] == validation_seed(7, r["object"], 0) and r["error"] is None


@pytest.mark.parametrize("old,new,what", [
    ("randomise = true", "randomise = false", "[uncertainty]"),
    ("seed = 7", "seed = 8", "study.seed"),
    ("trials = 1", "trials = 2", "study.trials"),
    ("range = [0.25, 4.0]", "range = [0.25, 3.0]", "[vary]"),
    ('warm_start = "worst-results"', 'warm_start = "no-such-results"', "no trials.csv"),
])
def test_warm_start_from_other_trials_is_rejected_before_anything_runs(tmp_path, old, new, what):
    worst, mean_text = _warm_pair(tmp_path)
    run_study(worst, tmp_path / "worst-results", workers=1, progress=False, max_trials=0)
    (tmp_path / "worst-results" / "trials.csv").write_text("")  # a results folder (no trial needed)
    assert old in mean_text
    path = _write(tmp_path / "mean.toml", mean_text.replace(old, new, 1))
    with pytest.raises(StudyError) as e:
        load_study(path)
    assert f"{path}: design.warm_start" in str(e.value) and what in str(e.value)


def test_a_warm_start_whose_rows_are_not_their_studys_is_refused_leaving_the_results_as_they_were(tmp_path):
    worst, mean_text = _warm_pair(tmp_path)
    w_out = run_study(worst, tmp_path / "worst-results", workers=1, progress=False)
    mean = load_study(_write(tmp_path / "mean.toml", mean_text))
    csv_text = (w_out / "trials.csv").read_text()
    seed = str(read_rows(w_out / "trials.csv")[1][-1]["seed"])
    (w_out / "trials.csv").write_text(csv_text.replace(f",{seed},", ",12345,"))  # the last point's row edited
    with pytest.raises(ResultsError, match="ran seed 12345"):
        run_study(mean, tmp_path / "mean-results", workers=1, progress=False)
    assert not read_rows(tmp_path / "mean-results" / "trials.csv")[1]


def _optimise_study(tmp_path, sampler):
    text = TINY.replace("values = [0.1, 0.6]", "range = [0.05, 0.6]\nlog = true").replace("steps = 2\n", "")
    text += f'\n[design]\nkind = "optimise"\nsampler = "{sampler}"\nbatch = 2\n\n[budget]\npoints = 8\n'
    return load_study(_write(tmp_path / f"{sampler}.toml", text))


@pytest.mark.parametrize("sampler", ["tpe", "cmaes"])
def test_optimisers_are_seeded_and_stay_in_range(tmp_path, sampler):
    """Both Optuna samplers, told a synthetic objective (no trials): the same seed asks the
    same points, every point within its (log) range."""
    from vmgrasp.study.design import Optimiser

    study = _optimise_study(tmp_path, sampler)

    def asked():
        opt, out = Optimiser(study), []
        for start in range(0, 8, 2):
            batch = {i: opt.ask() for i in range(start, start + 2)}
            for i, p in batch.items():
                opt.tell(i, -abs(p["parameters.base_stiffness"] - 0.2) - abs(p["parameters.phalanx_ratio"] - 1.0))
            out += batch.values()
        return out

    a, b = asked(), asked()
    assert a == b
    assert len({p["parameters.base_stiffness"] for p in a}) == 8
    for p in a:
        assert 0.05 <= p["parameters.base_stiffness"] <= 0.6
        assert 0.25 <= p["parameters.phalanx_ratio"] <= 4.0


def test_random_design_is_seeded_and_in_range(tmp_path):
    from vmgrasp.study.design import points_of

    text = TINY.replace("values = [0.1, 0.6]", "values = [0.1, 0.6, 1.0]").replace("steps = 2\n", "")
    text += '\n[design]\nkind = "random"\n\n[budget]\npoints = 20\n'
    study = load_study(_write(tmp_path / "random.toml", text))
    a, b = points_of(study), points_of(study)
    assert a == b and len(a) == 20
    assert {p["parameters.base_stiffness"] for p in a} == {0.1, 0.6, 1.0}
    ps = [p["parameters.phalanx_ratio"] for p in a]
    assert all(0.25 <= v <= 4.0 for v in ps)
    # log-uniform: about half the draws below the geometric mean 1.0
    assert 5 <= sum(v < 1.0 for v in ps) <= 15


@pytest.mark.parametrize("path", sorted((REPO / "studies").glob("*.toml")) + sorted((REPO / "studies" / "small").glob("*.toml")), ids=lambda p: p.name)
def test_every_committed_study_file_loads(path):
    """A study file in studies/ is read as `python -m vmgrasp.study run` reads it: its keys, its
    base profile, and every varied key present in that profile (load_study's checks)."""
    study = load_study(path)
    # named after its file (studies/small/X.toml: small_X), so that results folders do not collide
    assert study.name in (path.stem, f"{path.parent.name}_{path.stem}"), (study.name, path)
