#!/usr/bin/env python3
"""bunkerlab against ContainerGym's own environment, greedy-high on both.

ContainerGym (github.com/Pendu/ContainerGym) is the public environment the
roster comes from. This script builds its `ContainerEnv` on the same
containers as a bunkerlab layout (rates, capacities, bale sizes and press
times from scenarios/roster.toml), with its `n_presses`, 600 steps of 60 s
and starts U(0, init_max), runs the same greedy-high rule for `--episodes`
shifts, computes the metrics as docs/model.md defines them, and sets them
beside `bunkerlab simulate --json` on the layout. One change to ContainerGym:
its press time counts whole bales (`floor(volume / bale_size)`); bunkerlab's
model counts bales continuously, so the script replaces `floor` by the
identity ("continuous bales").

    python3 -m venv venv && venv/bin/pip install numpy gym==0.26.2 matplotlib
    venv/bin/python scripts/containergym-compare.py --containergym PATH \
        --bunkerlab target/release/bunkerlab --layout 11b2p --presses 2

PATH is a checkout of ContainerGym (the folder holding `containergym/`).
The figures are in docs/model.md, "Checked against ContainerGym".
"""

import argparse
import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

GREEDY_HIGH_MARGIN = 0.5
TOLERANCE = 1.0  # reward.phase3.tolerance: a peak hit is within ±1
SAFETY_MARGIN = 5.0  # evaluation.safety_margin

METRICS = [
    "steps",
    "empties",
    "volume",
    "dev_pct",
    "hits_hi",
    "safety_pct",
    "overflow",
]


def roster_containers(roster_path, count):
    roster = tomllib.loads(Path(roster_path).read_text())
    capacity = roster["capacity"]
    containers = roster["container"]
    if count > len(containers):
        sys.exit(f"the roster has {len(containers)} containers, the layout {count}")
    out = []
    for k in containers[:count]:
        hi, lo = k["peaks"]
        out.append(
            dict(
                name=k["name"],
                capacity=k.get("capacity", capacity),
                mu=k["fill_mu"],
                sigma=k["fill_sigma"],
                bale=k["bale_size"],
                slope=k["press_slope_s"],
                offset=k["press_offset_s"],
                hi=hi,
                lo=lo,
            )
        )
    return out


def containergym_env(module, containers, presses, init_max, steps, dt):
    by_name = lambda field: {k["name"]: k[field] for k in containers}
    return module.ContainerEnv(
        max_episode_length=steps,
        timestep=dt,
        enabled_containers=[k["name"] for k in containers],
        n_presses=presses,
        min_starting_volume=0,
        max_starting_volume=init_max,
        rw_mus=by_name("mu"),
        rw_sigmas=by_name("sigma"),
        max_volumes=by_name("capacity"),
        bale_sizes=by_name("bale"),
        press_offsets=by_name("offset"),
        press_slopes=by_name("slope"),
        reward_params={
            k["name"]: {"peaks": [k["hi"], k["lo"]], "heights": [1, 0.5], "widths": [2, 1]}
            for k in containers
        },
    )


def greedy_high(volumes, press_times, containers):
    if not any(t == 0 for t in press_times):
        return 0
    best, best_ratio = 0, -math.inf
    for i, (v, k) in enumerate(zip(volumes, containers)):
        ratio = v / k["hi"]
        if v >= k["hi"] - GREEDY_HIGH_MARGIN and ratio > best_ratio:
            best, best_ratio = i + 1, ratio
    return best


def episode(env, containers):
    env.reset()
    steps, empties, volume, deviation, hits_hi, violations, overflow = 0, 0, 0.0, 0.0, 0, 0, 0
    while True:
        volumes = env.state.volumes.copy()
        action = greedy_high(volumes, env.state.press_times, containers)
        _, _, done, _ = env.step(action)
        steps += 1
        if action > 0:
            i = action - 1
            if env.state.volumes[i] == 0 and volumes[i] > 0:
                e, k = volumes[i], containers[i]
                empties += 1
                volume += e
                deviation += min(abs(e - k["hi"]), abs(e - k["lo"]))
                hits_hi += abs(e - k["hi"]) <= TOLERANCE
                violations += e > k["hi"] + SAFETY_MARGIN
        if (env.state.volumes >= env.max_volumes).any():
            overflow = 1
        if done:
            break
    nan = float("nan")
    return dict(
        steps=steps,
        empties=empties,
        volume=volume,
        dev_pct=100 * deviation / volume if volume > 0 else nan,
        hits_hi=hits_hi,
        safety_pct=100 * violations / empties if empties else nan,
        overflow=overflow,
    )


def summary(values):
    values = [v for v in values if not math.isnan(v)]
    n = len(values)
    mean = sum(values) / n
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else 0.0
    return dict(mean=mean, n=n, se=std / math.sqrt(n), std=std)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--containergym", required=True, help="a ContainerGym checkout")
    parser.add_argument("--bunkerlab", default="target/release/bunkerlab")
    parser.add_argument("--roster", default="scenarios/roster.toml")
    parser.add_argument("--layout", default="11b2p")
    parser.add_argument("--presses", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=400)
    parser.add_argument("--init-max", type=float, default=12.0)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    count = int(args.layout.split("b")[0])
    containers = roster_containers(args.roster, count)
    sys.path.insert(0, str(Path(args.containergym).resolve()))
    import numpy as np
    import containergym.env as module

    module.floor = lambda x: x  # continuous bales, as bunkerlab's press model
    np.random.seed(args.seed)
    env = containergym_env(module, containers, args.presses, args.init_max, 600, 60)
    theirs = [episode(env, containers) for _ in range(args.episodes)]
    theirs = {m: summary([e[m] for e in theirs]) for m in METRICS}

    run = subprocess.run(
        [
            args.bunkerlab, "simulate", "--layout", args.layout, "--policy", "greedy-high",
            "--init-max", str(args.init_max), "--episodes", str(args.episodes), "--json",
        ],
        check=True, capture_output=True, text=True,
    )
    ours = json.loads(run.stdout)["metrics"]

    print(f"{args.layout}, greedy-high, {args.episodes} shifts each, starts U(0, {args.init_max})")
    print(f"{'metric':<12} {'ContainerGym':>20} {'bunkerlab':>20} {'z':>7}")
    worst = 0.0
    for m in METRICS:
        a, b = theirs[m], ours[m]
        se = math.hypot(a["se"], b["se"])
        z = (b["mean"] - a["mean"]) / se if se > 0 else 0.0
        worst = max(worst, abs(z))
        print(
            f"{m:<12} {a['mean']:>12.3f} ± {a['se']:<6.3f}"
            f" {b['mean']:>12.3f} ± {b['se']:<6.3f} {z:>7.2f}"
        )
    verdict = "within sampling error" if worst < 3 else "DIFFERENT"
    print(f"largest |z| = {worst:.2f}: {verdict} (|z| < 3 on every metric)")
    sys.exit(0 if worst < 3 else 1)


if __name__ == "__main__":
    main()
