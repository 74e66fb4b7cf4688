"""The study file (TOML): what to vary, over which objects and random draws, and what to maximise.

```toml
[study]
name = "f-p-medium-wrap"                      # default: the file's stem
profile = "../configs/object-centric_medium-wrap.toml"   # base profile (relative: to this file)
seed = 1
trials = 1                                    # per point and object

[[vary]]                                      # one table per parameter, by its profile key
key = "parameters.finger_ratio"
values = [0.33, 1.0, 3.0]                     # a list ...
[[vary]]
key = "parameters.phalanx_ratio"
range = [0.1, 10.0]                           # ... or a range (grid: with `steps`)
steps = 5
log = true

[design]
kind = "grid"                                 # "grid" | "random" | "optimise"
sampler = "tpe"                               # optimise: "tpe" | "cmaes"
batch = 2                                     # optimise: points asked and told together
warm_start = "results/robust-worst_medium-wrap"  # optimise: another study's results (relative:
                                              # to this file) on the same trials, its points
                                              # this study's first (:mod:`.warm_start`)

[objects]
grasp = "medium-wrap"                         # and/or names = [...]; file = "objects.toml"

[uncertainty]                                 # the bench's randomisation (bench.RANDOMISE_DEFAULTS)
randomise = true                              # the bench's --randomise defaults, or each of:
# position_noise = 0.01 (m), size_noise = 0.1, mass_range = [0.8, 1.25], friction_range = [0.8, 1.2]

[protocol]                                    # ProtocolConfig: quick = true, then any field
quick = true

[testbed]                                     # ModelOptions fields (e.g. actuator_kp_scale); actuation follows the profile's [actuation] mode

[objective]
aggregate = "mean"                            # "mean" | "worst" (min over objects and trials)
slip_weight = 0.0                             # subtracted per mm of mean max slip
grip_weight = 0.0                             # subtracted per N of mean held grip force
                                              # (grip_held_total_N; < 0 rewards grip)

[budget]
points = 20                                   # random/optimise: points to run; grid: a cap
seconds = 3600                                # stop starting trials after this (resume later)
```

Every key is checked; a bad file raises :class:`StudyError` naming the file and the dotted key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

DESIGNS = ("grid", "random", "optimise")
SAMPLERS = ("tpe", "cmaes")
AGGREGATES = ("mean", "worst")
#: The bench's randomisation options and their kinds (bench.RANDOMISE_DEFAULTS has the values).
UNCERTAINTY_KEYS = {"position_noise": "number", "size_noise": "number", "mass_range": "range", "friction_range": "range"}


class StudyError(ValueError):
    """An invalid study file: ``<file>: <dotted key>: <what is wrong>``."""


@dataclass(frozen=True)
class Parameter:
    """One varied profile value."""

    #: Dotted profile key, e.g. ``parameters.base_stiffness``.
    key: str
    #: Explicit values (grid / random draw / optimise categorical), or None for a range.
    values: Optional[Tuple[Any, ...]] = None
    low: Optional[float] = None
    high: Optional[float] = None
    log: bool = False
    #: Grid points over the range.
    steps: Optional[int] = None
    integer: bool = False

    def grid_values(self) -> Tuple[Any, ...]:
        if self.values is not None:
            return self.values
        assert self.low is not None and self.high is not None and self.steps is not None
        n = self.steps
        if n == 1:
            vals = [self.low]
        elif self.log:
            vals = [math.exp(math.log(self.low) + i * (math.log(self.high) - math.log(self.low)) / (n - 1)) for i in range(n)]
        else:
            vals = [self.low + i * (self.high - self.low) / (n - 1) for i in range(n)]
        # 12 significant digits: the grid's 0.1 … 10 prints as 0.1, 0.316227766017, 1, …
        vals = [float(f"{v:.12g}") for v in vals]
        return tuple(int(round(v)) for v in vals) if self.integer else tuple(vals)


@dataclass
class Study:
    """A parsed, validated study file."""

    path: Path
    name: str
    profile: Path
    seed: int
    trials: int
    parameters: List[Parameter]
    design: str = "grid"
    sampler: str = "tpe"
    batch: int = 2
    #: Results folder of a study on the same trials whose points become this one's first
    #: (copied, not rerun; :mod:`.warm_start`). Optimise designs only.
    warm_start: Optional[Path] = None
    object_names: Optional[List[str]] = None
    object_grasp: Optional[str] = None
    objects_file: Optional[Path] = None
    #: position_noise, size_noise, mass_range, friction_range (all present, bench semantics).
    uncertainty: Dict[str, Any] = field(default_factory=dict)
    #: ProtocolConfig: ``quick`` and field overrides.
    protocol: Dict[str, Any] = field(default_factory=dict)
    #: ModelOptions field overrides, passed through as they are.
    testbed: Dict[str, Any] = field(default_factory=dict)
    aggregate: str = "mean"
    slip_weight: float = 0.0
    grip_weight: float = 0.0
    budget_points: Optional[int] = None
    budget_seconds: Optional[float] = None

    @property
    def keys(self) -> List[str]:
        return [p.key for p in self.parameters]


def _err(path: Path, key: str, msg: str) -> StudyError:
    return StudyError(f"{path}: {key}: {msg}")


def _table(path: Path, doc: dict, key: str, allowed: Sequence[str]) -> dict:
    t = doc.get(key, {})
    if not isinstance(t, dict):
        raise _err(path, key, "must be a table")
    for k in t:
        if k not in allowed:
            raise _err(path, f"{key}.{k}", f"unknown key (known: {', '.join(allowed)})")
    return t


def _number(path: Path, key: str, v: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _err(path, key, f"must be a finite number, not {v!r}")
    if positive and v <= 0:
        raise _err(path, key, f"must be > 0, not {v!r}")
    if nonneg and v < 0:
        raise _err(path, key, f"must be >= 0, not {v!r}")
    return float(v)


def _int(path: Path, key: str, v: Any, *, minimum: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise _err(path, key, f"must be an integer, not {v!r}")
    if v < minimum:
        raise _err(path, key, f"must be >= {minimum}, not {v}")
    return v


def _str(path: Path, key: str, v: Any, choices: Optional[Sequence[str]] = None) -> str:
    if not isinstance(v, str) or not v:
        raise _err(path, key, f"must be a non-empty string, not {v!r}")
    if choices is not None and v not in choices:
        raise _err(path, key, f"must be one of {', '.join(repr(c) for c in choices)}, not {v!r}")
    return v


def _path(base: Path, path: Path, key: str, v: Any) -> Path:
    p = Path(_str(path, key, v))
    p = p if p.is_absolute() else (base / p)
    if not p.is_file():
        raise _err(path, key, f"no such file {p}")
    return p.resolve()


def _parameter(path: Path, i: int, t: Any, design: str) -> Parameter:
    where = f"vary[{i}]"
    if not isinstance(t, dict):
        raise _err(path, where, "must be a table ([[vary]])")
    allowed = ("key", "values", "range", "log", "steps", "integer")
    for k in t:
        if k not in allowed:
            raise _err(path, f"{where}.{k}", f"unknown key (known: {', '.join(allowed)})")
    if "key" not in t:
        raise _err(path, f"{where}.key", "missing (the profile key to vary, e.g. \"parameters.base_stiffness\")")
    key = _str(path, f"{where}.key", t["key"])
    if len(key.split(".")) < 2 or not all(key.split(".")):
        raise _err(path, f"{where}.key", f"must be <section>.<name> of the profile (the section may be dotted: parameters.grip.squeeze_depth), not {key!r}")
    where = f"vary[{i}] ({key})"
    log = t.get("log", False)
    if not isinstance(log, bool):
        raise _err(path, f"{where}.log", "must be true or false")
    integer = t.get("integer", False)
    if not isinstance(integer, bool):
        raise _err(path, f"{where}.integer", "must be true or false")
    has_values, has_range = "values" in t, "range" in t
    if has_values == has_range:
        raise _err(path, where, "needs exactly one of `values` (a list) and `range` ([low, high])")
    if has_values:
        vals = t["values"]
        if not isinstance(vals, list) or not vals:
            raise _err(path, f"{where}.values", "must be a non-empty list")
        for j, v in enumerate(vals):
            if isinstance(v, (list, dict)):
                raise _err(path, f"{where}.values[{j}]", f"must be a number, string or boolean, not {v!r}")
            if isinstance(v, float) and not math.isfinite(v):
                raise _err(path, f"{where}.values[{j}]", "must be finite")
        if len(set(map(repr, vals))) != len(vals):
            raise _err(path, f"{where}.values", "has repeated values")
        if "steps" in t:
            raise _err(path, f"{where}.steps", "only with `range`")
        if log and any(isinstance(v, bool) or not isinstance(v, (int, float)) or v <= 0 for v in vals):
            raise _err(path, f"{where}.log", "log scale needs positive numbers")
        return Parameter(key, values=tuple(vals), log=log, integer=integer)
    rng = t["range"]
    if not isinstance(rng, list) or len(rng) != 2:
        raise _err(path, f"{where}.range", f"must be [low, high], not {rng!r}")
    lo = _number(path, f"{where}.range[0]", rng[0])
    hi = _number(path, f"{where}.range[1]", rng[1])
    if not lo < hi:
        raise _err(path, f"{where}.range", f"needs low < high, not {rng!r}")
    if log and lo <= 0:
        raise _err(path, f"{where}.range", "log scale needs low > 0")
    steps = None
    if "steps" in t:
        steps = _int(path, f"{where}.steps", t["steps"], minimum=1)
    elif design == "grid":
        raise _err(path, f"{where}.steps", "missing: a grid over a range needs the number of steps")
    return Parameter(key, low=lo, high=hi, log=log, steps=steps, integer=integer)


def _uncertainty(path: Path, t: dict) -> Dict[str, Any]:
    from ..testbed.bench import RANDOMISE_DEFAULTS

    randomise = t.get("randomise", False)
    if not isinstance(randomise, bool):
        raise _err(path, "uncertainty.randomise", "must be true or false")
    out: Dict[str, Any] = {}
    for k, kind in UNCERTAINTY_KEYS.items():
        key = f"uncertainty.{k}"
        if k in t:
            v = t[k]
            if kind == "number":
                out[k] = _number(path, key, v, nonneg=True)
            else:
                if not isinstance(v, list) or len(v) != 2:
                    raise _err(path, key, f"must be [low, high] (factors), not {v!r}")
                lo, hi = (_number(path, key, x, positive=True) for x in v)
                if lo > hi:
                    raise _err(path, key, f"needs low <= high, not {v!r}")
                out[k] = (lo, hi)
        else:
            d = RANDOMISE_DEFAULTS[k]
            out[k] = d if randomise else ((1.0, 1.0) if isinstance(d, tuple) else 0.0)
    return out


def _like(path: Path, key: str, value: Any, default: Any, annotation: str = "") -> None:
    """``value`` has the type of the dataclass field's default (an integer for a float is
    fine), or for a None default the annotation's (``Optional[float]``: a number)."""
    if default is None:
        kind = str(annotation)
        if "float" in kind or "int" in kind:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise _err(path, key, f"must be a number ({kind}), not {value!r}")
        elif "str" in kind and not isinstance(value, str):
            raise _err(path, key, f"must be a string ({kind}), not {value!r}")
        return
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, (int, float)):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    elif isinstance(default, tuple):
        ok = isinstance(value, tuple) and len(value) == len(default) if default and not isinstance(default[0], tuple) else isinstance(value, tuple)
    else:
        ok = isinstance(value, type(default))
    if not ok:
        raise _err(path, key, f"must be like the default {default!r}, not {value!r}")


