"""Figures of the arm control: mink IK time and accuracy, the IK on the arm's kinematic chain against the same
IK on the whole scene's model (the earlier implementation, in the same run), the MINK_ARM_IK controller's cost
per env step (against robosuite's default OSC controller in the same run), and, with --physics, the hammer
strike's peak magnet loads for B+C and B+D.

    .venv/bin/python benchmarks/control.py [--quick] [--physics] [--robots Panda Sawyer]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time

import numpy as np


def _ik_figures(env, targets: int, rng: np.random.Generator) -> dict:
    from toolmacgyver.control import ArmIK

    controller = env.robots[0].composite_controller
    ik = ArmIK(env.sim.model._model, controller.joints, controller.ik.site, rest=controller.ik.rest)
    start = env.sim.data.qpos[ik.qpos_indices].copy()
    times, errors, angles, iterations, converged = [], [], [], [], 0
    for _ in range(targets):
        q = np.clip(start + rng.uniform(-0.5, 0.5, start.shape), ik.lower + 0.05, ik.upper - 0.05)
        target = ik.forward(q)
        t0 = time.perf_counter()
        result = ik.solve(target, start)
        times.append(time.perf_counter() - t0)
        converged += result.converged
        errors.append(result.position_error)
        angles.append(result.orientation_error)
        iterations.append(result.iterations)
    far = ik.forward(start).translated([2.0, 0.0, 0.0])
    t0 = time.perf_counter()
    unreachable = ik.solve(far, start)
    return {
        "ik_ms": 1e3 * float(np.median(times)),
        "ik_iter_ms": 1e3 * float(np.sum(times) / max(1, np.sum(iterations))),
        "iterations": float(np.median(iterations)),
        "converged": f"{converged}/{targets}",
        "err_mm_median": 1e3 * float(np.median(errors)),
        "err_mm_max": 1e3 * float(np.max(errors)),
        "unreachable_ms": 1e3 * (time.perf_counter() - t0),
        "unreachable_flagged": not unreachable.converged,
    }


def _chain_vs_scene(task: str, robot: str, targets: int, rng: np.random.Generator) -> dict:
    """Median ms per solve of the same reachable and unreachable targets by ArmIK on the arm's chain model
    and by ArmIK on the whole scene's model (every part, bean and finger a frozen dof of the QP)."""
    import copy

    import mujoco

    from toolmacgyver.control import ArmIK, make_env
    from toolmacgyver.control import ik as ik_module

    env = make_env(task, robot, seed=0)
    env.reset()
    model, controller = env.sim.model._model, env.robots[0].composite_controller

    def whole_scene(model, site):  # what the solver worked on before: the env's model, sleeping off
        scene = copy.copy(model)
        scene.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        return scene

    chain = ArmIK(model, controller.joints, controller.ik.site, rest=controller.ik.rest)
    original = ik_module.kinematic_chain
    ik_module.kinematic_chain = whole_scene
    try:
        scene = ArmIK(model, controller.joints, controller.ik.site, rest=controller.ik.rest)
    finally:
        ik_module.kinematic_chain = original
    start = env.sim.data.qpos[chain.qpos_indices].copy()
    goals = [
        chain.forward(
            np.clip(start + rng.uniform(-0.5, 0.5, start.shape), chain.lower + 0.05, chain.upper - 0.05)
        )
        for _ in range(targets)
    ] + [chain.forward(start).translated([1.5, 0.0, 0.0])]  # one out of reach: a solve that runs to its end
    out = {"nv_scene": int(scene.kinematics.nv), "nv_chain": int(chain.kinematics.nv)}
    for name, solver in (("chain", chain), ("scene", scene)):
        times, results = [], []
        for goal in goals:
            t0 = time.perf_counter()
            results.append(solver.solve(goal, start))
            times.append(time.perf_counter() - t0)
        out[f"{name}_ms"] = 1e3 * float(np.median(times[:-1]))
        out[f"{name}_unreachable_ms"] = 1e3 * times[-1]
        out[f"{name}_converged"] = sum(r.converged for r in results[:-1])
    out["same_q"] = max(
        float(np.abs(a.q - b.q).max())
        for a, b in zip(
            [chain.solve(g, start) for g in goals[:-1]],
            [scene.solve(g, start) for g in goals[:-1]],
            strict=True,
        )
    )
    env.close()
    return out


class _Timed:
    """Wraps a function and keeps the wall time [s] of every call."""

    def __init__(self, function):
        self.function, self.times = function, []

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = self.function(*args, **kwargs)
        self.times.append(time.perf_counter() - t0)
        return out


def _step_figures(robot: str, steps: int) -> dict:
    import robosuite

    from toolmacgyver.control import Pose, make_env

    figures = {}
    for name in ("MINK_ARM_IK", "OSC (default)"):
        env = (
            make_env("ToolConstructionHammer", robot, seed=0)
            if name == "MINK_ARM_IK"
            else robosuite.make("ToolConstructionHammer", robots=robot, seed=0)
        )
        env.reset()
        site = env.robots[0].eef_site_id["right"]
        data = env.sim.data
        start = Pose.from_matrix(data.site_xpos[site], data.site_xmat[site].reshape(3, 3))
        target = start.translated([0.08, -0.10, -0.12])
        if name == "MINK_ARM_IK":
            action = np.concatenate([target.position, target.axis_angle, [-1.0]])
        else:
            action = np.zeros(env.action_dim)
        times = []
        for _ in range(steps):
            t0 = time.perf_counter()
            env.step(action)
            times.append(time.perf_counter() - t0)
        figures[name] = 1e3 * float(np.median(times))
        if name == "MINK_ARM_IK":
            reached = Pose.from_matrix(data.site_xpos[site], data.site_xmat[site].reshape(3, 3))
            figures["track_mm"] = 1e3 * reached.distance(target)[0]
            controller = env.robots[0].composite_controller
            timer = _Timed(controller.ik.solve)
            controller.ik.solve = timer
            for k in range(steps):  # a target moving 4 mm per step: the IK works on every step
                pose = start.translated([0.004 * k, 0.0, 0.0])
                env.step(np.concatenate([pose.position, pose.axis_angle, [-1.0]]))
            controller.ik.solve = timer.function
            figures["ik_in_step_ms"] = 1e3 * float(np.median(timer.times))
        env.close()
    return figures


