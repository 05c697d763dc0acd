"""Benchmark (not a test): what one roll-out costs, against its bare physics. `make bench`.

    python -m bench.perf [repeats=5] [init=all] [samples=60] [grid_rollouts=8] [hot_repeats=20] [other Hydra overrides]

- `rollout_wall_s`: median over `repeats` roll-outs of the configured stack on `init`.
- `physics_floor_s`: the same roll-out's physics alone: its own loop (`Rollout.run`) replaying
  the recorded joint references without the controller, only the `mj_step` calls timed (the
  box's mass added at the same step). Roll-out and floor are interleaved so that machine noise
  hits both alike; `ratio` = rollout_wall_s / physics_floor_s.
- `breakdown_s`: seconds per roll-out in physics, kinematics and Jacobians (the tasks' rows and
  the limits' bounds, and the integration), QP, and bookkeeping (the rest of that roll-out's
  wall time), from a `bench.perf.profile.StageTimer` attached to another roll-out in the same
  rounds, whose control steps run in their parts (`compiled_step` off: the one compiled call
  of a step has no parts to time; the roll-outs above run it).
- `cascade`: inside the cascade, one roll-out in parts (`bench.perf.profile.CascadeProfile`): how each
  control step's levels went (closed form or QP) and what each kind of step cost, QPs per step;
  then the same roll-out with its QPs through the backend's Python call (`compiled_qp` off):
  the step's µs that way, and a QP's µs in the loop against the same QPs solved back to back,
  through Python and through DAQP's C entry point; `cascade.hot`: every solve of a third
  roll-out replayed `hot_repeats` times back to back, µs per control step from Python, its compiled levels alone,
  and their factorizations alone (the arithmetic's share, against the in-loop step).
- `solvers`: each QP backend of the cascade, and DAQP's native hierarchy, on the hierarchy
  problems of `samples` control steps of the roll-out: median time per control step and
  largest deviation of dq from the cascade with daqp.
- `solver_rollouts`: one whole roll-out of the start with each backend (F, failure, levels
  re-solved by the controller's fallback solver, wall time): a backend can fail where its own
  trajectory leads, which the table above, sampled along daqp's, does not see.
- `peers`: the peer table of `bench.perf.peers` (ours, mink, placo from `make peers`) along the
  start's references: µs per control step (median, p90), the stack each ran, the largest
  difference of its joint trajectory from ours.
- `peer`: `mink.solve_ik` on the same tasks as one weighted QP (the soft stack), time per
  control step at the same states, beside ours (tasks + cascade).
- `scaling=1` measures the grid's backends instead (`scaling`, outputs/bench/scaling.json): the
  same small grid through the real runner on each backend and worker count, its throughput and
  each backend's per-run dispatch overhead (docs/distributed.md).
- `rollouts_per_s`: throughput of independent roll-outs on all cores (joblib, one problem per
  worker, as `make table2` runs them) and `projected_full_table2_h`, the wall time of the
  full paper grid at that rate (points near the start, which stand: an upper bound);
  `far_points`: the same for points at 0.1 of the range, CCMA-ES's first steps, which mostly
  fall and end early (`simulated_fraction` of their control steps run), and
  `projected_full_table2_h_with_falls`, the grid with AGS's and CCMA-ES's roll-outs at that
  rate (most of theirs fall) and COBYLA's at the near one; `peak_rss_mb_per_worker`.

Writes outputs/bench/perf.json and prints a summary.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import statistics
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import mink
import mujoco
import numpy as np
from hydra.utils import instantiate
from joblib import Parallel, delayed

from bench.config import load_config
from bench.controller.cascade import ACTIVE_SET, FALLBACK, QP, Cascade
from bench.controller.daqp_hierarchy import DaqpHierarchy
from bench.controller.hierarchy import Hierarchy, Levels, QPError, Rows
from bench.errors import asks_for_help
from bench.perf import peers
from bench.perf.profile import CascadeProfile, StageTimer, StepTimer
from bench.pipeline import build

SOLVERS = ("daqp", "daqp_qpsolvers", "quadprog", "proxqp", "clarabel", "osqp")
# The paper's grid (Table II): AGS 12 x 2000, COBYLA 12 x 500, CCMA-ES 30 seeds x 500 on each
# feasible start (a CCMA-ES run from an infeasible start costs one roll-out).
GRID = {"ags": (12, 1, 2000), "cobyla": (12, 1, 500), "ccmaes": (None, 30, 500)}


def physics_floor(problem, record) -> float:
    """Seconds of bare physics for `record`: the roll-out's own loop replaying its recorded
    joint references (no controller), timing only the `mj_step` calls."""
    ctrl = record.ctrl
    steps = StepTimer().attach()
    try:
        problem.rollout.run(record.references, commands=lambda k: ctrl[k])
    finally:
        steps.detach()
    return steps.seconds


@contextmanager
def in_parts(problem) -> Iterator[None]:
    """The controller's step in its four timed parts for a while (`compiled_step` off: the one
    compiled call has no parts to wrap), then as it was."""
    ctl = problem.rollout.controller
    compiled = getattr(ctl, "compiled_step", False)
    ctl.compiled_step = False
    try:
        yield
    finally:
        ctl.compiled_step = compiled


def breakdown(problem) -> dict[str, float]:
    """Seconds per stage of one roll-out of the start, its step in parts (a `StageTimer`
    attached for it), and the roll-out's own wall time (``wall``)."""
    timer = StageTimer().attach(problem.rollout)
    try:
        with in_parts(problem):
            t0 = time.perf_counter()
            problem.simulate(problem.x0)
            wall = time.perf_counter() - t0
    finally:
        timer.detach()
    return {**timer.seconds, "wall": wall}


