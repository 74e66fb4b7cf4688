"""The thesis' test objects (Tables 4.2-4.4, 5.1-5.3) as primitives; loader with validation.

Each object has two descriptions:

* ``model``: what the controller is told (the object-centric controllers' primitive, in the
  ``--object`` syntax: ``cylinder`` radius/half_length, ``sphere`` radius, ``box``
  half_extents [t, w, h]); the placement policy uses it too;
* ``parts``: the physical geometry (one or more primitives), default = the model.

Frames follow the controllers' object frame (= the hand's URDF frame at placement): a
cylinder's axis is the object's x axis; a box's half extents are along x (thickness, thumb to
index), y (width, palm normal) and z (height, along the fingers). Part positions are in that
frame, relative to the point the placement policy puts at the grasp position.

Sizes in m, masses in kg, friction is MuJoCo's sliding coefficient of the pair (objects get
contact priority, so theirs is used).
"""

from __future__ import annotations

import dataclasses
import math
try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

OBJECTS_TOML = Path(__file__).with_name("objects.toml")

GRASPS = ("medium-wrap", "power-sphere", "lateral-pinch")
STRATEGIES = ("hand-centric", "object-centric")
MODEL_KINDS = ("cylinder", "sphere", "box")
PART_SHAPES = ("cylinder", "capsule", "sphere", "box", "ellipsoid")
#: The primitive each grasp's object-centric controller models.
GRASP_MODEL_KIND = {"medium-wrap": "cylinder", "power-sphere": "sphere", "lateral-pinch": "box"}


class ObjectsError(ValueError):
    """An invalid objects file; the message names the object and the key."""


@dataclass(frozen=True)
class Part:
    """One physical primitive of an object, in the object frame."""

    shape: str
    #: cylinder/capsule: (radius, half_length) with the axis along object x; sphere: (radius,);
    #: box: half extents (x, y, z); ellipsoid: semi-axes (x, y, z).
    size: Tuple[float, ...]
    pos: Tuple[float, float, float] = (0.0, 0.0, 0.0)

    def volume(self) -> float:
        s = self.size
        if self.shape == "cylinder":
            return math.pi * s[0] ** 2 * 2 * s[1]
        if self.shape == "capsule":
            return math.pi * s[0] ** 2 * 2 * s[1] + 4 / 3 * math.pi * s[0] ** 3
        if self.shape == "sphere":
            return 4 / 3 * math.pi * s[0] ** 3
        if self.shape == "box":
            return 8 * s[0] * s[1] * s[2]
        if self.shape == "ellipsoid":
            return 4 / 3 * math.pi * s[0] * s[1] * s[2]
        raise ObjectsError(f"unknown part shape {self.shape!r}")

    def scaled(self, factor: float) -> "Part":
        return Part(self.shape, tuple(v * factor for v in self.size), tuple(v * factor for v in self.pos))

    def extent(self) -> float:
        """Radius of a sphere about the object origin that contains the part (m)."""
        if self.shape == "cylinder":
            r = math.hypot(self.size[0], self.size[1])
        elif self.shape == "capsule":
            r = self.size[0] + self.size[1]
        elif self.shape == "sphere":
            r = self.size[0]
        else:
            r = math.sqrt(sum(v * v for v in self.size))
        return r + math.sqrt(sum(v * v for v in self.pos))


@dataclass(frozen=True)
class TestObject:
    """One test object."""

    __test__ = False  # not a pytest class

    name: str
    label: str
    grasp: str
    #: The told primitive: {"kind": ..., "radius" | "half_length" | "half_extents": ...}.
    model: Dict[str, object]
    parts: Tuple[Part, ...]
    mass: float
    friction: float
    table: str = ""
    note: str = ""
    #: The thesis' real-hand scores: strategy -> {"shaking": int, "manual": int}.
    thesis: Dict[str, Dict[str, int]] = field(default_factory=dict)
    #: Contact dimensionality for the object's geoms (3: sliding friction; 4: + torsional).
    condim: int = 3

    @property
    def kind(self) -> str:
        return str(self.model["kind"])

    def object_spec(self) -> str:
        """The told model in the controllers' ``--object`` syntax (no position)."""
        m = self.model
        if m["kind"] == "cylinder":
            return f"cylinder:radius={m['radius']:.6g},half_length={m['half_length']:.6g}"
        if m["kind"] == "sphere":
            return f"sphere:radius={m['radius']:.6g}"
        t, w, h = m["half_extents"]  # type: ignore[misc]
        return f"box:half_extents={t:.6g}/{w:.6g}/{h:.6g}"

    def volume(self) -> float:
        return sum(p.volume() for p in self.parts)

    def extent(self) -> float:
        return max(p.extent() for p in self.parts)

    def with_physical(
        self,
        *,
        size_factor: float = 1.0,
        mass: Optional[float] = None,
        friction: Optional[float] = None,
    ) -> "TestObject":
        """The same told model with a different real object: parts scaled about the object
        origin by ``size_factor``, and/or another mass or friction."""
        return dataclasses.replace(
            self,
            parts=tuple(p.scaled(size_factor) for p in self.parts),
            mass=self.mass if mass is None else mass,
            friction=self.friction if friction is None else friction,
        )

    def with_model(self, **sizes: object) -> "TestObject":
        """The same real object with a different told model (e.g. a wrong radius)."""
        model = dict(self.model)
        model.update(sizes)
        _check_model(self.name, model)
        return dataclasses.replace(self, model=model)


