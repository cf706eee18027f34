"""Template build time and field accuracy for three robots.

Run::

    python -m benchmarks.perf_templates [--n 2000] [--corridors 4] [--robots default,scaled,symmetric]

For each robot: the full template build (``build_templates``, all cores, no cache) with its
wall time, CPU time (user + system of this process, all threads) and the load average
around it (the machine may be shared: the CPU time is the figure to compare); the time
to a coarse field (``coarse_spec``); and the estimated field's error against the exact
LCU (``exact_lcu``, computed independently per configuration on the whole workspace) at
``--n`` random free configurations of ``--corridors`` random corridors drawn for that
robot (seeds ``--corridor-seed`` + i, default 20_000; the field's zero-aware interpolation
was chosen on the default draw, its convexity-aware blend on it, on ``--corridor-seed
30000 --seed 1`` and on ``--corridor-seed 40000 --seed 2``, and the cheaper of two forms
of that blend also on ``--corridor-seed 50000 --seed 3``; ``--corridor-seed 60000 --seed
4`` has not been looked at),
forward and backward motion alternating, counting configurations whose exact LCU lies
in ``[0.05, u_max)``: mean and 95th-percentile relative error and the over-estimate rate
(relative error above 1e-3).

Robots: ``default`` (``Robot.default()``, asymmetric; the build that ships),
``scaled`` (its polygon scaled by 1.1, asymmetric: a new robot) and
``symmetric`` (a mirror-symmetric hexagon with another wheelbase). The coarse field is
evaluated as ``LCUField`` uses it (conservative interpolation) and interpolated.

Targets: full build <= 90 s on 2 cores; coarse field <= 10 s; mean error <= 1 %,
p95 <= 5 % for every robot.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace

import numpy as np

from benchmarks._common import save_results
from benchmarks.field_accuracy import sample_counted
from cuf_gym import Robot, scenarios
from cuf_gym.lcu import LCUField
from cuf_gym.lcu import templates as tpl


def robots() -> dict[str, Robot]:
    base = Robot.default()
    hexagon = np.array([[-5.0, -3.5], [9.0, -3.5], [13.0, 0.0], [9.0, 3.5], [-5.0, 3.5], [-7.0, 0.0]])
    return {
        "default": base,
        "scaled": Robot(base.vertices * 1.1, wheelbase=base.wheelbase),
        "symmetric": Robot(hexagon, wheelbase=4.0),
    }


def timed(fn):
    """``fn()``, its wall time [s], its CPU time [s] (user + system, all threads) and the
    1-minute load average before and after."""
    load0 = os.getloadavg()[0]
    c0, t0 = os.times(), time.perf_counter()
    out = fn()
    c1, t1 = os.times(), time.perf_counter()
    cpu = (c1.user - c0.user) + (c1.system - c0.system)
    return out, t1 - t0, cpu, (load0, os.getloadavg()[0])


def samples(robot: Robot, n: int, n_corridors: int, rng: np.random.Generator, first: int = 20_000):
    """Per corridor (seeds ``first + i``): workspace, configurations, directions and exact
    LCU in ``[LOW, u_max)``."""
    share = int(np.ceil(n / n_corridors))
    out = []
    for i in range(n_corridors):
        sc = scenarios.random_corridor(first + i, robot=robot)
        out.append((sc.workspace, *sample_counted(sc, share, rng, 10.0)))
    return out


def errors(robot: Robot, templates: tpl.TemplateSet, data) -> dict:
    rel = []
    for ws, q, d, ex in data:
        field = LCUField(robot, ws, templates=templates)
        est = np.empty(len(q))
        for sign in (1, -1):
            est[d == sign] = field(q[d == sign], direction=sign)
        rel.append((est - ex) / ex)
    r = np.concatenate(rel)
    return {
        "count": int(r.size),
        "mean_rel_error": float(np.mean(np.abs(r))),
        "p95_rel_error": float(np.percentile(np.abs(r), 95)),
        "over_share": float(np.mean(r > 1e-3)),
        "worst_over_rel": float(r.max()),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="random configurations per robot")
    parser.add_argument("--corridors", type=int, default=4, help="random corridors per robot")
    parser.add_argument("--robots", default="default,scaled,symmetric", help="comma-separated subset")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--corridor-seed", type=int, default=20_000, help="seed of the first corridor")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print(f"{os.cpu_count()} CPUs; 1-min load average at start {os.getloadavg()[0]:.1f}")
    results: dict = {}
    ok = True
    for name in args.robots.split(","):
        robot = robots()[name]
        spec = tpl.TemplateSpec(robot)
        with tempfile.TemporaryDirectory() as tmp:
            coarse, c_wall, c_cpu, _ = timed(
                lambda spec=spec, tmp=tmp: tpl.load_templates(
                    tpl.coarse_spec(spec), cache=tmp, progress=False
                )
            )
        arrays, wall, cpu, load = timed(lambda spec=spec: tpl.build_templates(spec, progress=False))
        arrays["key"] = np.array(spec.key)
        full = tpl._assemble(spec, arrays)
        data = samples(robot, args.n, args.corridors, rng, args.corridor_seed)
        res = {
            "key": spec.key,
            "exact_share": tpl.LAST_BUILD["exact"] / tpl.LAST_BUILD["nodes"],
            "build_wall_s": wall,
            "build_cpu_s": cpu,
            "load_before_after": load,
            "coarse_wall_s": c_wall,
            "coarse_cpu_s": c_cpu,
            "full": errors(robot, full, data),
            "coarse": errors(robot, replace(coarse, coarse=True), data),  # as LCUField uses it
            "coarse_interpolated": errors(robot, coarse, data),
        }
        shipped = tpl._SHIPPED_DIR / f"{spec.key}.npz"
        if shipped.is_file():
            ref = tpl._read(shipped)
            res["shipped"] = errors(robot, tpl.load_templates(spec, progress=False), data)
            res["max_diff_to_shipped"] = max(
                float(np.max(np.abs(np.asarray(arrays[k], np.float64) - ref[k])))
                for k in arrays
                if k != "key"
            )
        results[name] = res
        f, c = res["full"], res["coarse"]
        print(
            f"{name:<9} build {wall:6.1f} s wall, {cpu:6.1f} s CPU (load {load[0]:.1f} -> {load[1]:.1f}); "
            f"coarse field {c_wall:4.1f} s; {100 * res['exact_share']:.0f} % of the nodes computed"
            + (
                f"; max |diff| to shipped {res['max_diff_to_shipped']:.1e}"
                if "max_diff_to_shipped" in res
                else ""
            )
        )
        rows = [("full", f), ("coarse", c), ("coarse, interpolated", res["coarse_interpolated"])]
        rows += [("shipped", res["shipped"])] if "shipped" in res else []
        for label, e in rows:
            print(
                f"    {label:<20} n={e['count']:5d}  mean {100 * e['mean_rel_error']:5.2f} %  "
                f"p95 {100 * e['p95_rel_error']:5.2f} %  over-estimates {100 * e['over_share']:4.1f} %  "
                f"worst over +{100 * e['worst_over_rel']:.1f} %"
            )
        ok &= f["mean_rel_error"] <= 0.01 and f["p95_rel_error"] <= 0.05 and c_wall <= 10.0
    print(
        "accuracy targets (full: mean <= 1 %, p95 <= 5 %) and coarse field <= 10 s: "
        + ("met" if ok else "MISSED")
        + "; build <= 90 s on 2 cores: compare the CPU time / 2 (wall time includes other load)"
    )
    print("saved", save_results("perf_templates", results))
    return results


if __name__ == "__main__":
    main()
