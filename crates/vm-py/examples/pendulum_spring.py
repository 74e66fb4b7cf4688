#!/usr/bin/env python3
"""A virtual mechanism designed in Python: a pendulum pulled by a spring.

A 0.4 m pendulum (a 0.5 kg bob on a revolute joint about x, under gravity) with a linear
spring (20 N/m) from the bob to a fixed anchor point and a rotational damper at the hinge.
It is released at 1.2 rad, simulated with vm-core's semi-implicit Euler (1 ms sub-steps), and
the angle, the bob height and the energies are plotted into a PNG (matplotlib, Agg backend).

    python crates/vm-py/examples/pendulum_spring.py --output pendulum_spring.png
"""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import vmgrasp  # noqa: E402
from vmgrasp import Component, Coordinate, Data, Joint, Mechanism, System  # noqa: E402


def build(length=0.4, mass=0.5, stiffness=20.0, damping=0.02, anchor=(0.0, 0.3, -0.2)):
    """The mechanism; lengths in m, mass in kg, stiffness N/m, damping N·m·s/rad."""
    vm = Mechanism("pendulum_spring", "world")
    vm.add_frame("arm")
    vm.add_joint("hinge", Joint.revolute("world", "arm", (1.0, 0.0, 0.0)))
    vm.add_coordinate("bob", Coordinate.frame_point("arm", (0.0, 0.0, -length)))
    vm.add_component("bob mass", Component.point_mass("bob", mass))
    vm.add_coordinate("anchor", Coordinate.constant(np.asarray(anchor, dtype=float)))
    vm.add_coordinate("stretch", Coordinate.difference("bob", "anchor"))
    vm.add_component("spring", Component.linear_spring("stretch", stiffness))
    vm.add_coordinate("angle", Coordinate.joint_subspace("hinge"))
    vm.add_component("hinge damper", Component.linear_damper("angle", damping))
    return System.virtual_only("pendulum_spring", vm).compile(integrator="semi-implicit-euler", dt=1e-3, substeps=10)


def simulate(model, q0=1.2, duration=6.0):
    """Returns time (s), angle (rad), bob height (m), energy (J) and dissipated power (W),
    sampled every control tick (10 sub-steps = 10 ms)."""
    data = Data(model)
    data.q = [q0]
    ticks = int(round(duration / (model.settings["dt"] * model.settings["substeps"])))
    rows = []
    for _ in range(ticks):
        vmgrasp.forward_dynamics(model, data)  # energies at the current state
        e = data.energy
        rows.append((data.time, data.q[0], data.coordinate_value("bob")[2], e["total"], e["dissipated_power"]))
        vmgrasp.step(model, data, n=model.settings["substeps"])
    return [np.array(c) for c in zip(*rows)]


def plot(t, angle, height, energy, power, output):
    fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    axes[0].plot(t, angle)
    axes[0].set_ylabel("angle [rad]")
    axes[1].plot(t, height)
    axes[1].set_ylabel("bob height [m]")
    axes[2].plot(t, energy, label="stored + kinetic [J]")
    axes[2].plot(t, power, label="dissipated power [W]")
    axes[2].set_ylabel("energy")
    axes[2].set_xlabel("time [s]")
    axes[2].legend()
    fig.suptitle("pendulum with a spring (vmgrasp)")
    fig.tight_layout()
    fig.savefig(output, dpi=80)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default="pendulum_spring.png", help="PNG to write")
    parser.add_argument("--duration", type=float, default=6.0, help="simulated time (s)")
    args = parser.parse_args(argv)
    model = build()
    t, angle, height, energy, power = simulate(model, duration=args.duration)
    plot(t, angle, height, energy, power, args.output)
    print(f"{model}: {len(t)} ticks, final angle {angle[-1]:+.4f} rad, energy {energy[0]:.4f} -> {energy[-1]:.4f} J")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