def _num(name: str, key: str, value: object, *, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ObjectsError(f"object {name!r}: {key} must be a number, not {value!r}")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        raise ObjectsError(f"object {name!r}: {key} must be a positive finite number, not {value!r}")
    return v


def _vec(name: str, key: str, value: object, n: int, *, positive: bool = True) -> Tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ObjectsError(f"object {name!r}: {key} must be a list of {n} numbers, not {value!r}")
    return tuple(_num(name, f"{key}[{i}]", v, positive=positive) for i, v in enumerate(value))


def _check_model(name: str, model: Dict[str, object]) -> Dict[str, object]:
    kind = model.get("kind")
    if kind not in MODEL_KINDS:
        raise ObjectsError(f"object {name!r}: model.kind must be one of {MODEL_KINDS}, not {kind!r}")
    allowed = {"cylinder": {"kind", "radius", "half_length"}, "sphere": {"kind", "radius"}, "box": {"kind", "half_extents"}}[
        kind
    ]
    extra = set(model) - allowed
    if extra:
        raise ObjectsError(f"object {name!r}: model keys {sorted(extra)} do not apply to a {kind}")
    out: Dict[str, object] = {"kind": kind}
    if kind in ("cylinder", "sphere"):
        out["radius"] = _num(name, "model.radius", model.get("radius"))
    if kind == "cylinder":
        out["half_length"] = _num(name, "model.half_length", model.get("half_length"))
    if kind == "box":
        out["half_extents"] = list(_vec(name, "model.half_extents", model.get("half_extents"), 3))
    return out


def _model_part(model: Dict[str, object]) -> Part:
    kind = model["kind"]
    if kind == "cylinder":
        return Part("cylinder", (float(model["radius"]), float(model["half_length"])))  # type: ignore[arg-type]
    if kind == "sphere":
        return Part("sphere", (float(model["radius"]),))  # type: ignore[arg-type]
    return Part("box", tuple(model["half_extents"]))  # type: ignore[arg-type]


def _parse_part(name: str, i: int, raw: object) -> Part:
    key = f"parts[{i}]"
    if not isinstance(raw, dict):
        raise ObjectsError(f"object {name!r}: {key} must be a table")
    shape = raw.get("shape")
    if shape not in PART_SHAPES:
        raise ObjectsError(f"object {name!r}: {key}.shape must be one of {PART_SHAPES}, not {shape!r}")
    allowed = {"shape", "pos"} | (
        {"radius", "half_length"} if shape in ("cylinder", "capsule") else {"radius"} if shape == "sphere" else {"half_extents"} if shape == "box" else {"semi_axes"}
    )
    extra = set(raw) - allowed
    if extra:
        raise ObjectsError(f"object {name!r}: {key} keys {sorted(extra)} do not apply to a {shape}")
    if shape in ("cylinder", "capsule"):
        size: Tuple[float, ...] = (_num(name, f"{key}.radius", raw.get("radius")), _num(name, f"{key}.half_length", raw.get("half_length")))
    elif shape == "sphere":
        size = (_num(name, f"{key}.radius", raw.get("radius")),)
    elif shape == "box":
        size = _vec(name, f"{key}.half_extents", raw.get("half_extents"), 3)
    else:
        size = _vec(name, f"{key}.semi_axes", raw.get("semi_axes"), 3)
    pos = _vec(name, f"{key}.pos", raw.get("pos", [0.0, 0.0, 0.0]), 3, positive=False)
    return Part(str(shape), size, pos)  # type: ignore[arg-type]


def _parse_scores(name: str, raw: object) -> Dict[str, Dict[str, int]]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ObjectsError(f"object {name!r}: thesis must be a table")
    out: Dict[str, Dict[str, int]] = {}
    for strategy, scores in raw.items():
        if strategy not in STRATEGIES:
            raise ObjectsError(f"object {name!r}: thesis.{strategy}: strategy must be one of {STRATEGIES}")
        if not isinstance(scores, dict) or set(scores) != {"shaking", "manual"}:
            raise ObjectsError(f"object {name!r}: thesis.{strategy} must have exactly 'shaking' and 'manual'")
        for k, v in scores.items():
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 5:
                raise ObjectsError(f"object {name!r}: thesis.{strategy}.{k} must be an integer score 0..5, not {v!r}")
        out[strategy] = dict(scores)
    return out


KNOWN_KEYS = {"name", "label", "grasp", "table", "note", "model", "parts", "mass", "friction", "thesis", "condim"}


def parse_object(raw: Dict[str, object]) -> TestObject:
    """Validates one ``[[object]]`` table."""
    name = raw.get("name")
    if not isinstance(name, str) or not name.isidentifier():
        raise ObjectsError(f"object name must be an identifier-like string, not {name!r}")
    extra = set(raw) - KNOWN_KEYS
    if extra:
        raise ObjectsError(f"object {name!r}: unknown keys {sorted(extra)}")
    grasp = raw.get("grasp")
    if grasp not in GRASPS:
        raise ObjectsError(f"object {name!r}: grasp must be one of {GRASPS}, not {grasp!r}")
    model_raw = raw.get("model")
    if not isinstance(model_raw, dict):
        raise ObjectsError(f"object {name!r}: model must be a table")
    model = _check_model(name, model_raw)
    if model["kind"] != GRASP_MODEL_KIND[grasp]:  # type: ignore[index]
        raise ObjectsError(f"object {name!r}: a {grasp} object is modelled as a {GRASP_MODEL_KIND[grasp]}, not a {model['kind']}")  # type: ignore[index]
    parts_raw = raw.get("parts")
    if parts_raw is None:
        parts = (_model_part(model),)
    else:
        if not isinstance(parts_raw, list) or not parts_raw:
            raise ObjectsError(f"object {name!r}: parts must be a non-empty list of tables")
        parts = tuple(_parse_part(name, i, p) for i, p in enumerate(parts_raw))
    mass = _num(name, "mass", raw.get("mass"))
    if mass > 5.0:
        raise ObjectsError(f"object {name!r}: mass {mass} kg is implausible for a hand-held object (> 5 kg)")
    friction = _num(name, "friction", raw.get("friction"))
    if friction > 3.0:
        raise ObjectsError(f"object {name!r}: friction {friction} is implausible (> 3)")
    condim = raw.get("condim", 3)
    if condim not in (1, 3, 4, 6):
        raise ObjectsError(f"object {name!r}: condim must be 1, 3, 4 or 6, not {condim!r}")
    obj = TestObject(
        name=name,
        label=str(raw.get("label", name)),
        grasp=str(grasp),
        model=model,
        parts=parts,
        mass=mass,
        friction=friction,
        table=str(raw.get("table", "")),
        note=str(raw.get("note", "")),
        thesis=_parse_scores(name, raw.get("thesis")),
        condim=int(condim),  # type: ignore[arg-type]
    )
    density = mass / obj.volume()
    if not 5.0 <= density <= 20000.0:
        raise ObjectsError(f"object {name!r}: mean density {density:.0f} kg/m3 is implausible (mass {mass} kg)")
    return obj


def load_objects(path: Optional[Path | str] = None) -> List[TestObject]:
    """Loads and validates the objects file (default: the packaged ``objects.toml``)."""
    p = Path(path) if path is not None else OBJECTS_TOML
    with open(p, "rb") as f:
        try:
            doc = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise ObjectsError(f"{p}: {e}") from e
    raw_objects = doc.get("object")
    if not isinstance(raw_objects, list) or not raw_objects:
        raise ObjectsError(f"{p}: no [[object]] tables")
    objects = [parse_object(o) for o in raw_objects]
    seen: Dict[str, int] = {}
    for o in objects:
        if o.name in seen:
            raise ObjectsError(f"{p}: object name {o.name!r} appears twice")
        seen[o.name] = 1
    return objects


def objects_by_name(objects: Sequence[TestObject]) -> Dict[str, TestObject]:
    return {o.name: o for o in objects}


def select(objects: Sequence[TestObject], *, grasp: Optional[str] = None, names: Optional[Sequence[str]] = None) -> List[TestObject]:
    """Objects of one grasp and/or with the given names (unknown names are an error)."""
    out = list(objects)
    if grasp is not None:
        out = [o for o in out if o.grasp == grasp]
    if names:
        by = objects_by_name(out)
        missing = [n for n in names if n not in by]
        if missing:
            raise ObjectsError(f"unknown objects {missing} (grasp {grasp}); known: {sorted(by)}")
        out = [by[n] for n in names]
    return out