def cascade_profile(problem, hot_repeats: int = 20) -> dict[str, Any] | None:
    """Inside the cascade, a roll-out of the start (a `CascadeProfile` attached): per control
    step, how its levels went and what each kind of step cost (µs, median) and QPs per step, as
    the cascade runs them (its QPs inside the compiled levels when the backend has a C entry
    point). Then the same roll-out with every QP through the backend's Python call
    (``compiled_qp`` off): the whole step's µs that way, and a QP's µs in the roll-out's loop
    against the same QPs solved back to back, through Python and through the C entry point (the
    in-loop/hot difference is what the loop's other work costs the QP: caches, branch
    predictors). Last, ``hot``: a third roll-out's solves replayed back to back
    (`CascadeProfile.hot_solve_us`), µs per control step from Python, compiled alone, and the
    levels' factorizations alone: what the arithmetic itself costs, against the in-loop
    `solve_us_median`. None for a controller without a cascade."""
    cascade = getattr(problem.rollout.controller, "hierarchy", None)
    if not isinstance(cascade, Cascade):
        return None
    prof = CascadeProfile().attach(cascade)
    try:
        with in_parts(problem):
            problem.simulate(problem.x0)
    finally:
        prof.detach()
    compiled = cascade.compiled_qp
    python_path = CascadeProfile().attach(cascade)
    cascade.compiled_qp = False
    try:
        with in_parts(problem):
            problem.simulate(problem.x0)
    finally:
        cascade.compiled_qp = compiled
        python_path.detach()
    kept = CascadeProfile(keep_inputs=True).attach(cascade)
    try:
        with in_parts(problem):
            problem.simulate(problem.x0)
    finally:
        kept.detach()
    hot_steps = kept.hot_solve_us(hot_repeats)
    by_paths: dict[str, list[float]] = {}
    for paths, us in prof.solves:
        by_paths.setdefault(", ".join(paths), []).append(us)
    steps = len(prof.solves)
    qps = sum(sum(paths.count(p) for p in (QP, FALLBACK, ACTIVE_SET)) for paths, _ in prof.solves)
    in_loop = [us for _, us in python_path.qps]
    hot, hot_c = python_path.hot_qp_us(), python_path.hot_qp_us(entry=True)
    return {
        "steps": steps,
        "qp_per_step": qps / steps if steps else 0.0,
        "solve_us_median": statistics.median(us for _, us in prof.solves) if steps else None,
        "solve_us_median_python_qp": statistics.median(us for _, us in python_path.solves) if steps else None,
        "by_paths": {k: {"steps": len(v), "solve_us_median": statistics.median(v)}
                     for k, v in sorted(by_paths.items(), key=lambda kv: -len(kv[1]))},
        "qp_backend_us_in_loop_median": statistics.median(in_loop) if in_loop else None,
        "qp_backend_us_hot_median": statistics.median(hot) if hot else None,
        "qp_c_entry_us_hot_median": statistics.median(hot_c) if hot_c else None,
        "hot": {"steps": len(kept.inputs),
                **{f"{k}_us_median": statistics.median(v) if v else None for k, v in hot_steps.items()}},
    }