def _default(f: "dataclasses.Field") -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
        return f.default_factory()  # type: ignore[misc]
    return None


def _protocol(path: Path, t: dict) -> Dict[str, Any]:
    from ..testbed.protocol import ProtocolConfig

    fields = {f.name: f for f in dataclasses.fields(ProtocolConfig)}
    out: Dict[str, Any] = {}
    for k, v in t.items():
        key = f"protocol.{k}"
        if k == "quick":
            if not isinstance(v, bool):
                raise _err(path, key, "must be true or false")
        elif k not in fields or k == "record":
            raise _err(path, key, f"unknown key (ProtocolConfig has: quick, {', '.join(n for n in fields if n != 'record')})")
        out[k] = tuple(tuple(x) if isinstance(x, list) else x for x in v) if isinstance(v, list) else v
        if k != "quick":
            _like(path, key, out[k], _default(fields[k]), fields[k].type)
    try:
        protocol_config(out)
    except (TypeError, ValueError) as e:
        raise _err(path, "protocol", str(e)) from None
    return out


def protocol_config(protocol: Dict[str, Any]):
    """The :class:`ProtocolConfig` of a study's ``[protocol]`` table."""
    from ..testbed.protocol import ProtocolConfig

    p = dict(protocol)
    base = ProtocolConfig.quick() if p.pop("quick", False) else ProtocolConfig()
    return dataclasses.replace(base, **p)


