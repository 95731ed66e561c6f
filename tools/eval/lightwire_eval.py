#!/usr/bin/python3
"""lightwire-eval: instant radiosity's error against run time, one command (issue 3, DESIGN.md
"Error, run time, numerics").

For each scene it renders converged references once (cached under <build>/eval/cache), then runs the
real lightwire-server and lightwire-client (headless) over a sweep of VPL budgets and VPL range
thresholds, times the server's solve and the client's frame, and compares the client's linear image
with the references. The VPL 1/d^2 clamp distance has no client flag yet, so it is swept with
lightwire-vplgather (the client's shading on the CPU, checked against the real client at the
client's clamp). Writes eval.csv and eval.png and prints the Pareto-optimal settings.

Two references, so that each error figure isolates what it measures:
  client-model  lightwire-reference --client-model: what the client computes with infinitely many
                VPLs and no clamp or range cut (no visibility on the last segment, one bounce of
                indirect light per VPL bounce). Error against it = what instant radiosity approximates.
  full          lightwire-reference with shadows and all bounces: the physically complete image. Error
                against it adds what the client leaves out (shadows, further bounces).

Error metric: relative MSE, mean over pixels and channels of (x - r)^2 / (r^2 + eps), with eps =
(0.1 * mean(r))^2 so the figure does not depend on a scene's absolute brightness. Also the relative
bias of the image mean (energy the range cut and the clamp remove or add). Mean HDR-FLIP (Andersson et
al. 2021) against the client-model reference where the flip-evaluator Python package is importable
(`pip install flip-evaluator`; Debian does not package it); the column is empty otherwise.
"""
import argparse
import csv
import hashlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

try:
    import flip_evaluator
except ImportError:
    flip_evaluator = None

FULL_VPLS = [64, 256, 1024, 4096, 16384]
FULL_THRESHOLDS = [0.005, 0.05, 0.5]      # swept at THRESHOLD_VPLS; the default 0.05 everywhere
THRESHOLD_VPLS = [1024, 4096]
FULL_CLAMPS = [0.0, 0.001, 0.003, 0.01, 0.03, 0.1]  # fractions of the scene diagonal
CLIENT_CLAMP = 0.01                       # client/gl/forward_renderer.cpp
CLAMP_VPLS = [1024, 4096, 16384]
# --quick keeps the whole 64 ... 16384 VPL span (issue 3) but small images, few reference samples
# and one point per other setting.
QUICK_VPLS = [64, 256, 1024, 4096, 16384]
QUICK_THRESHOLDS = [0.005, 0.05, 0.5]
QUICK_THRESHOLD_VPLS = [4096]
QUICK_CLAMPS = [0.0, 0.001, 0.01, 0.1]
QUICK_CLAMP_VPLS = [1024, 16384]


def read_pfm(path):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        if kind != b"PF":
            raise ValueError(f"{path}: not an RGB PFM file")
        w, h = (int(v) for v in f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(w * h * 12), dtype="<f4" if scale < 0 else ">f4")
    return data.reshape(h, w, 3)[::-1].astype(np.float64)  # PFM rows run bottom to top


def rel_mse(img, ref, mask=None):
    eps = (0.1 * max(ref.mean(), 1e-12)) ** 2
    err = np.mean((np.nan_to_num(img, nan=1e30, posinf=1e30) - ref) ** 2 / (ref ** 2 + eps), axis=2)
    return float(err[mask].mean() if mask is not None else err.mean())


def geometry_mask(client, twin):
    """Pixels where the rasteriser and the ray caster see the same surface. Where two surfaces meet
    (the Cornell walls cross the floor), the two disagree on a few pixels; with the same lights the
    images differ there by a different albedo, which would dominate relMSE without saying anything
    about instant radiosity. Found by comparing the client with its CPU twin on identical VPLs."""
    d = np.abs(client - twin) / (np.maximum(client, twin) + 0.05 * max(twin.mean(), 1e-12))
    return d.max(axis=2) < 0.25


def mean_flip(img, ref, mask=None):
    """Mean HDR-FLIP over the pixels of `mask`, or None without the flip-evaluator package."""
    if flip_evaluator is None:
        return None
    clean = lambda x: np.ascontiguousarray(np.nan_to_num(x, nan=0.0, posinf=0.0, neginf=0.0).clip(0.0), dtype=np.float32)
    err, _, _ = flip_evaluator.evaluate(clean(ref), clean(img), "HDR", inputsRGB=False, applyMagma=False, computeMeanError=False)
    err = np.asarray(err).reshape(ref.shape[:2])
    return float(err[mask].mean() if mask is not None else err.mean())