def sample_problems(problem, samples: int) -> list:
    """The controller's state and hierarchy inputs at `samples` control steps of the start's
    roll-out: (qpos, levels, rows, k), copies."""
    ctl = problem.rollout.controller
    refs = problem.references(problem.x0)
    n = len(next(iter(refs.values()))) - 1
    keep = set(np.linspace(1, n, samples).astype(int).tolist())
    out = []
    ctl.reset(problem.robot.qpos0)
    for k in range(1, n + 1):
        if k in keep:
            for task in ctl.tasks:
                task.track(refs, k)
            ctl.level_rows()
            ctl.joint_bounds()
            levels = Levels(*(a.copy() for a in ctl.levels_view))
            rows = Rows(*(a.copy() for a in ctl.limit_rows))
            out.append((ctl.configuration.q.copy(), levels, rows, k))
        ctl.step(refs, k)
    return out


def solver_table(problem, states: list) -> dict:
    """Median seconds per control step's hierarchy solve and largest |dq - dq_daqp| for each QP
    backend of the cascade, and for DAQP's native hierarchy (another algorithm: its deviation is
    not a backend's error). They take turns at every sampled state (round robin), so a change of
    the machine's load hits them all alike instead of whichever ran last."""
    nv = problem.rollout.controller.model.nv
    damping = problem.rollout.controller.damping
    solvers: dict[str, Hierarchy] = {
        name: Cascade(nv, instantiate(load_config([f"solver={name}"]).solver), regularization=damping)
        for name in SOLVERS}
    solvers["daqp_hierarchy"] = DaqpHierarchy(nv, regularization=damping)
    times: dict[str, list[float]] = {name: [] for name in solvers}
    sols: dict[str, list[np.ndarray]] = {name: [] for name in solvers}
    failures = dict.fromkeys(solvers, 0)
    for _, levels, rows, _ in states:
        for name, solver in solvers.items():
            t0 = time.perf_counter()
            try:
                x = solver.solve(levels, rows)
            except QPError:
                failures[name] += 1
                x = np.full(nv, np.nan)
            times[name].append(time.perf_counter() - t0)
            sols[name].append(x)
    reference = np.array(sols[SOLVERS[0]])
    table = {}
    for name in solvers:
        x = np.array(sols[name])
        ok = ~(np.isnan(x).any(axis=1) | np.isnan(reference).any(axis=1))
        table[name] = {"us_per_step": statistics.median(times[name]) * 1e6,
                       "max_deviation": float(np.abs(x[ok] - reference[ok]).max()) if ok.any() else None,
                       "failures": failures[name], "samples": len(states)}
    return table


def solver_rollouts(overrides: list[str]) -> dict:
    """One whole roll-out of the start with each backend, as the controller runs it (levels the
    backend fails go to its fallback solver): F, why it failed (None if it did not), how many
    levels fell back, and its wall time. The per-step table samples states along daqp's own
    trajectory, so a backend that fails where its own trajectory leads shows only here."""
    out = {}
    for name in SOLVERS:
        problem, _ = build(load_config([*overrides, f"solver={name}"]))
        t0 = time.perf_counter()
        outcome = problem.simulate(problem.x0)
        out[name] = {"F": outcome.evaluation.f, "failure": outcome.record.failure,
                     "qp_fallbacks": outcome.record.info.get("qp_fallbacks", 0),
                     "control_steps": outcome.record.n_simulated, "wall_s": time.perf_counter() - t0}
    return out


def peer_row(problem, states: list) -> dict:
    """mink.solve_ik on the same tasks as one weighted QP, against our tasks + cascade."""
    ctl = problem.rollout.controller
    refs = problem.references(problem.x0)
    mink_limits = [mink.ConfigurationLimit(ctl.model, gain=ctl.limit_gain,
                                           min_distance_from_limits=ctl.position_margin),
                   mink.VelocityLimit(ctl.model, dict(zip(problem.robot.joints, ctl.joint_speeds(problem.robot.joints),
                                                          strict=True)))]
    ours, peer = [], []
    for q, _, _, k in states:
        ctl.configuration.update(q)
        for task in ctl.tasks:
            task.track(refs, k)
        t0 = time.perf_counter()
        ctl.solve()
        t1 = time.perf_counter()
        mink.solve_ik(ctl.configuration, ctl.tasks, ctl.dt, solver="daqp", damping=ctl.damping, limits=mink_limits)
        t2 = time.perf_counter()
        ours.append(t1 - t0)
        peer.append(t2 - t1)
    return {"mink_solve_ik_us_per_step": statistics.median(peer) * 1e6,
            "ours_us_per_step": statistics.median(ours) * 1e6}


