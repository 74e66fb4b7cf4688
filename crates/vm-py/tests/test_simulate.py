"""`vmgrasp.simulate` against `hand-daemon sim --json` (the built binary, same Rust code)."""

import math

import numpy as np
import pytest

import vmgrasp
from conftest import CONFIGS, run_sim_json

TOL = 1e-12


def assert_same_run(sim, ref):
    """Final q, commands and energy of a Simulation equal the binary's JSON (to 1e-12; they are
    in fact bit-identical, which the first assertions check)."""
    s = sim.summary
    assert s["steps"] == ref["steps"] == len(sim.time)
    assert s["final_q"] == ref["final_q"], "final_q differs"
    assert s["commands"] == ref["commands"], "commands differ"
    assert s["energy_j"] == ref["energy_j"], "energy differs"
    for i, name in enumerate(sim.joint_names):
        assert abs(sim.final_q[i] - ref["final_q"][name]) <= TOL
    for i, name in enumerate(sim.actuator_names):
        assert abs(sim.final_commands[i] - ref["commands"][name]) <= TOL
    assert abs(sim.energy[-1] - ref["energy_j"]) <= TOL
    for key in ("controller", "duration_s", "tick_s", "substeps", "integrator", "settle_time_s",
                "final_max_speed_rad_s", "max_penetration_m", "final_clearance_m", "object"):
        assert s[key] == ref[key], key


def test_arrays_and_summary_agree():
    sim = vmgrasp.simulate(CONFIGS / "hand-centric_lateral-pinch.toml", duration=1.0)
    n = 125
    assert sim.time.shape == (n,) and sim.q.shape == (n, 24)
    assert sim.commands.shape == (n, 20) and sim.energy.shape == (n,)
    np.testing.assert_array_equal(sim.time, np.arange(n) * 0.008)
    assert [sim.summary["final_q"][j] for j in sim.joint_names] == list(sim.final_q)
    assert [sim.summary["commands"][a] for a in sim.actuator_names] == list(sim.final_commands)
    assert sim.summary["energy_j"] == sim.energy[-1]
    assert sim.summary["controller"] == "hand-centric lateral-pinch"
    assert sim.tick_s == 0.008


def test_default_duration_object_centric():
    sim = vmgrasp.simulate(vmgrasp.Profile.load(CONFIGS / "object-centric_lateral-pinch.toml"))
    assert sim.summary["duration_s"] == pytest.approx(15.0)
    assert len(sim.time) == 1875
    assert sim.summary["max_penetration_m"] < 0.005
    assert all(math.isfinite(v) for v in sim.energy)


@pytest.mark.parametrize(
    "profile, args",
    [
        # A full 15 s object-centric run (the default duration), as the benchmark runs it.
        ("object-centric_medium-wrap.toml", {}),
        ("object-centric_power-sphere.toml", {"object": "sphere:radius=0.03,position=0/-0.06/0.33", "duration": 2.0}),
        ("hand-centric_medium-wrap.toml", {"duration": 4.0}),
        ("feedback_medium-wrap.toml", {"duration": 1.0}),
        ("object-centric_medium-wrap.toml", {"object": "box:half_extents=0.015/0.065/0.05", "auto": True, "duration": 1.0}),
    ],
)
def test_final_values_equal_hand_daemon_sim(hand_daemon, profile, args):
    path = CONFIGS / profile
    cli = ["--profile", path]
    if "object" in args:
        cli += ["--object", args["object"]]
    if "duration" in args:
        cli += ["--duration", repr(args["duration"])]
    if args.get("auto"):
        cli += ["--auto"]
    ref = run_sim_json(hand_daemon, *cli)
    sim = vmgrasp.simulate(path, **args)
    assert_same_run(sim, ref)


def test_simulate_errors():
    with pytest.raises(vmgrasp.ProfileError, match="no-such.toml"):
        vmgrasp.simulate(CONFIGS / "no-such.toml")
    with pytest.raises(vmgrasp.ObjectError, match="radius"):
        vmgrasp.simulate(CONFIGS / "object-centric_power-sphere.toml", object="sphere:radius=-1")
    with pytest.raises(ValueError, match="duration"):
        vmgrasp.simulate(CONFIGS / "hand-centric_medium-wrap.toml", duration=-1.0)
    with pytest.raises(ValueError, match="duration"):
        vmgrasp.simulate(CONFIGS / "hand-centric_medium-wrap.toml", duration=float("nan"))
    with pytest.raises(TypeError):
        vmgrasp.simulate(42)