def _testbed(path: Path, t: dict) -> Dict[str, Any]:
    from ..testbed.model import ModelOptions

    fields = [f.name for f in dataclasses.fields(ModelOptions)]
    for k in t:
        if k not in fields:
            raise _err(path, f"testbed.{k}", f"unknown key (ModelOptions has: {', '.join(fields)})")
    out = {k: tuple(v) if isinstance(v, list) else v for k, v in t.items()}
    mf = {f.name: f for f in dataclasses.fields(ModelOptions)}
    for k, v in out.items():
        _like(path, f"testbed.{k}", v, _default(mf[k]), mf[k].type)
    try:
        ModelOptions(**out)
    except (TypeError, ValueError) as e:
        raise _err(path, "testbed", str(e)) from None
    return out


def load_study(path) -> Study:
    """Reads and validates a study file. Raises :class:`StudyError` naming the key."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except OSError as e:
        raise StudyError(f"{path}: cannot read: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{path}: not valid TOML: {e}") from None
    return parse_study(doc, path)


def parse_study(doc: dict, path) -> Study:
    """Validates a decoded study file; ``path`` names it in errors and anchors relative paths."""
    path = Path(path)
    base = path.resolve().parent
    known = ("study", "vary", "design", "objects", "uncertainty", "protocol", "testbed", "objective", "budget")
    for k in doc:
        if k not in known:
            raise _err(path, k, f"unknown table (known: {', '.join(known)})")
    st = _table(path, doc, "study", ("name", "profile", "seed", "trials"))
    if "profile" not in st:
        raise _err(path, "study.profile", "missing (the base profile TOML)")
    profile = _path(base, path, "study.profile", st["profile"])
    name = _str(path, "study.name", st.get("name", path.stem))
    if any(c in name for c in "/\\") or name.startswith("."):
        raise _err(path, "study.name", f"must be usable as a folder name, not {name!r}")
    seed = _int(path, "study.seed", st.get("seed", 0), minimum=0)
    trials = _int(path, "study.trials", st.get("trials", 1), minimum=1)

    de = _table(path, doc, "design", ("kind", "sampler", "batch", "warm_start"))
    design = _str(path, "design.kind", de.get("kind", "grid"), DESIGNS)
    sampler = _str(path, "design.sampler", de.get("sampler", "tpe"), SAMPLERS)
    if "sampler" in de and design != "optimise":
        raise _err(path, "design.sampler", "only with kind = \"optimise\"")
    batch = _int(path, "design.batch", de.get("batch", 2), minimum=1)
    warm_start = None
    if "warm_start" in de:
        if design != "optimise":
            raise _err(path, "design.warm_start", "only with kind = \"optimise\"")
        warm_start = Path(_str(path, "design.warm_start", de["warm_start"]))
        warm_start = (warm_start if warm_start.is_absolute() else base / warm_start).resolve()
        if not (warm_start / "trials.csv").is_file():
            raise _err(path, "design.warm_start", f"{warm_start} has no trials.csv (a study's results folder)")

    vary = doc.get("vary")
    if not isinstance(vary, list) or not vary:
        raise _err(path, "vary", "missing: at least one [[vary]] table (key = the profile key, values or range)")
    params = [_parameter(path, i, t, design) for i, t in enumerate(vary)]
    seen = set()
    for i, p in enumerate(params):
        if p.key in seen:
            raise _err(path, f"vary[{i}].key", f"{p.key!r} is varied twice")
        seen.add(p.key)
    if design == "optimise" and sampler == "cmaes":
        for i, p in enumerate(params):
            if p.values is not None:
                raise _err(path, f"vary[{i}] ({p.key}).values", "CMA-ES needs ranges, not value lists (use sampler = \"tpe\")")
        if len(params) < 2:
            raise _err(path, "design.sampler", "CMA-ES needs at least two varied parameters (use \"tpe\")")

    ob = _table(path, doc, "objects", ("names", "grasp", "file"))
    names = ob.get("names")
    if names is not None:
        if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
            raise _err(path, "objects.names", "must be a non-empty list of object names")
        if len(set(names)) != len(names):
            raise _err(path, "objects.names", "has repeated names")
    grasp = ob.get("grasp")
    if grasp is not None:
        from ..testbed.objects import GRASPS

        grasp = _str(path, "objects.grasp", grasp, GRASPS)
    objects_file = _path(base, path, "objects.file", ob["file"]) if "file" in ob else None
    if names is None and grasp is None:
        raise _err(path, "objects", "needs `names` and/or `grasp`")

    un = _table(path, doc, "uncertainty", ("randomise",) + tuple(UNCERTAINTY_KEYS))
    uncertainty = _uncertainty(path, un)
    pt = doc.get("protocol", {})
    if not isinstance(pt, dict):
        raise _err(path, "protocol", "must be a table")
    protocol = _protocol(path, pt)
    tb = doc.get("testbed", {})
    if not isinstance(tb, dict):
        raise _err(path, "testbed", "must be a table")
    testbed = _testbed(path, tb)

    obj = _table(path, doc, "objective", ("aggregate", "slip_weight", "grip_weight"))
    aggregate = _str(path, "objective.aggregate", obj.get("aggregate", "mean"), AGGREGATES)
    slip_w = _number(path, "objective.slip_weight", obj.get("slip_weight", 0.0), nonneg=True)
    grip_w = _number(path, "objective.grip_weight", obj.get("grip_weight", 0.0))

    bu = _table(path, doc, "budget", ("points", "seconds"))
    points = _int(path, "budget.points", bu["points"], minimum=1) if "points" in bu else None
    seconds = _number(path, "budget.seconds", bu["seconds"], positive=True) if "seconds" in bu else None
    if design in ("random", "optimise") and points is None:
        raise _err(path, "budget.points", f"missing: a {design} design needs the number of points")
    if design == "grid" and points is not None:
        n = 1
        for p in params:
            n *= len(p.grid_values())
        if n > points:
            raise _err(path, "budget.points", f"the grid has {n} points, more than the budget's {points}")

    study = Study(
        path=path.resolve(), name=name, profile=profile, seed=seed, trials=trials, parameters=params,
        design=design, sampler=sampler, batch=batch, warm_start=warm_start, object_names=names, object_grasp=grasp,
        objects_file=objects_file, uncertainty=uncertainty, protocol=protocol, testbed=testbed,
        aggregate=aggregate, slip_weight=slip_w, grip_weight=grip_w, budget_points=points, budget_seconds=seconds,
    )
    _check_against_profile(study)
    _check_objects(study)
    if warm_start is not None:
        from .warm_start import check_same_trials  # it reads Study: imported here, not at the top

        check_same_trials(study, warm_start)
    return study


def _check_against_profile(study: Study) -> None:
    """Every varied key is one the base profile takes: present in it, or (a key it leaves
    at its default) accepted by ``vmgrasp.Profile.parse`` once set. A typo would otherwise
    be the same error in every trial."""
    from .profile_edit import ProfileEditError, has_key, set_values

    text = study.profile.read_text()
    for i, p in enumerate(study.parameters):
        if has_key(text, p.key):
            continue
        first = p.grid_values()[0] if (p.values is not None or p.steps) else p.low
        try:
            edited = set_values(text, {p.key: first})
            import vmgrasp

            vmgrasp.Profile.parse(edited, str(study.profile))
        except ImportError:
            raise _err(study.path, f"vary[{i}].key", f"{p.key!r} is not in the base profile {study.profile}") from None
        except (ProfileEditError, ValueError) as e:
            raise _err(study.path, f"vary[{i}].key", f"{p.key!r} is not in the base profile and setting it fails: {e}") from None


def _check_objects(study: Study) -> None:
    """The objects exist and are of the base profile's grasp (a profile drives one grasp)."""
    from .profile_edit import read_value

    objs = resolve_objects(study)
    if not objs:
        raise _err(study.path, "objects", "selects no object")
    grasp = read_value(study.profile.read_text(), "controller.grasp")
    for o in objs:
        if o.grasp != grasp:
            raise _err(study.path, "objects", f"{o.name} is a {o.grasp} object; the base profile {study.profile.name} is a {grasp} profile")


def resolve_objects(study: Study):
    """The study's test objects, in the file's order (names) or the objects file's (grasp)."""
    from ..testbed.objects import ObjectsError, load_objects, select

    try:
        objs = load_objects(study.objects_file)
        return select(objs, grasp=study.object_grasp, names=study.object_names)
    except ObjectsError as e:
        raise StudyError(f"{study.path}: objects: {e}") from None
