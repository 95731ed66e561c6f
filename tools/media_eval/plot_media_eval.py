#!/usr/bin/python3
"""Plot and table for lightwire-media-eval (issue 7): error against run time of Paper II's polygonal
light volumes and of shadow-map ray marching, against the converged single-scattering reference.

Usage: plot_media_eval.py <media_eval.csv>. Writes media_eval.png and media_eval.md beside the CSV and
prints the Markdown table; where lightwire-media-eval also wrote media_eval_lpv.csv (--multiple-spp), plots
the LPV's multiple scattering (Paper III) against the path tracer into media_eval_lpv.png. "Equal time": the ray-marching error interpolated (log-log, in run time) at
the light volume's run time; the ratio says how many times lower the light volume's error is there.
Runs on Debian's /usr/bin/python3 with python3-matplotlib.
"""
import csv
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def interp_loglog(x, xs, ys):
    """ys at x, log-log linear between the bracketing points; None outside [min xs, max xs]."""
    pts = sorted(zip(xs, ys))
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        if x0 <= x <= x1 and x0 > 0 and x1 > x0 and y0 > 0 and y1 > 0:
            f = (math.log(x) - math.log(x0)) / (math.log(x1) - math.log(x0))
            return math.exp(math.log(y0) + f * (math.log(y1) - math.log(y0)))
    return None


def main():
    if len(sys.argv) == 2 and sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    path = Path(sys.argv[1])
    try:
        rows = list(csv.DictReader(path.open()))
    except OSError as e:
        sys.exit(f"lightwire-media-eval-plot: cannot read {path}: {e.strerror}")
    if not rows:
        sys.exit(f"{path}: no rows")
    try:
        for r in rows:
            for k in ("ms", "shared_ms", "rel_l1", "rel_rmse", "rel_l1_vs_shadowmap", "first_ms"):
                r[k] = float(r[k])
            r["steps"] = int(r["steps"])
    except (KeyError, TypeError, ValueError) as e:
        sys.exit(f"{path}: not a lightwire-media-eval CSV (column {e} missing or not a number)")
    ref = [r for r in rows if r["method"] == "reference"]
    lv = [r for r in rows if r["method"] == "lightvolume"]
    # The fixed grid beside the dynamic tessellation (CSVs from before the split have only "lightvolume").
    grid = [r for r in rows if r["method"] == "lightvolume-grid"]
    rm = sorted((r for r in rows if r["method"] == "raymarch"), key=lambda r: r["steps"])
    head = rows[0]
    # Henyey-Greenstein g of the medium (lightwire-media-eval --phase-g); CSVs from before the column: 0.
    g = float(head.get("phase_g") or 0.0)
    phase = "" if g == 0.0 else f", phase g = {g:g}"

    lines = [
        f"Scene `{head['scene']}`, {head['width']}x{head['height']}, shadow map {head['shadow_map']}², "
        f"device {head['device']}; time = the method's own pass (shared scene-distance + shadow-map passes: "
        f"{head['shared_ms']:.2f} ms). Error against the converged reference (exact ray-traced volumetric shadows)."
        + ("" if g == 0.0 else
           f" Medium phase: Henyey-Greenstein g = {g:g}; the reference and the ray march weight by it, the light "
           "volume is isotropic by construction (Paper II's closed form), so its error includes the anisotropy."),
        "",
        "| method | ms | rel. L1 error | rel. RMSE | rel. L1 vs. converged shadow-map march | first call ms | triangles |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    names = {"lightvolume": "light volume (Paper II), dynamic tessellation" if grid else "light volume (Paper II)",
             "lightvolume-grid": "light volume (Paper II), fixed grid"}
    for r in lv + grid + rm:
        name = names.get(r["method"], f"ray march, {r['steps']} steps")
        triangles = r.get("triangles") or "0"
        lines.append(f"| {name} | {r['ms']:.3f} | {r['rel_l1']:.4f} | {r['rel_rmse']:.4f} | "
                     f"{r['rel_l1_vs_shadowmap']:.4f} | {r['first_ms']:.0f} | {int(triangles) if triangles != '0' else '–'} |")
    for r in ref:
        lines.append(f"| reference at 1/4 of its strata ({r['steps']}), vs. the reference | – | {r['rel_l1']:.5f} | "
                     f"{r['rel_rmse']:.5f} | {r['rel_l1_vs_shadowmap']:.4f} | – |")
    if lv and rm:
        t = lv[0]["ms"]
        for metric in ("rel_l1", "rel_rmse"):
            match = [r for r in rm if r[metric] <= lv[0][metric]]
            if match:
                lines.append(f"\nRay marching reaches the light volume's {metric} ({lv[0][metric]:.4f}) at {match[0]['steps']} "
                             f"steps, {match[0]['ms']:.3f} ms (light volume {t:.3f} ms).")
            e = interp_loglog(t, [r["ms"] for r in rm], [r[metric] for r in rm])
            if e is None:
                lines.append(f"\nEqual time ({metric}): the light volume's {t:.3f} ms lies outside the ray-marching sweep "
                             f"({rm[0]['ms']:.3f} … {rm[-1]['ms']:.3f} ms).")
            else:
                lines.append(f"\nEqual time ({metric}): ray marching at {t:.3f} ms ≈ {e:.4f}, light volume "
                             f"{lv[0][metric]:.4f}: {e / lv[0][metric]:.1f}× lower error.")
    table = "\n".join(lines) + "\n"
    (path.parent / "media_eval.md").write_text(table)
    print(table)

    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.loglog([r["ms"] for r in rm], [r["rel_l1"] for r in rm], "o-",
              label=f"ray marching ({rm[0]['steps']} ... {rm[-1]['steps']} steps)" if rm else "ray marching")
    for r in rm:
        ax.annotate(str(r["steps"]), (r["ms"], r["rel_l1"]), textcoords="offset points", xytext=(4, 4), fontsize=8)
    if lv:
        ax.loglog([lv[0]["ms"]], [lv[0]["rel_l1"]], "s", color="C3", markersize=8, label=names["lightvolume"])
    if grid:
        ax.loglog([grid[0]["ms"]], [grid[0]["rel_l1"]], "D", color="C2", markersize=7, label=names["lightvolume-grid"])
    for r in ref:
        if r["rel_l1"] > 0:  # a log axis has no 0: a converged reference shows no line
            ax.axhline(r["rel_l1"], color="grey", ls=":", lw=1, label="reference, own error")
    ax.set_xlabel("pass time [ms]")
    ax.set_ylabel("relative L1 error vs. reference")
    ax.set_title(f"{head['scene']} {head['width']}x{head['height']}, shadow map {head['shadow_map']}{phase}\n{head['device']}",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path.parent / "media_eval.png", dpi=120)
    lpv = path.parent / "media_eval_lpv.csv"
    if lpv.exists():
        plot_lpv(lpv)