def peer_table(problem, steps: int) -> dict:
    """The peer table (`bench.perf.peers`): ours and mink along the start's references here,
    placo's rows from outputs/bench/peers.json when `make peers` wrote it (its own venv)."""
    mine, ours_q = peers.ours(problem, steps)
    mine, ours_q = peers.ours(problem, steps)  # the second pass: every kernel loaded, caches warm
    rows = {"ours": mine, "mink": peers.mink_peer(problem, steps, ours_q)}
    table = {"steps": steps, "rows": rows}
    if peers.PEERS_JSON.is_file():
        other = json.loads(peers.PEERS_JSON.read_text())
        for name, row in other["rows"].items():
            if name.startswith("placo"):
                rows[name] = {**row, "measured": other.get("measured"), "environment": "make peers (.venv-peers)"}
    else:
        table["placo"] = "not measured: run `make peers` (its own venv), then `make bench`"
    return table


def _worker(overrides: list[str], n: int, spread: float) -> tuple[int, float, float, int, int]:
    problem, _ = build(load_config(overrides))
    problem.simulate(problem.x0)
    rng = np.random.default_rng(os.getpid())
    span = problem.upper - problem.lower
    t0 = time.perf_counter()
    simulated = total = 0
    for _ in range(n):  # points around the start, as an optimizer visits them
        x = np.clip(problem.x0 + spread * span * rng.standard_normal(problem.dim), problem.lower, problem.upper)
        record = problem.simulate(x).record
        assert record.n_simulated is not None  # Rollout.run always sets it
        simulated += record.n_simulated
        total += len(record.ctrl)
    return n, time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, simulated, total


def throughput(overrides: list[str], per_worker: int, spread: float) -> dict:
    """Roll-outs per second on all cores for points drawn at `spread` x the bound range
    around the start (0.01: near the start, as COBYLA and a converged CCMA-ES visit them;
    0.1: CCMA-ES's first steps, mostly falls, which the early stop cuts short)."""
    n_jobs = os.cpu_count() or 1
    t0 = time.perf_counter()
    rows = Parallel(n_jobs=n_jobs)(delayed(_worker)(overrides, per_worker, spread) for _ in range(n_jobs))
    wall = time.perf_counter() - t0
    busy = max(r[1] for r in rows)  # simulation time, without each worker's start-up
    done = sum(r[0] for r in rows)
    return {"workers": n_jobs, "rollouts": done, "wall_s_with_startup": wall,
            "rollouts_per_s": done / busy, "peak_rss_mb_per_worker": max(r[2] for r in rows),
            "simulated_fraction": sum(r[3] for r in rows) / sum(r[4] for r in rows)}


def grid_rollouts(n_feasible: int) -> dict[str, int]:
    """Roll-outs of the paper's grid per optimizer."""
    out = {}
    for name, (sets, seeds, budget) in GRID.items():
        if sets is None:
            out[name] = n_feasible * seeds * budget + (12 - n_feasible) * seeds
        else:
            out[name] = sets * seeds * budget
    return out


