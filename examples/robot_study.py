"""The study of robots in `docs/arms.md`, from one command: five elastic-joint arms (a one-link
benchmark, the paper's two-link arm, a three-link planar arm, the UR5 and the Franka Panda of
``example-robot-data``) under five controllers (PD at the paper's bandwidth on each arm's
inertias, model-based, schemes C, E and F with their defaults), a point-to-point move of every
joint by 0.3 rad in 2 s and a 1 s hold, repeated for the learning trials.

    python examples/robot_study.py [--trials 100] [--figure docs/figures/arms/robot_study.png]

Each run is `cargo run --release --example robot` (the Rust example that builds the arm from
its URDF and runs the learner), so this needs the repository and a Rust toolchain, and the
``robots`` extra for the UR5 and the Panda. The planar arms are written here as URDF files.
Prints the table of `docs/arms.md` (markdown) and draws the learning curves.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: Controllers of the study: the robot example's name and the label in the table.
CONTROLLERS = {"pd_bandwidth": "PD", "model_based": "model-based", "C": "C", "E": "E", "F": "F"}
#: Controllers that do not learn: every trial is the same, so two are run.
FIXED = {"pd_bandwidth", "model_based"}


def _rod(name: str, mass: float, tip_mass: float, length: float) -> str:
    """A link: a uniform rod along x with a point mass at its tip, as one URDF link."""
    total = mass + tip_mass
    com = (mass * length / 2 + tip_mass * length) / total
    izz = mass * length**2 / 3 + tip_mass * length**2 - total * com**2
    return (
        f'<link name="{name}"><inertial><origin xyz="{com!r} 0 0"/><mass value="{total!r}"/>'
        f'<inertia ixx="{1e-6 * total!r}" iyy="{izz!r}" izz="{izz!r}" ixy="0" ixz="0" iyz="0"/>'
        "</inertial></link>"
    )


def planar_urdf(name: str, masses, tip_masses, lengths, axis: str, effort: float) -> str:
    """A planar chain of rods (joint axes all along ``axis``) as URDF text."""
    links = ['<link name="base"/>']
    joints = []
    parent, offset = "base", 0.0
    for i, (m, mt, length) in enumerate(zip(masses, tip_masses, lengths)):
        links.append(_rod(f"link{i + 1}", m, mt, length))
        joints.append(
            f'<joint name="joint{i + 1}" type="revolute"><parent link="{parent}"/><child link="link{i + 1}"/>'
            f'<origin xyz="{offset!r} 0 0"/><axis xyz="{axis}"/>'
            f'<limit lower="-3.1" upper="3.1" effort="{effort!r}" velocity="10"/></joint>'
        )
        parent, offset = f"link{i + 1}", length
    # The end of the last rod, so that the tip error is the end point's.
    links.append('<link name="tip"/>')
    joints.append(
        f'<joint name="end" type="fixed"><parent link="{parent}"/><child link="tip"/>'
        f'<origin xyz="{offset!r} 0 0"/></joint>'
    )
    return f'<robot name="{name}">{"".join(links)}{"".join(joints)}</robot>'


def robots(folder: Path) -> dict[str, dict]:
    """The five arms: URDF path, stiffness K and motor inertia J per joint, and where K and J
    come from."""
    out = {}
    one = folder / "one_link.urdf"
    # A vertical rod of 1 kg, 1 m: gravity loads the joint.
    one.write_text(planar_urdf("one_link", [1.0], [0.0], [1.0], "0 1 0", 50.0))
    out["one-link (vertical)"] = {"urdf": one, "K": "100", "J": "0.5"}
    two = folder / "paper_two_link.urdf"
    # Table I of the paper, in the horizontal plane (axes along gravity); effort unlimited.
    two.write_text(planar_urdf("paper", [1.0, 1.0], [2.0, 1.0], [1.0, 1.0], "0 0 1", 1e9))
    out["paper two-link"] = {"urdf": two, "K": "10,5", "J": "0.4,0.2"}
    three = folder / "three_link.urdf"
    three.write_text(
        planar_urdf("three_link", [1.0, 1.0, 0.5], [2.0, 1.0, 0.5], [1.0, 1.0, 0.5], "0 0 1", 1e9)
    )
    out["three-link planar"] = {"urdf": three, "K": "10,5,5", "J": "0.4,0.2,0.2"}
    try:
        from cram.robots import example_robot

        out["UR5"] = {"urdf": example_robot("ur5"), "K": "1e4", "J": "0.5"}
        out["Panda"] = {"urdf": example_robot("panda"), "K": "1e4", "J": "0.5"}
    except (ImportError, FileNotFoundError) as e:
        print(f"UR5 and Panda skipped: {e}", file=sys.stderr)
    return out


LINE = re.compile(
    r"^\S+ (\d+) (\S+) cells (\d+) rms_joint_error (\S+) rms_tip_error (\S+) rms_torque_increment (\S+) "
    r"peak_torque_over_limit (\S+) saturated_fraction (\S+)"
)


def run(binary: Path, robot: dict, controller: str, trials: int) -> dict:
    """One robot under one controller: the per-trial metrics and the cost per period."""
    args = [str(binary), str(robot["urdf"]), controller, str(trials), robot["K"], robot["J"]]
    done = subprocess.run(args, capture_output=True, text=True, check=False)
    rows = []
    for line in done.stdout.splitlines():
        m = LINE.match(line)
        if m:
            k, status, cells, joint, tip, inc, peak, sat = m.groups()
            rows.append(
                {
                    "trial": int(k),
                    "status": status,
                    "joint": float(joint),
                    "tip": float(tip),
                    "increment": float(inc),
                    "peak": float(peak),
                    "saturated": float(sat),
                }
            )
    cost = re.search(r"\(([\d.]+) µs per control period", done.stderr)
    if done.returncode != 0 and not rows:
        raise RuntimeError(f"{' '.join(args)} failed: {done.stderr.strip()[-400:]}")
    return {"rows": rows, "us": float(cost.group(1)) if cost else float("nan")}


def table(results: dict) -> str:
    """The markdown table of the study."""
    head = (
        "| robot | controller | RMS joint error, trial 1 → last (rad) | last / first "
        "| RMS tip error, last (mm) | RMS torque increment, last (N·m) "
        "| peak \\|u\\| / effort limit | saturated, worst trial | µs / period |\n"
        "|---|---|---|---:|---:|---:|---:|---:|---:|"
    )
    lines = [head]
    for robot, by_ctl in results.items():
        for ctl, r in by_ctl.items():
            rows = r["rows"]
            first, last = rows[0], rows[-1]
            bad = next((x for x in rows if x["status"] != "completed"), None)
            if bad is not None:
                err = f"{first['joint']:.3g} → {bad['status']} in trial {bad['trial']}"
                ratio = "—"
            else:
                err = f"{first['joint']:.3g} → {last['joint']:.3g}"
                ratio = f"{last['joint'] / first['joint']:.3g}"
            peak = max(x["peak"] for x in rows)
            peak_s = "unlimited" if peak < 1e-6 else f"{peak:.2f}"
            saturated = max(x["saturated"] for x in rows)
            lines.append(
                f"| {robot} | {CONTROLLERS[ctl]} | {err} | {ratio} | {last['tip'] * 1e3:.3g} "
                f"| {last['increment']:.3g} | {peak_s} | {saturated:.4f} | {r['us']:.0f} |"
            )
    return "\n".join(lines)


def figure(results: dict, path: Path, trials: int) -> None:
    """Learning curves: RMS joint error per trial, one panel per robot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {
        "pd_bandwidth": "grey",
        "model_based": "k",
        "C": "tab:blue",
        "E": "tab:orange",
        "F": "tab:green",
    }
    fig, axes = plt.subplots(1, len(results), figsize=(3.2 * len(results), 3.4), squeeze=False)
    for ax, (robot, by_ctl) in zip(axes[0], results.items()):
        for ctl, r in by_ctl.items():
            color, label = colors[ctl], CONTROLLERS[ctl]
            bad = next((x for x in r["rows"] if x["status"] != "completed"), None)
            # The curve up to the first trial that did not complete (the learner goes on after
            # it, from a broken memory: those trials are not the controller's learning curve).
            done = [x for x in r["rows"] if bad is None or x["trial"] < bad["trial"]]
            if ctl in FIXED and done:
                ax.axhline(done[0]["joint"], ls="--", lw=1, color=color, label=label)
            elif done:
                ax.plot([x["trial"] for x in done], [x["joint"] for x in done], color=color, label=label)
            if bad is not None:  # where it diverged, and how far it was off then
                ax.plot(
                    [bad["trial"]], [bad["joint"]], "x", ms=8, mew=2, color=color, label=f"{label} diverged"
                )
        ax.set_yscale("log")
        ax.set_title(robot, fontsize=10)
        ax.set_xlabel("trial")
        ax.set_xlim(0, trials)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="best", framealpha=0.6)
    axes[0][0].set_ylabel("RMS joint error (rad)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100, help="learning trials (default 100)")
    ap.add_argument("--figure", type=Path, default=None, help="where to draw the learning curves (PNG)")
    args = ap.parse_args()
    if args.trials < 2:
        ap.error("--trials must be at least 2")
    subprocess.run(["cargo", "build", "--release", "--example", "robot"], cwd=ROOT, check=True)
    binary = ROOT / "target" / "release" / "examples" / "robot"
    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, robot in robots(Path(tmp)).items():
            results[name] = {}
            for ctl in CONTROLLERS:
                print(f"{name}: {CONTROLLERS[ctl]} ...", file=sys.stderr, flush=True)
                results[name][ctl] = run(binary, robot, ctl, 2 if ctl in FIXED else args.trials)
    print(table(results))
    if args.figure is not None:
        figure(results, args.figure, args.trials)
    return 0


if __name__ == "__main__":
    sys.exit(main())