def plot_lpv(path):
    """media_eval_lpv.png: 8x8-block error against LPV time (seed + propagate + gather) and the energy ratio
    against propagation steps, one line per grid, seed and reference."""
    rows = list(csv.DictReader(path.open()))
    if not rows:
        return
    series = {}
    for r in rows:
        key = (r["target"], r["rsm"] == "1", r["cells"])
        series.setdefault(key, []).append(r)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 5.2))
    for i, ((target, rsm, cells), rs) in enumerate(sorted(series.items())):
        rs.sort(key=lambda r: int(r["iterations"]))
        label = f"{cells}, RSM {'on' if rsm else 'off'} vs {target}"
        style = "o-" if rsm else "s--"
        ms = [float(r["ms"]) for r in rs]
        err = [float(r["rel_l1_blocks8"]) for r in rs]
        line, = ax.loglog(ms, err, style, color=f"C{i}", label=label, markersize=4)
        for r, x, y in zip(rs, ms, err):
            ax.annotate(r["iterations"], (x, y), textcoords="offset points", xytext=(3, 3), fontsize=7, color=line.get_color())
        bx.semilogx([int(r["iterations"]) for r in rs], [float(r["total_ratio"]) for r in rs], style, color=f"C{i}",
                    markersize=4)
    head = rows[0]
    noise = float(head["ref_noise_rel_l1_blocks8"])
    ax.axhline(noise, color="grey", ls=":", lw=1, label="reference's own noise (medium)")
    ax.set_xlabel("LPV time: seed + propagate + gather [ms]")
    ax.set_ylabel("relative L1 over 8x8-pixel blocks")
    ax.grid(True, which="both", alpha=0.3)
    bx.axhline(1.0, color="grey", lw=1)
    bx.set_xlabel("propagation steps")
    bx.set_ylabel("energy / reference")
    bx.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"LPV multiple scattering, {head['scene']} {head['width']}x{head['height']}, reference {head['spp']} spp, "
                 f"{head['device']}", fontsize=9)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7)
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    fig.savefig(path.parent / "media_eval_lpv.png", dpi=110)


if __name__ == "__main__":
    main()