def main(argv: list[str]) -> int:
    """`python -m bench.perf [key=value ...]`; the exit status."""
    if asks_for_help(argv, __doc__):
        return 0
    if any(a.partition("=")[0] == "scaling" and a.partition("=")[2] not in ("0", "false") for a in argv):
        return scaling(argv)  # python -m bench.perf scaling=1: the grid's backends instead (outputs/bench/scaling.json)
    opts: dict[str, Any] = {"repeats": 5, "init": "all", "samples": 60, "grid_rollouts": 8, "feasible_starts": 12,
                            "peer_steps": 500, "hot_repeats": 20}
    overrides = []
    for arg in argv:
        key, _, value = arg.partition("=")
        if key in opts:
            opts[key] = type(opts[key])(value)
        else:
            overrides.append(arg)
    overrides = [f"init={opts['init']}", *overrides]
    problem, _ = build(load_config(overrides))
    problem.simulate(problem.x0)  # warm-up: imports, caches, first-call allocations
    walls, floors, stages = [], [], []
    for _ in range(opts["repeats"]):  # interleaved: machine noise hits all three alike
        t0 = time.perf_counter()
        outcome = problem.simulate(problem.x0)
        walls.append(time.perf_counter() - t0)
        floors.append(physics_floor(problem, outcome.record))
        stages.append(breakdown(problem))
    steps = outcome.record.n_simulated
    assert steps is not None  # Rollout.run always sets it
    wall, floor = statistics.median(walls), statistics.median(floors)
    stage = {k: statistics.median(s.get(k, 0.0) for s in stages) for k in ("physics", "tasks", "kinematics", "qp")}
    parts = {"physics": stage["physics"], "kinematics_and_jacobians": stage["tasks"] + stage["kinematics"],
             "qp": stage["qp"]}
    parts["bookkeeping"] = max(statistics.median(s["wall"] for s in stages) - sum(parts.values()), 0.0)
    states = sample_problems(problem, opts["samples"])
    tp = throughput(overrides, opts["grid_rollouts"], 0.01)
    far = throughput(overrides, opts["grid_rollouts"], 0.1)
    per_optimizer = grid_rollouts(opts["feasible_starts"])
    total = sum(per_optimizer.values())
    # The global searchers mostly visit points that fall (QUICK grid: 99.5 % of AGS's and 92 % of
    # CCMA-ES's roll-outs): charge theirs at the far-point rate, COBYLA's at the near one.
    mixed_s = sum(n / (far["rollouts_per_s"] if name in ("ags", "ccmaes") else tp["rollouts_per_s"])
                  for name, n in per_optimizer.items())
    perf = {
        "init": opts["init"],
        "overrides": overrides,
        "repeats": opts["repeats"],
        "control_steps": steps,
        "physics_steps": steps * problem.rollout.substeps,
        "rollout_wall_s": wall,
        "physics_floor_s": floor,
        "ratio": wall / floor,
        "overhead_us_per_control_step": (wall - floor) / steps * 1e6,
        "breakdown_s": parts,
        "cascade": cascade_profile(problem, opts["hot_repeats"]),
        "solvers": solver_table(problem, states),
        "solver_rollouts": solver_rollouts(overrides),
        "peer": peer_row(problem, states),
        "peers": peer_table(problem, opts["peer_steps"]),
        **tp,
        "full_table2_rollouts": total,
        "projected_full_table2_h": total / tp["rollouts_per_s"] / 3600,
        "projected_full_table2_h_with_falls": mixed_s / 3600,
        "far_points": {"spread": 0.1, "rollouts_per_s": far["rollouts_per_s"],
                       "simulated_fraction": far["simulated_fraction"]},
        "rollout_wall_s_all": walls,
        "physics_floor_s_all": floors,
        "F": outcome.evaluation.f,
        "machine": platform.platform(),
        "load_average": os.getloadavg(),
        "mujoco": mujoco.__version__,
    }
    out = Path("outputs/bench")
    out.mkdir(parents=True, exist_ok=True)
    (out / "perf.json").write_text(json.dumps(perf, indent=2) + "\n")
    print(f"roll-out ({opts['init']}, {steps} control steps): median {wall * 1e3:.0f} ms; bare physics "
          f"{floor * 1e3:.0f} ms; ratio {perf['ratio']:.2f}; overhead {perf['overhead_us_per_control_step']:.0f} us "
          f"per control step (medians of {opts['repeats']}, load {perf['load_average'][0]:.1f})")
    print("breakdown per roll-out: " + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in parts.items()))
    if perf["cascade"]:
        c = perf["cascade"]
        hot_c = c["qp_c_entry_us_hot_median"]
        print(f"cascade: {c['solve_us_median']:.0f} us per control step (median; "
              f"{c['solve_us_median_python_qp']:.0f} with its QPs through Python), {c['qp_per_step']:.2f} QPs per "
              f"step; through Python a QP {c['qp_backend_us_in_loop_median']:.0f} us in the loop, "
              f"{c['qp_backend_us_hot_median']:.0f} us hot"
              + ("" if hot_c is None else f", {hot_c:.0f} us hot through the C entry point") + "; "
              + "; ".join(f"[{k}] {v['steps']} steps {v['solve_us_median']:.0f} us" for k, v in c["by_paths"].items()))
        h = c["hot"]
        print(f"cascade hot (its {h['steps']} solves replayed back to back): {h['solve_us_median']:.0f} us per control "
              f"step from Python, {h['compiled_us_median']:.0f} us compiled alone, of which the levels' "
              f"factorizations {h['factorizations_us_median']:.0f} us")
    print("solvers (us per control step, max |dq - daqp|): "
          + ", ".join(f"{k} {v['us_per_step']:.0f} "
                      f"({float('nan') if v['max_deviation'] is None else v['max_deviation']:.1e}, "
                      f"{v['failures']} failed)"
                      for k, v in perf["solvers"].items()))
    print("one roll-out per solver (F, levels re-solved by the fallback, or where it failed): "
          + ", ".join(f"{k} {v['F']:.2f} ({v['qp_fallbacks']} fell back)"
                      + (f" (failed: {v['failure']})" if v["failure"] else "")
                      for k, v in perf["solver_rollouts"].items()))
    print(f"peer: mink.solve_ik {perf['peer']['mink_solve_ik_us_per_step']:.0f} us per step, "
          f"ours (tasks + cascade) {perf['peer']['ours_us_per_step']:.0f} us")
    for name, row in perf["peers"]["rows"].items():
        print(f"  {name:26s} {row['us_per_step_median']:7.1f} us per control step (p90 {row['us_per_step_p90']:.1f}); "
              f"max |q - ours| {row['max_joint_difference_rad']:.3g} rad; {row['stack']}")
    if "placo" in perf["peers"]:
        print(f"  placo: {perf['peers']['placo']}")
    print(f"throughput {tp['rollouts_per_s']:.2f} roll-outs/s on {tp['workers']} workers "
          f"(peak RSS {tp['peak_rss_mb_per_worker']:.0f} MB each); full Table II grid "
          f"({total} roll-outs) projected at {perf['projected_full_table2_h']:.1f} h")
    print(f"points at 0.1 of the range (CCMA-ES's first steps): {far['rollouts_per_s']:.2f} roll-outs/s, "
          f"{far['simulated_fraction']:.0%} of their control steps simulated (falls end early); full grid with "
          f"AGS and CCMA-ES at that rate: {perf['projected_full_table2_h_with_falls']:.1f} h")
    print(f"wrote {out / 'perf.json'}")
    return 0




