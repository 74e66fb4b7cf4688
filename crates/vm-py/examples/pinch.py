#!/usr/bin/env python3
"""vm-core's example `crates/vm-core/examples/pinch.rs`, rebuilt in Python.

A virtual mechanism on the Shadow hand: the virtual hand starts open, a spring pulls the thumb
tip onto a point on the index middle phalanx (the thesis' lateral pinch, reduced to its core),
and the hand's joint-limit deadzones keep it in range. Prints the distance and the energy as
the virtual hand closes, at the thesis' 125 Hz x 10 sub-steps, then five joint angles in the
same format as the Rust example (`cargo run --release -p vm-core --example pinch`).

    python crates/vm-py/examples/pinch.py
"""

import pathlib
import sys
import time

import numpy as np

import vmgrasp
from vmgrasp import Component, Coordinate, Data, System, virtual_mechanism as v

URDF = pathlib.Path(__file__).resolve().parents[3] / "urdf" / "shadow_hand_right.urdf"


def build(urdf=URDF):
    hand = vmgrasp.read_urdf(urdf)
    vm = hand.copy()
    for joint, (lower, upper) in vm.joint_limits():
        coord = f"{joint}_coord"
        vm.add_coordinate(coord, Coordinate.joint_subspace(joint))
        vm.add_component(f"{joint}_damper", Component.linear_damper(coord, 1e-4))
        vm.add_deadzone_springs(0.01, (lower, upper), coord)
    vm.add_gravity_compensation()
    system = System("pinch", hand, vm)
    system.add_coordinate("th position", Coordinate.frame_origin(v("rh_thtip")))
    system.add_coordinate("th target position", Coordinate.frame_point(v("rh_ffmiddle"), (0.012, 0.0, 0.0)))
    system.add_coordinate("th target dist", Coordinate.difference("th position", "th target position"))
    system.add_coordinate("th target norm", Coordinate.norm("th target dist"))
    system.add_component("th position spring", Component.linear_spring("th target norm", 0.5))
    system.add_component("th position damper", Component.linear_damper("th target norm", 0.1))
    system.add_coordinate("ff j2", Coordinate.joint_subspace(v("rh_FFJ2")))
    system.add_coordinate("ff j2 target", Coordinate.constant(1.2))
    system.add_coordinate("ff j2 error", Coordinate.difference("ff j2", "ff j2 target"))
    system.add_component("ff j2 spring", Component.linear_spring("ff j2 error", 0.01))
    return system.compile()


def run(model, seconds=4.0, out=sys.stdout):
    data = Data(model)
    nr = model.n_robot_dof
    q_robot, qd_robot = np.zeros(nr), np.zeros(nr)
    s = model.settings
    tick = s["dt"] * s["substeps"]
    print(f"{model.name}: {nr} robot dofs, {model.n_virtual_dof} virtual dofs, "
          f"{model.n_coordinates} coordinates, {model.n_components} components", file=out)
    print(f"{'t [s]':>6} {'distance [mm]':>14} {'energy [mJ]':>12} {'dissipation [mW]':>14}", file=out)
    ticks = int(seconds / tick)
    started = time.perf_counter()
    for k in range(ticks + 1):
        t = k * tick
        vmgrasp.control_step(model, data, t, q_robot, qd_robot)
        if k % 50 == 0:
            e = data.energy
            print(f"{t:>6.2f} {1e3 * data.coordinate_value('th target norm')[0]:>14.2f} "
                  f"{1e3 * e['total']:>12.4f} {1e3 * e['dissipated_power']:>14.4f}", file=out)
    elapsed = time.perf_counter() - started
    n_sub = (ticks + 1) * s["substeps"]
    print(f"{ticks + 1} ticks ({n_sub} sub-steps) in {elapsed:.3f} s: {1e6 * elapsed / n_sub:.2f} µs per sub-step", file=out)
    q = data.q
    final = {}
    for name in ["rh_THJ5", "rh_THJ4", "rh_THJ1", "rh_FFJ3", "rh_FFJ2"]:
        final[name] = q[model.dof_id(v(name))]
        print(f"{name:>8} = {final[name]:+.3f} rad", file=out)
    return data, final


if __name__ == "__main__":
    run(build())