def _strike_figures(robot: str, seeds: list[int]) -> list[dict]:
    from toolmacgyver.control import Arm, attach, make_env, pick
    from toolmacgyver.tasks.hammer.motion import strike

    rows = []
    for head in ("C", "D"):
        for seed in seeds:
            env = make_env("ToolConstructionHammer", robot, seed=seed)
            env.reset()
            arm = Arm(env)
            t0 = time.perf_counter()
            picked = pick(env, "B", arm=arm)
            model, data = env.sim.model._model, env.sim.data._data
            site = model.site(f"part_{head}_magnet0").id
            point, axis = data.site_xpos[site].copy(), data.site_xmat[site].reshape(3, 3)[:, 2].copy()
            built = attach(env, "B", 0, head, point, axis, arm=arm) if picked.ok else picked
            seating_breaks = sum(e["kind"] == "broke" for e in built.events)
            result = strike(env, "B", arm=arm) if built.ok else built
            loads = result.details.get("peak_loads", {})
            rows.append(
                {
                    "construction": f"B+{head}",
                    "seed": seed,
                    "built": built.ok,
                    "seating_breaks": seating_breaks,
                    "peak_load_N": max(loads.values()) if loads else float("nan"),
                    "broke_in_strike": any(e["kind"] == "broke" for e in result.events),
                    "nail_mm": 1e3 * result.details.get("nail_depth", float("nan")),
                    "success": result.ok,
                    "wall_s": time.perf_counter() - t0,
                    "reason": result.message[:60],
                }
            )
            env.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer targets and steps")
    parser.add_argument("--physics", action="store_true", help="also build and strike B+C and B+D")
    parser.add_argument("--robots", nargs="+", default=["Panda", "Sawyer"])
    parser.add_argument("--seeds", type=int, default=3, help="scene seeds per construction with --physics")
    args = parser.parse_args()

    import toolmacgyver  # noqa: F401
    from toolmacgyver.control import make_env

    targets, steps = (10, 20) if args.quick else (50, 60)
    rng = np.random.default_rng(0)
    print(
        f"{'robot':8} {'IK ms':>7} {'ms/iter':>8} {'iters':>6} {'conv':>7} {'err mm med':>10} {'max':>7} "
        f"{'unreach ms':>10} {'flag':>5}"
    )
    for robot in args.robots:
        env = make_env("ToolConstructionHammer", robot, seed=0)
        env.reset()
        f = _ik_figures(env, targets, rng)
        env.close()
        print(
            f"{robot:8} {f['ik_ms']:7.2f} {f['ik_iter_ms']:8.3f} {f['iterations']:6.0f} {f['converged']:>7} "
            f"{f['err_mm_median']:10.3f} {f['err_mm_max']:7.3f} {f['unreachable_ms']:10.1f} "
            f"{f['unreachable_flagged']!s:>5}"
        )
    print()
    print(
        f"{'task':24} {'robot':7} {'nv scene':>8} {'chain ms':>8} {'scene ms':>8} {'ratio':>6} "
        f"{'unreach chain/scene ms':>22} {'max |dq| rad (reachable)':>24}"
    )
    for task in ("ToolConstructionHammer", "ToolConstructionSpoon"):
        for robot in args.robots:
            f = _chain_vs_scene(task, robot, targets, rng)
            unreach = f"{f['chain_unreachable_ms']:.0f} / {f['scene_unreachable_ms']:.0f}"
            print(
                f"{task:24} {robot:7} {f['nv_scene']:8d} {f['chain_ms']:8.2f} {f['scene_ms']:8.2f} "
                f"{f['scene_ms'] / f['chain_ms']:6.1f} {unreach:>22} {f['same_q']:24.2e}"
            )
    print()
    print(
        f"{'robot':8} {'MINK ms/step':>12} {'OSC ms/step':>12} {'ratio':>6} {'IK in step ms':>14} {'track mm':>9}"
    )
    for robot in args.robots:
        f = _step_figures(robot, steps)
        mink, osc = f["MINK_ARM_IK"], f["OSC (default)"]
        print(
            f"{robot:8} {mink:12.2f} {osc:12.2f} {mink / osc:6.2f} {f['ik_in_step_ms']:14.2f} {f['track_mm']:9.3f}"
        )
    if args.physics:
        print()
        print(
            f"{'robot':8} {'tool':5} {'seed':>4} {'seat brk':>8} {'peak N':>7} {'broke':>6} {'nail mm':>8} "
            f"{'success':>7} {'wall s':>7}  reason"
        )
        for robot in args.robots:
            for row in _strike_figures(robot, list(range(1 if args.quick else args.seeds))):
                print(
                    f"{robot:8} {row['construction']:5} {row['seed']:4d} {row['seating_breaks']:8d} "
                    f"{row['peak_load_N']:7.2f} {row['broke_in_strike']!s:>6} {row['nail_mm']:8.1f} "
                    f"{row['success']!s:>7} {row['wall_s']:7.1f}  {row['reason']}"
                )


if __name__ == "__main__":
    main()
