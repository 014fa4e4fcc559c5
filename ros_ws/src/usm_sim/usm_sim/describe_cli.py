"""Write the MJCF and URDF of a robot description, or its geometry tables: ``usm_describe``.

Examples::

    scripts/describe.sh --mjcf /tmp/usm.xml --urdf /tmp/usm.urdf
    scripts/describe.sh --robot my_robot.yaml --urdf /tmp/usm.urdf
    scripts/describe.sh --table          # markdown tables of the geometry (docs/simulator.md)
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from .description import (
    BASE_FRAME,
    END_EFFECTOR_FRAME,
    REAR_FRAME,
    DescriptionError,
    RobotDescription,
    joint_name,
    link_name,
    load_description,
)
from .mjcf import to_mjcf
from .urdf import to_urdf

_AXIS_NAME = {"y": "y (pitch)", "z": "z (yaw)"}


def _num(x: float, digits: int = 3) -> str:
    """A number for a table: fixed digits, no negative zero."""
    text = f"{x:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def _vec(v, digits: int = 3) -> str:
    return "(" + ", ".join(_num(float(x), digits) for x in v) + ")"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def markdown_tables(desc: RobotDescription) -> str:
    """The default geometry as markdown: summary, links, joints, thrusters, CAPs.

    Positions marked "straight" are in ``base_link`` with every joint at zero;
    the condition number is that of T(q = 0) (eqs. 3.10-3.12).
    """
    centres = desc.link_centres_straight()
    T0 = desc.thruster_matrix_straight()
    singular = np.linalg.svd(T0, compute_uv=False) if T0.size else np.zeros(0)
    rank = int(np.sum(singular > 1e-9 * max(1.0, singular.max(initial=0.0))))
    condition = singular[0] / singular[-1] if rank == 6 else math.inf
    tip = centres[-1] + 0.5 * desc.link_lengths[-1]
    rear = centres[0] - 0.5 * desc.link_lengths[0]
    summary = _table(["quantity", "value"], [
        ["links / joints / thrusters", f"{desc.n_links} / {desc.n_joints} / {len(desc.thrusters)}"],
        ["total length", f"{_num(desc.total_length)} m"],
        ["body radius", f"{_num(desc.radius)} m"],
        ["total mass (neutrally buoyant)", f"{_num(desc.total_mass, 2)} kg"],
        ["fluid density", f"{_num(desc.fluid_density, 1)} kg/m^3"],
        [f"`{BASE_FRAME}`", f"centre of mass of `{link_name(desc.base_link)}`"],
        [f"`{END_EFFECTOR_FRAME}` / `{REAR_FRAME}` (straight)",
         f"x = {_num(tip)} m / x = {_num(rear)} m"],
        ["T(q=0) rank, condition number", f"{rank}, {_num(condition, 2)}"],
        ["T(q=0) singular values", ", ".join(_num(s) for s in singular)],
    ])
    links = _table(["link", "length (m)", "centre x (m, straight)", "mass (kg)",
                    "Ixx, Iyy=Izz (kg m^2)"], [
        [f"`{link_name(i)}`", _num(desc.link_lengths[i]), _num(centres[i]), _num(desc.link_mass(i)),
         f"{_num(desc.link_inertia(i)[0], 4)}, {_num(desc.link_inertia(i)[1], 4)}"]
        for i in range(desc.n_links)])
    joint_x = desc.joint_positions_straight()
    joints = _table(["joint", "connects", "x (m, straight)", "axis", "limits (rad)", "limits (deg)",
                     "max rate (rad/s)", "max torque (N m)"], [
        [f"`{joint_name(i)}`", f"{link_name(i - 1)} - {link_name(i)}", _num(joint_x[i - 1]),
         _AXIS_NAME[j.axis], f"[{_num(j.lower, 4)}, {_num(j.upper, 4)}]",
         f"[{_num(math.degrees(j.lower), 1)}, {_num(math.degrees(j.upper), 1)}]",
         _num(j.velocity, 2), _num(j.effort, 1)]
        for i, j in enumerate(desc.joints, start=1)])
    thrusters = _table(["thruster", "link", "position in link (m)", "position straight (m)",
                        "direction (thrust +x)", "saturation (N)"], [
        [f"`{t.name}`", link_name(t.link), _vec(t.position),
         _vec(desc.point_in_base_straight(t.link, t.position)), _vec(desc.thruster_direction(j), 2),
         f"+-{_num(t.max_thrust, 1)}"]
        for j, t in enumerate(desc.thrusters)])
    caps = _table(["CAP", "link", "position in link (m)", "position straight (m)"], [
        [f"`{c.name}`", link_name(c.link), _vec(c.position),
         _vec(desc.point_in_base_straight(c.link, c.position))]
        for c in desc.caps])
    return "\n\n".join([summary, links, joints, thrusters, caps]) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="describe.sh", description=__doc__.splitlines()[0])
    parser.add_argument("--robot", type=Path, help="robot description YAML (default: usm9)")
    parser.add_argument("--mjcf", type=Path, help="write the MuJoCo model here")
    parser.add_argument("--urdf", type=Path, help="write the URDF here")
    parser.add_argument("--table", action="store_true",
                        help="print the geometry as markdown tables on stdout")
    args = parser.parse_args(argv)
    if args.mjcf is None and args.urdf is None and not args.table:
        parser.error("give --mjcf, --urdf and/or --table")
    try:
        desc = load_description(args.robot)
    except DescriptionError as exc:
        print(f"describe.sh: {exc}", file=sys.stderr)
        return 2
    for path, text in ((args.mjcf, to_mjcf), (args.urdf, to_urdf)):
        if path is not None:
            try:
                path.write_text(text(desc))
            except OSError as exc:
                print(f"describe.sh: {path}: cannot write: {exc.strerror}", file=sys.stderr)
                return 2
            print(f"wrote {path}", file=sys.stderr if args.table else sys.stdout)
    if args.table:
        sys.stdout.write(markdown_tables(desc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