#: python -m bench.perf scaling=1: (backend, workers, extra grid overrides) measured, in this order
SCALING = (("sequential", 1, ()), ("loky", 1, ()), ("loky", 2, ()), ("dask", 1, ()), ("dask", 2, ()),
           ("submitit", 1, ("parallel.cluster=local",)), ("submitit", 2, ("parallel.cluster=local",)),
           ("ray", 1, ()), ("ray", 2, ()))


def scaling(argv: list[str]) -> int:
    """``python -m bench.perf scaling=1 [runs=6] [budget=10] [init=r1] [backends=loky,dask,...] [workers=1,2]``:
    the same grid (CCMA-ES on `init`, `runs` seeds at K = `budget`) done from scratch through the
    grid's runner (`bench.table2.runner.run_grid`) on every backend of `SCALING` that is installed,
    with 1 and 2 workers. Per configuration: the wall time, the throughput (runs and roll-outs
    per second), the runs' own time (their ``wall_s``: optimizer and roll-outs) and the per-run
    overhead beyond it: with 1 worker, (wall - backend start - runs' time) / runs; the
    ``dispatch_overhead_s`` of a backend is that overhead minus the in-process one (sequential:
    build, files, commit), i.e. what dispatching a run to a worker process costs. Writes
    outputs/bench/scaling.json."""
    import tempfile

    from bench.table2.backends import make_backend
    from bench.table2.grid import plan
    from bench.table2.runner import run_grid
    from bench.table2.settings import load_settings
    from bench.table2.store import RunStore
    from bench.table2.version import code_version

    opts: dict[str, Any] = {"runs": 6, "budget": 10, "init": "r1", "backends": "", "workers": ""}
    for arg in argv:
        key, _, value = arg.partition("=")
        if key in opts:
            opts[key] = type(opts[key])(value)
    wanted = [b for b in str(opts["backends"]).split(",") if b]
    counts = [int(n) for n in str(opts["workers"]).split(",") if n]
    base = [f"grid.inits=[{opts['init']}]", "grid.optimizers=[ccmaes]", f"grid.seeds={opts['runs']}",
            f"grid.budgets.ccmaes={opts['budget']}", "parallel.refresh_s=5"]
    rows: list[dict[str, Any]] = []
    for backend, n, extra in SCALING:
        if (wanted and backend not in wanted) or (counts and n not in counts):
            continue
        with tempfile.TemporaryDirectory(prefix="bench-scaling-") as tmp:
            settings = load_settings([*base, f"out={tmp}", f"parallel.backend={backend}", f"parallel.n_jobs={n}",
                                      *extra])
            cfg = settings.grid
            try:
                t0 = time.perf_counter()
                make_backend(cfg.parallel, Path(tmp)).close()  # the engine's start (a cluster, a pool), alone
                startup = time.perf_counter() - t0
            except Exception as err:  # noqa: BLE001 - an extra not installed: that row says so
                rows.append({"backend": backend, "workers": n, "skipped": f"{type(err).__name__}: {err}"})
                continue
            specs = plan(cfg, settings.run_overrides, code_version(Path(__file__).resolve().parents[2], cfg.store))
            done = run_grid(specs, RunStore(Path(tmp) / "runs"), cfg.parallel, Path(tmp), store_settings=cfg.store)
            # the runner's own time for the runs (the engine's start included), from its log
            executed = [ln for ln in (Path(tmp) / "table2.log").read_text().splitlines() if " executed " in ln][-1]
            wall = float(executed.split(" roll-outs in ")[1].split(" s ")[0])
        own = sum(float(r["wall_s"] or 0) for r in done)
        rollouts = sum(int(r["n_evaluations"] or 0) for r in done)
        rows.append({"backend": backend, "workers": n, "runs": len(done), "rollouts": rollouts, "wall_s": wall,
                     "startup_s": startup, "runs_own_s": own, "runs_per_s": len(done) / wall,
                     "rollouts_per_s": rollouts / wall, "failed": sum(r["status"] == "failed" for r in done),
                     "overhead_per_run_s": (wall - startup - own) / len(done) if n == 1 else None})
        print(f"{backend:10s} x{n}: {len(done)} runs, {rollouts} roll-outs in {wall:.1f} s "
              f"({rows[-1]['rollouts_per_s']:.2f} roll-outs/s; engine start {startup:.1f} s)", flush=True)
    inproc = next((r["overhead_per_run_s"] for r in rows if r["backend"] == "sequential" and "skipped" not in r), None)
    for r in rows:
        if r.get("overhead_per_run_s") is not None and inproc is not None:
            r["dispatch_overhead_s"] = r["overhead_per_run_s"] - inproc
        one = next((o for o in rows if o["backend"] == r["backend"] and o["workers"] == 1 and "skipped" not in o), None)
        if "skipped" not in r and one is not None and r["workers"] > 1:
            r["speedup_vs_1"] = r["rollouts_per_s"] / one["rollouts_per_s"]
    result: dict[str, Any] = {"grid": base, "machine": platform.platform(), "cpus": os.cpu_count(),
                              "load_average": os.getloadavg(), "configurations": rows}
    out = Path("outputs/bench")
    out.mkdir(parents=True, exist_ok=True)
    (out / "scaling.json").write_text(json.dumps(result, indent=2) + "\n")
    for r in rows:
        if "skipped" in r:
            print(f"{r['backend']:10s} x{r['workers']}: skipped ({r['skipped'][:100]})")
            continue
        extra_text = (f", per-run overhead {r['overhead_per_run_s']:.2f} s" if r.get("overhead_per_run_s") is not None
                      else f", x{r.get('speedup_vs_1', float('nan')):.2f} the throughput of 1 worker")
        if r.get("dispatch_overhead_s") is not None and r["backend"] != "sequential":
            extra_text += f" (dispatch {r['dispatch_overhead_s']:.2f} s beyond in-process)"
        print(f"{r['backend']:10s} x{r['workers']}: {r['rollouts_per_s']:.2f} roll-outs/s, "
              f"{r['runs_per_s'] * 60:.1f} runs/min{extra_text}")
    print(f"wrote {out / 'scaling.json'} (load average {result['load_average'][0]:.1f} on {result['cpus']} cores)")
    return 0
