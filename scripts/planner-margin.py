#!/usr/bin/env python3
"""The planner's deviation margin measured shift for shift (docs/planner.md,
"Deviation margin").

For one facility and layout it runs greedy-dual and mc-planner under several
`[planner]` settings on the same shifts: shift s is `simulate --episodes 1
--seed s` for s = 1..N, so that every setting meets the same shifts and the
differences can be paired. A setting is a copy of the scenario with lines
added to its `[planner]` table, written to a scratch folder. It prints a
Markdown table: mean ± SE over shifts of the higher-peak share, throughput
per press-hour, overflow share of shifts, collision steps per shift and
safety %, and the paired differences against greedy-dual and against the
planner of the scenario as it is ("today").

    scripts/planner-margin.py --scenario scenarios/example-plant/plant-study.toml \
        --layout 4b1p --shifts 200 --settings gd,today,c1,m0.05,m1-c1
"""

import argparse
import json
import math
import subprocess
import tempfile
from pathlib import Path

# A setting's name: "gd" (greedy-dual), "today" (the scenario's planner), or
# its terminal value ("c1" content at weight 1 and γ 1, "ne2" next-empty at
# weight 2 and γ 0.99, "v0.5" the --critic's value at weight 0.5), margin
# ("m0.1"), the reward phase that scores an empty ("p1") and min_fill
# ("f1.7"), joined by "-": "m0.5-c1". A key the scenario's table has is
# replaced.
TERMINAL = {
    "c1": 'terminal_value = "content"\nterminal_weight = 1.0\nterminal_discount = 1.0\n',
    "ne2": 'terminal_value = "next-empty"\nterminal_weight = 2.0\nterminal_discount = 0.99\n',
}
METRICS = ["higher_peak_pct", "throughput", "overflow", "collisions", "safety_pct"]


def planner_lines(name):
    """The `[planner]` lines of a setting."""
    lines = ""
    for part in name.split("-"):
        if part in TERMINAL:
            lines += TERMINAL[part]
        elif part.startswith("m"):
            lines += f"deviation_margin = {float(part[1:])}\n"
        elif part.startswith("f"):
            lines += f"min_fill = {float(part[1:])}\n"
        elif part.startswith("p"):
            lines += f"reward_phase = {int(part[1:])}\n"
        elif part.startswith("v"):
            lines += f"terminal_weight = {float(part[1:])}\n"
        elif part != "today":
            raise SystemExit(f"unknown setting part {part!r} in {name!r}")
    return lines


def scenario_copy(scenario, name, lines, scratch):
    """The scenario with `lines` at the top of its `[planner]` table."""
    text = Path(scenario).read_text()
    roster = Path(scenario).resolve().parent / "roster.toml"
    text = text.replace('roster = "roster.toml"', f'roster = "{roster}"', 1)
    if "\n[planner]\n" not in text:
        text = text.rstrip("\n") + "\n\n[planner]\n"  # the defaults, to add to
    head, table = text.split("\n[planner]\n", 1)
    table, rest = (table.split("\n[", 1) + [""])[:2]
    added = ""
    for line in lines.splitlines(keepends=True):
        key = line.split("=")[0].strip()
        kept = [l for l in table.splitlines(keepends=True) if l.split("=")[0].strip() != key]
        if len(kept) < len(table.splitlines(keepends=True)):
            table = "".join(kept)
        added += line
    text = head + "\n[planner]\n" + added + table + ("\n[" + rest if rest else "")
    path = Path(scratch) / f"{name}.toml"
    path.write_text(text)
    return str(path)


def shifts(args, name, scratch):
    """The metrics of each of the setting's shifts."""
    policy = "greedy-dual" if name == "gd" else "mc-planner"
    scenario = args.scenario
    if name != "gd" and planner_lines(name):
        scenario = scenario_copy(args.scenario, name, planner_lines(name), scratch)
    critic = []
    if any(part.startswith("v") for part in name.split("-")):
        if not args.critic:
            raise SystemExit(f"setting {name!r} values with a critic: pass --critic FILE")
        critic = ["--planner-critic", args.critic]
    rows = []
    for seed in range(1, args.shifts + 1):
        out = subprocess.run(
            [args.bunkerlab, "simulate", "--scenario", scenario, "--layout", args.layout,
             "--policy", policy, "--episodes", "1", "--seed", str(seed), "--json", *critic],
            capture_output=True, text=True, check=True).stdout
        metrics = json.loads(out)["metrics"]
        rows.append({k: metrics[k]["mean"] for k in METRICS})
    return rows


def mean_se(xs):
    n = len(xs)
    m = sum(xs) / n
    var = sum((x - m) ** 2 for x in xs) / (n - 1) if n > 1 else 0.0
    return f"{m:.3g} ± {math.sqrt(var / n):.2g}"


def paired(rows, against, key):
    return mean_se([a[key] - b[key] for a, b in zip(rows, against)])


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bunkerlab", default="target/release/bunkerlab")
    p.add_argument("--scenario", required=True)
    p.add_argument("--layout", required=True)
    p.add_argument("--shifts", type=int, default=200)
    p.add_argument("--critic", help="a trained policy file whose critic the settings v<weight> use")
    p.add_argument("--settings", default="gd,today,c1,ne2,m0.05,m0.1,m0.2,m0.5,m1,m0.5-c1,m1-c1")
    args = p.parse_args()
    names = args.settings.split(",")
    with tempfile.TemporaryDirectory() as scratch:
        results = {n: shifts(args, n, scratch) for n in dict.fromkeys(["gd", "today"] + names)}
    print(f"{args.scenario} {args.layout}, {args.shifts} shifts (mean ± SE; Δ paired, shift for shift)\n")
    print("| setting | higher peak % | Δ vs greedy-dual | Δ vs today | throughput | overflow | Δ vs today "
          "| collisions | Δ vs today | safety % |")
    print("| --- " * 10 + "|")
    gd, today = results["gd"], results["today"]
    for name in names:
        r = results[name]
        col = lambda k: mean_se([x[k] for x in r])
        print(f"| {name} | {col('higher_peak_pct')} | {paired(r, gd, 'higher_peak_pct')} "
              f"| {paired(r, today, 'higher_peak_pct')} | {col('throughput')} | {col('overflow')} "
              f"| {paired(r, today, 'overflow')} | {col('collisions')} | {paired(r, today, 'collisions')} "
              f"| {col('safety_pct')} |")


if __name__ == "__main__":
    main()
