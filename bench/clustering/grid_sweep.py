#!/usr/bin/python3
"""Cluster grid sweep (issue 5): lighting computations against CPU assignment time over ClusterConfig.

Usage: grid_sweep.py BUILD_DIR [--out DIR] [--rounds R] [--grids FILE]

For each grid (ROWS CASCADES WEIGHT SLAB DEPTH per line: cascade-0 tile rows, cascades after the near
slab, cascade log-depth weight, near slab / near plane, slice depth / tile width; the defaults below
without --grids):
  - lighting computations, clustered / exact light-pixel pairs, from cluster_lighting_table
    --clustered-only: atrium's five flythrough views with 10k VPLs on its surfaces, fog's and cornell's
    views with 4,096 (exact and tiled come from one full run per scene, the grid does not change them);
  - the one-core assignment time of 10k lights at 1080p (cluster_assign_bench's BM_AssignGrid, pinned to
    CPU 0), best of R interleaved rounds, so every grid sees the same drift of a shared machine.
Prints a Markdown table (which grids no other beats on both atrium's lighting and time) and writes it
with a plot to DIR (default: BUILD_DIR/grid_sweep): grid_sweep.md, grid_sweep.png.
Runs on Debian's /usr/bin/python3 (python3-matplotlib for the plot).
"""
import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

# ClusterConfig's defaults first, the grid they replaced second, then neighbours of both.
GRIDS = """
6 2 0.3 32 1.6
8 3 0.5 8 1
6 2 0.3 32 1.4
8 3 0.5 32 1
6 2 0.3 32 1
6 2 0.4 32 1.25
6 2 0.3 24 1.4
6 2 0.3 64 1.4
6 3 0.3 32 1.4
7 2 0.3 32 1.5
5 2 0.3 32 1
5 2 0.3 48 1
4 2 0.3 32 1
4 3 0.5 8 1
"""
SCENES = {"atrium": ("5", "10000"), "fog": ("1", "4096"), "cornell": ("1", "4096")}
FLAGS = ("--cluster-tiles", "--cascades", "--cascade-weight", "--near-slab", "--slice-depth")


def lighting_table(build, scene, grid, clustered_only):
    views, lights = SCENES[scene]
    cmd = [str(build / "cluster_lighting_table"), "--scene", scene, "--views", views, "--lights", lights]
    if grid:
        for flag, value in zip(FLAGS, grid):
            cmd += [flag, value]
    if clustered_only:
        cmd.append("--clustered-only")
    out = subprocess.run(cmd, capture_output=True, text=True)
    rows = [l.split() for l in out.stdout.splitlines() if l.startswith("all")]
    if out.returncode != 0 or not rows:
        sys.exit(f"grid_sweep: {' '.join(cmd)} failed:\n{out.stderr[-2000:]}")
    exact, clustered, tiled = (float(v) for v in rows[0][1:4])
    return exact, clustered, tiled