def rel_bias(img, ref):
    return float(img.mean() / max(ref.mean(), 1e-30) - 1.0)


class Runner:
    def __init__(self, args):
        self.build = Path(args.build).resolve()
        self.out = Path(args.out).resolve() if args.out else self.build / "eval"
        self.cache = self.out / "cache"
        self.work = self.out / "runs"
        for d in (self.out, self.cache, self.work):
            d.mkdir(parents=True, exist_ok=True)
        self.args = args
        for exe in ("lightwire-server", "lightwire-client", "lightwire-reference", "lightwire-vplgather"):
            if not (self.build / exe).exists():
                sys.exit(f"lightwire-eval: {self.build / exe} is missing: build it first (ninja -C {self.build} eval)")

    def exe(self, name):
        return str(self.build / name)

    def scene_file(self, scene):
        return self.build / "scenes" / scene / f"{scene}.gltf"

    def reference(self, scene, mode, bounces):
        """Converged reference, cached: keyed by the renderer binary, the scene files and the settings."""
        a = self.args
        flags = ["--client-model", "--max-bounces", str(bounces + 1)] if mode == "client-model" else ["--pixel-centers", "--max-bounces", "16"]
        spp = a.ref_spp or self.default_spp.get(scene, 1024)
        if mode == "full":
            # Error against the full image is dominated by what the client leaves out (shadows of the
            # primary lights, further bounces), orders of magnitude above this reference's noise.
            spp = max(64, spp // 4)
        key = hashlib.sha256()
        for p in (self.build / "lightwire-reference", self.scene_file(scene), self.scene_file(scene).with_suffix(".bin"),
                  self.scene_file(scene).with_name(f"{scene}.lightwire.json")):
            key.update(p.read_bytes())  # content, not time stamps: a relink that changes nothing keeps the cache
        key.update(" ".join(flags + [str(a.width), str(a.height), str(spp)]).encode())
        stem = self.cache / f"{scene}-{mode}-b{bounces}-{a.width}x{a.height}-{spp}spp-{key.hexdigest()[:12]}"
        halves = [Path(f"{stem}-seed{s}.pfm") for s in (1, 2)]
        for seed, path in zip((1, 2), halves):
            if path.exists():
                continue
            print(f"  reference {scene} {mode}: {a.width}x{a.height}, {spp // 2} spp (seed {seed}) ...", flush=True)
            t0 = time.monotonic()
            subprocess.run([self.exe("lightwire-reference"), "--scene", str(self.scene_file(scene)), "--width", str(a.width),
                            "--height", str(a.height), "--spp", str(spp // 2), "--seed", str(seed), "--quiet",
                            "--out", str(path.with_suffix(".exr")), "--pfm", str(path)] + flags, check=True, stdout=subprocess.DEVNULL)
            print(f"    {time.monotonic() - t0:.1f} s", flush=True)
        a_img, b_img = read_pfm(halves[0]), read_pfm(halves[1])
        # Two independent halves: their difference measures the reference's own noise; the mean of
        # the two has a quarter of the relMSE between them.
        return (a_img + b_img) / 2, rel_mse(a_img, b_img) / 4

    def client_run(self, scene, vpls, threshold, bounces):
        """The real binaries: server solve time from its log, client frame time from its report. The
        server does not tick (--tick-hz 0): its lights stay as at time 0, where the references are,
        while the client renders (the atrium's wisp would otherwise orbit on during the frames)."""
        a = self.args
        tag = f"{scene}-v{vpls}-t{threshold:g}-b{bounces}"
        port_file, log_file = self.work / f"{tag}.port", self.work / f"{tag}.server.log"
        port_file.unlink(missing_ok=True)
        with open(log_file, "w") as log:
            server = subprocess.Popen([self.exe("lightwire-server"), "--scene", str(self.scene_file(scene)), "--port", "0",
                                       "--port-file", str(port_file), "--vpls", str(vpls), "--vpl-range-threshold", str(threshold),
                                       "--bounces", str(bounces), "--tick-hz", "0", "--log-level", "info"], stdout=log, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + 120
            while not (port_file.exists() and port_file.read_text().strip()):
                if server.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"lightwire-server did not start: see {log_file}")
                time.sleep(0.05)
            port = port_file.read_text().strip()
            pfm = self.work / f"{tag}.pfm"
            res = subprocess.run([self.exe("lightwire-client"), "--scene", str(self.scene_file(scene)), "--server", f"127.0.0.1:{port}",
                                  "--require-server", "--width", str(a.width), "--height", str(a.height), "--frames", "1",
                                  "--out", str(self.work / f"{tag}.png"), "--linear-out", str(pfm), "--log-level", "warn"],
                                 capture_output=True, text=True, timeout=600)
            if res.returncode != 0:
                raise RuntimeError(f"lightwire-client failed ({res.returncode}): {res.stderr.strip()}")
        finally:
            server.send_signal(signal.SIGTERM)
            try:
                server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                server.kill()
        text = log_file.read_text()
        m = re.search(r"instant radiosity: (\d+) VPLs from \d+ lights .*?, (\d+) rays in ([\d.]+) ms", text)
        # One frame: the first with a new light set pays for cluster assignment and upload, as every
        # frame after a light change does; later frames of an unchanged set skip them.
        f = re.search(r"([\d.]+) ms per frame", res.stdout)
        if not m or not f:
            raise RuntimeError(f"cannot read timings from {log_file} / the client's report")
        return read_pfm(pfm), int(m.group(1)), int(m.group(2)), float(m.group(3)), float(f.group(1))

    def gather_run(self, scene, vpls, threshold, bounces, clamps):
        a = self.args
        prefix = self.work / f"{scene}-v{vpls}-t{threshold:g}-b{bounces}-gather"
        res = subprocess.run([self.exe("lightwire-vplgather"), "--scene", str(self.scene_file(scene)), "--vpls", str(vpls),
                              "--vpl-range-threshold", str(threshold), "--bounces", str(bounces), "--width", str(a.width),
                              "--height", str(a.height), "--out", str(prefix), "--vpl-min-distance"] + [f"{c:g}" for c in clamps],
                             capture_output=True, text=True, check=True)
        m = re.search(r"solve: +(\d+) VPLs .*?, (\d+) rays in ([\d.]+) ms", res.stdout)
        g = re.search(r"gather: .* in ([\d.]+) ms", res.stdout)
        imgs = [read_pfm(f"{prefix}_clamp{c:g}.pfm") for c in clamps]
        return imgs, int(m.group(1)), int(m.group(2)), float(m.group(3)), float(g.group(1))


def fmt_flip(row):
    return "" if row["flip_client_model"] is None else f", FLIP {row['flip_client_model']:.4f}"


def number_list(kind):
    def parse(text):
        try:
            return [kind(v) for v in text.split(",") if v]
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a comma-separated list of numbers, got {text!r}")
    return parse


def pareto(rows):
    """Rows not beaten by a cheaper row with lower error (cost = server solve + client frame)."""
    best, front = float("inf"), []
    for r in sorted(rows, key=lambda r: (r["cost_ms"], r["relmse_client_model"])):
        if r["relmse_client_model"] < best:
            best = r["relmse_client_model"]
            front.append(r)
    return front


def plot(rows, path, scenes):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, len(scenes), figsize=(6.5 * len(scenes), 9), squeeze=False)
    for col, scene in enumerate(scenes):
        ax = axes[0][col]
        client = [r for r in rows if r["scene"] == scene and r["renderer"] == "client"]
        for thr in sorted({r["range_threshold"] for r in client}):
            pts = sorted((r for r in client if r["range_threshold"] == thr), key=lambda r: r["cost_ms"])
            ax.plot([r["cost_ms"] for r in pts], [r["relmse_client_model"] for r in pts], "o-", label=f"range threshold {thr:g}")
            for r in pts:
                ax.annotate(str(r["vpl_budget"]), (r["cost_ms"], r["relmse_client_model"]), fontsize=7, xytext=(3, 3), textcoords="offset points")
        front = pareto(client)
        ax.plot([r["cost_ms"] for r in front], [r["relmse_client_model"] for r in front], "k--", lw=0.8, label="Pareto front")
        full = sorted((r for r in client if r["range_threshold"] == 0.05), key=lambda r: r["cost_ms"])
        ax.plot([r["cost_ms"] for r in full], [r["relmse_full"] for r in full], "s:", color="grey", label="vs full reference (thr 0.05)")
        noise = [r["reference_noise"] for r in client]
        if noise:
            ax.axhline(max(noise), color="red", lw=0.6, ls=":", label="reference noise")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("server solve + client frame [ms] (llvmpipe, 2 cores)")
        ax.set_ylabel("relative MSE vs client-model reference")
        ax.set_title(f"{scene}: error vs run time (labels: VPL budget)")
        ax.legend(fontsize=7)
        ax = axes[1][col]
        gather = [r for r in rows if r["scene"] == scene and r["renderer"] == "cpu-gather"]
        for v in sorted({r["vpl_budget"] for r in gather}):
            pts = sorted((r for r in gather if r["vpl_budget"] == v), key=lambda r: r["vpl_clamp"])
            xs = [max(r["vpl_clamp"], 1e-4) for r in pts]
            ax.plot(xs, [r["relmse_client_model"] for r in pts], "o-", label=f"{v} VPLs: relMSE")
            ax.plot(xs, [abs(r["rel_bias_client_model"]) for r in pts], "x:", label=f"{v} VPLs: |rel. bias|")
        ax.axvline(CLIENT_CLAMP, color="grey", lw=0.6, ls="--", label="client's clamp")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("VPL 1/d² clamp distance / scene diagonal (0 plotted at 1e-4)")
        ax.set_ylabel("error vs client-model reference")
        ax.set_title(f"{scene}: VPL clamp sweep (CPU twin of the client)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=str(Path(__file__).resolve().parent), help="build folder with the binaries and scenes/")
    ap.add_argument("--out", help="output folder (default: <build>/eval)")
    ap.add_argument("--scenes", default="cornell,atrium")
    ap.add_argument("--quick", action="store_true", help="small images and reference sample counts, every VPL budget, one point per other setting (minutes)")
    ap.add_argument("--width", type=int)
    ap.add_argument("--height", type=int)
    ap.add_argument("--ref-spp", type=int, help="client-model reference samples per pixel, two halves of different seeds (the full one gets a quarter)")
    ap.add_argument("--bounces", type=int, default=1, help="VPL bounces (the client-model reference uses bounces + 1)")
    ap.add_argument("--vpls", type=number_list(int), help="VPL budgets swept at range threshold 0.05 (default 64,256,1024,4096,16384)")
    ap.add_argument("--thresholds", type=number_list(float), help="VPL range thresholds swept at --threshold-vpls")
    ap.add_argument("--threshold-vpls", type=number_list(int), help="VPL budgets of the range threshold sweep")
    ap.add_argument("--clamps", type=number_list(float), help="VPL 1/d^2 clamp distances (fractions of the diagonal) for the CPU twin")
    ap.add_argument("--clamp-vpls", type=number_list(int), help="VPL budgets of the clamp sweep")
    args = ap.parse_args()
    args.width = args.width or (128 if args.quick else 256)
    args.height = args.height or (96 if args.quick else 192)
    # The Cornell box is lit by a narrow spot, so its indirect light is found by few gather paths
    # and needs more samples than the atrium for the same noise.
    default_spp = {"cornell": 8192 if args.quick else 16384, "atrium": 1024 if args.quick else 2048}
    vpl_list = args.vpls or (QUICK_VPLS if args.quick else FULL_VPLS)
    thresholds = args.thresholds or (QUICK_THRESHOLDS if args.quick else FULL_THRESHOLDS)
    threshold_vpls = args.threshold_vpls or (QUICK_THRESHOLD_VPLS if args.quick else THRESHOLD_VPLS)
    clamps = args.clamps or (QUICK_CLAMPS if args.quick else FULL_CLAMPS)
    clamp_vpls = args.clamp_vpls or (QUICK_CLAMP_VPLS if args.quick else CLAMP_VPLS)
    if flip_evaluator is None:
        print("lightwire-eval: no flip_evaluator module: mean FLIP left out (pip install flip-evaluator)", file=sys.stderr)
    scenes = [s for s in args.scenes.split(",") if s]
    run = Runner(args)
    run.default_spp = default_spp
    rows = []
    for scene in scenes:
        print(f"{scene}:", flush=True)
        ref_client, noise_client = run.reference(scene, "client-model", args.bounces)
        ref_full, _ = run.reference(scene, "full", args.bounces)
        probe, *_ = run.client_run(scene, vpl_list[0], 0.05, args.bounces)
        twin, *_ = run.gather_run(scene, vpl_list[0], 0.05, args.bounces, [CLIENT_CLAMP])
        mask = geometry_mask(probe, twin[0])
        print(f"  geometry mismatch rasteriser vs ray caster: {int((~mask).sum())} of {mask.size} pixels, left out of relMSE", flush=True)
        settings = [(v, 0.05) for v in vpl_list]
        settings += [(v, t) for v in threshold_vpls for t in thresholds if t != 0.05]
        for vpls, thr in settings:
            img, count, rays, solve_ms, frame_ms = run.client_run(scene, vpls, thr, args.bounces)
            row = dict(scene=scene, renderer="client", vpl_budget=vpls, vpls=count, bounces=args.bounces, range_threshold=thr,
                       vpl_clamp=CLIENT_CLAMP, solve_ms=solve_ms, rays=rays, frame_ms=frame_ms, cost_ms=solve_ms + frame_ms,
                       relmse_client_model=rel_mse(img, ref_client, mask), relmse_full=rel_mse(img, ref_full, mask),
                       relmse_unmasked=rel_mse(img, ref_client), flip_client_model=mean_flip(img, ref_client, mask),
                       rel_bias_client_model=rel_bias(img, ref_client), reference_noise=noise_client)
            rows.append(row)
            print(f"  client  {vpls:6d} VPL budget ({count:6d} VPLs), range thr {thr:<6g}: solve {solve_ms:8.2f} ms, frame {frame_ms:9.1f} ms, "
                  f"relMSE {row['relmse_client_model']:.4g} (vs full {row['relmse_full']:.4g}), bias {row['rel_bias_client_model']:+.3%}"
                  f"{fmt_flip(row)}", flush=True)
        for vpls in clamp_vpls:
            imgs, count, rays, solve_ms, gather_ms = run.gather_run(scene, vpls, 0.05, args.bounces, clamps)
            for c, img in zip(clamps, imgs):
                row = dict(scene=scene, renderer="cpu-gather", vpl_budget=vpls, vpls=count, bounces=args.bounces, range_threshold=0.05,
                           vpl_clamp=c, solve_ms=solve_ms, rays=rays, frame_ms=gather_ms, cost_ms=solve_ms + gather_ms,
                           relmse_client_model=rel_mse(img, ref_client, mask), relmse_full=rel_mse(img, ref_full, mask),
                           relmse_unmasked=rel_mse(img, ref_client), flip_client_model=mean_flip(img, ref_client, mask),
                           rel_bias_client_model=rel_bias(img, ref_client), reference_noise=noise_client)
                rows.append(row)
                print(f"  gather  {vpls:6d} VPL budget ({count:6d} VPLs), clamp {c:<6g}: relMSE {row['relmse_client_model']:.4g}, "
                      f"bias {row['rel_bias_client_model']:+.3%}{fmt_flip(row)}", flush=True)
            # The CPU twin must agree with the real client at the client's clamp, or the sweep means nothing.
            twin = [r for r in rows if r["scene"] == scene and r["renderer"] == "client" and r["vpl_budget"] == vpls and r["range_threshold"] == 0.05]
            if twin and CLIENT_CLAMP in clamps:
                img_client = read_pfm(run.work / f"{scene}-v{vpls}-t0.05-b{args.bounces}.pfm")
                twin_img = imgs[clamps.index(CLIENT_CLAMP)]
                print(f"  check   cpu-gather vs lightwire-client at clamp {CLIENT_CLAMP}: relMSE {rel_mse(twin_img, img_client, mask):.3g} "
                      f"(all pixels: {rel_mse(twin_img, img_client):.3g})")
        print(f"  reference noise (relMSE of the reference itself): {noise_client:.3g}")

    csv_path, png_path = run.out / "eval.csv", run.out / "eval.png"
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    try:
        plot(rows, png_path, scenes)
    except ImportError as e:
        print(f"lightwire-eval: no plot ({e}); install python3-matplotlib", file=sys.stderr)
    print(f"\nwrote {csv_path} and {png_path}")
    for scene in scenes:
        print(f"\nPareto-optimal settings for {scene} (server solve + client frame; error vs client-model reference):")
        for r in pareto([r for r in rows if r["scene"] == scene and r["renderer"] == "client"]):
            print(f"  --vpls {r['vpl_budget']:<6d} --vpl-range-threshold {r['range_threshold']:<6g} {r['cost_ms']:9.1f} ms  relMSE {r['relmse_client_model']:.4g}")
        g = [r for r in rows if r["scene"] == scene and r["renderer"] == "cpu-gather"]
        if g:
            b = min(g, key=lambda r: r["relmse_client_model"])
            print(f"  best VPL clamp (CPU twin): {b['vpl_clamp']:g} of the diagonal at {b['vpl_budget']} VPLs, relMSE {b['relmse_client_model']:.4g}")


if __name__ == "__main__":
    main()