def assign_ms(build, grid):
    cmd = ["taskset", "-c", "0", str(build / "cluster_assign_bench")] + [f"{f}={v}" for f, v in zip(FLAGS, grid)]
    cmd += ["--benchmark_filter=AssignGrid/10000$", "--benchmark_min_time=0.2", "--benchmark_repetitions=3", "--benchmark_format=json"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"grid_sweep: {' '.join(cmd)} failed:\n{out.stderr[-2000:]}")
    runs = [b for b in json.loads(out.stdout)["benchmarks"] if b.get("run_type") == "iteration"]
    return min(b["real_time"] for b in runs), runs[0]["pairs"], runs[0]["clusters"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("build", type=Path)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--grids", type=Path, help="file of grids, one 'ROWS CASCADES WEIGHT SLAB DEPTH' a line")
    a = ap.parse_args()
    for tool in ("cluster_lighting_table", "cluster_assign_bench"):
        if not os.access(a.build / tool, os.X_OK):
            sys.exit(f"grid_sweep: {a.build / tool} not found (build it: ninja -C {a.build} {tool})")
    if a.rounds < 1:
        sys.exit("grid_sweep: --rounds must be at least 1")
    try:
        text = a.grids.read_text() if a.grids else GRIDS
    except OSError as e:
        sys.exit(f"grid_sweep: cannot read {a.grids}: {e.strerror}")
    grids = list(dict.fromkeys(tuple(l.split()) for l in text.splitlines() if l.strip() and not l.startswith("#")))
    for g in grids:
        if len(g) != 5:
            sys.exit(f"grid_sweep: '{' '.join(g)}' is not ROWS CASCADES WEIGHT SLAB DEPTH")
    out_dir = a.out or a.build / "grid_sweep"
    out_dir.mkdir(parents=True, exist_ok=True)

    exact, tiled = {}, {}
    for scene in SCENES:
        print(f"exact and tiled lighting computations, {scene} ...", file=sys.stderr, flush=True)
        exact[scene], _, tiled[scene] = lighting_table(a.build, scene, None, False)
    ratio = {}
    for i, g in enumerate(grids):
        print(f"[{i + 1}/{len(grids)}] lighting computations, grid {' '.join(g)} ...", file=sys.stderr, flush=True)
        ratio[g] = {s: lighting_table(a.build, s, g, True)[1] / exact[s] for s in SCENES}
    times = {g: [] for g in grids}
    for r in range(a.rounds):
        print(f"assignment times, round {r + 1}/{a.rounds} ...", file=sys.stderr, flush=True)
        for g in grids:
            times[g].append(assign_ms(a.build, g))
    best = {g: min(t[0] for t in times[g]) for g in grids}

    def dominated(g):
        return any(best[h] <= best[g] and ratio[h]["atrium"] <= ratio[g]["atrium"] and
                   (best[h] < best[g] or ratio[h]["atrium"] < ratio[g]["atrium"]) for h in grids)

    lines = ["| tile rows | cascades | weight | slab | slice depth | clusters | pairs (10k lights) | assign ms, 10k, one core | "
             "atrium clustered / exact | fog | cornell | Pareto (atrium, time) |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for g in sorted(grids, key=lambda g: best[g]):
        tag = " (default)" if g == grids[0] and not a.grids else (" (previous default)" if g == grids[1] and not a.grids else "")
        lines.append(f"| {g[0]}{tag} | {g[1]} | {g[2]} | {g[3]} | {g[4]} | {times[g][0][2]:.0f} | {times[g][0][1] / 1e3:.0f}k | "
                     f"{best[g]:.2f} | {ratio[g]['atrium']:.2f} | {ratio[g]['fog']:.2f} | {ratio[g]['cornell']:.2f} | "
                     f"{'' if dominated(g) else 'yes'} |")
    lines.append(f"| tiled ({'/'.join(SCENES)}) | | | | | | | | {tiled['atrium'] / exact['atrium']:.2f} | "
                 f"{tiled['fog'] / exact['fog']:.2f} | {tiled['cornell'] / exact['cornell']:.2f} | |")
    table = "\n".join(lines)
    print(table)
    (out_dir / "grid_sweep.md").write_text(table + "\n")

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("(python3-matplotlib missing: no plot)", file=sys.stderr)
        return
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, g in enumerate(grids):
        on_front = not dominated(g)
        marker = ("*" if i == 0 else "X" if i == 1 else "o") if not a.grids else "o"
        ax.scatter(best[g], ratio[g]["atrium"], color="tab:red" if on_front else "tab:blue", marker=marker,
                   s=140 if marker != "o" else 36, zorder=3)
        if on_front or marker != "o":  # the others unlabelled: they crowd the front
            ax.annotate(" ".join(g), (best[g], ratio[g]["atrium"]), fontsize=7, xytext=(5, 3), textcoords="offset points")
    ax.axvline(1.0, color="grey", linestyle="--", linewidth=1)
    ax.set_xlabel("CPU assignment, 10k lights, 1080p, one core [ms]")
    ax.set_ylabel("atrium: clustered / exact lighting computations")
    ax.set_title("Cluster grids (rows cascades weight slab depth)\nred: Pareto-optimal (labelled), "
                 "star: default, cross: previous default", fontsize=9)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "grid_sweep.png", dpi=120)
    print(f"wrote {out_dir / 'grid_sweep.md'} and {out_dir / 'grid_sweep.png'}", file=sys.stderr)


if __name__ == "__main__":
    main()
