#!/usr/bin/env bash
# Every GPU figure that the ES 3.0 client, the GL 4.5 path and the media passes are measured by, in one
# run, with a summary against their targets: parallel primitives beside CUB (Paper I, §2), the GL 4.5
# clustered path with 1k … 1M lights (Paper IV, §4.1/§5.1), the ES 3.0 client's frame through EGL ES
# (Paper V, §4.2), light volumes against ray marching at 1080p (Paper II, §3), the GPU tests at full size
# (2^26 primitives) and the cluster assignment on all cores.
#
#   bench/gpu_figures.sh BIN_DIR OUT_DIR [--quick]
#
# BIN_DIR: a build folder, or the folder bench/gpu_bundle.sh packs from one. OUT_DIR gets one log per
# step, media/ (the media evaluation's CSV and images) and summary.txt. --quick runs tiny sizes, to check
# the script on any machine (llvmpipe included); its figures mean nothing. CUB's side runs where nvcc is
# on PATH (CUDA_ARCH=sm_90 for an nvcc without -arch=native). Each step has a time limit; a step that
# fails or times out is reported, the rest still run, and the script exits with 1.
# tests/integration/gpu_figures_quick_test.sh runs --quick in CI and checks the summary's lines.
set -uo pipefail
# What the steps run: the executables they need, and those whose steps run only where present.
# bench/gpu_bundle.sh packs these (`gpu_figures.sh --executables`: one line each).
required=(gl45_primitives_bench clustered_bench lightwire-client lightwire-server lightwire-media-eval cluster_assign_bench)
optional=(gl45_primitives_test gl45_clustered_deferred_test gl45_bandwidth_bench)
[ "${1:-}" = "--executables" ] && { echo "${required[*]}"; echo "${optional[*]}"; exit 0; }
usage() { echo "usage: $0 BIN_DIR OUT_DIR [--quick]" >&2; exit 2; }
[ $# -ge 2 ] || usage
bin=$(cd "$1" 2>/dev/null && pwd) || { echo "$0: no folder $1" >&2; exit 2; }
out=$2
quick=0
[ "${3:-}" = "--quick" ] && quick=1
[ $# -le 2 ] || [ $quick = 1 ] || usage
here=$(cd "$(dirname "$0")" && pwd)
# A folder from bench/gpu_bundle.sh carries the shared libraries a bare GPU machine lacks.
[ -d "$bin/lib" ] && export LD_LIBRARY_PATH="$bin/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
for exe in "${required[@]}"; do
  [ -x "$bin/$exe" ] || { echo "$0: $bin/$exe not found: build it first (./lightwire build)" >&2; exit 2; }
done
[ -f "$bin/scenes/atrium/atrium.gltf" ] && [ -f "$bin/scenes/fog/fog.gltf" ] ||
  { echo "$0: $bin/scenes/ lacks atrium or fog (ninja -C BUILD lightwire-scenes)" >&2; exit 2; }
mkdir -p "$out" && out=$(cd "$out" && pwd) || { echo "$0: cannot create $2" >&2; exit 2; }

if [ $quick = 1 ]; then
  logs=(16 17); lights=1000; width=160; height=90; frames=2; cubRuns=3; mapSize=256; mediaFrames=2; gbufferLights=1000
else
  # frames: the ES 3.0 client's frame took 1.2 s on the H200 (its fragment stage runs on the chip's few
  # graphics units), so 20 frames a mode ran past the step's limit.
  logs=(22 28); lights=1000,10000,100000,1000000; width=1920; height=1080; frames=5; cubRuns=5; mapSize=1024; mediaFrames=20; gbufferLights=100000
fi

# ---- summary: each figure beside its target ----
# The primitives benches' rows ("op words 2^K elems ms ..."), at 2^top: ms[file, op] holds the time.
primitiveRows='
  function row(line,   i, j, n, f, op) { n = split(line, f, " "); for (i = 1; i <= n; ++i) if (f[i] ~ /^2\^/) break;
    if (i > n || f[i] != "2^" top) return; op = f[1]; for (j = 2; j < i; ++j) op = op " " f[j]; ms[FILENAME, op] = f[i + 2] }
  { row($0) }
'
summary() {
  echo "device: $(head -1 "$out/device.txt"), $(nproc) cores"
  grep -h -m1 '^context:' "$out/primitives.txt" 2>/dev/null
  # Primitives at the largest size both ran: GL ms / CUB ms (scan and compaction from their run at that
  # size alone, where there is one).
  awk -v top="${logs[1]}" "$primitiveRows"'
    END { tgt["compact 50%"] = 1.25; tgt["exclusive scan"] = 1.25; tgt["sort keys u32"] = 2.0
      for (op in tgt) { g = ms[ARGV[3], op] != "" ? ms[ARGV[3], op] : ms[ARGV[1], op]; c = ms[ARGV[2], op]
        if (g == "") { printf "primitives %-15s 2^%s: not measured\n", op, top; continue }
        if (c == "") printf "primitives %-15s 2^%s: %s ms (no CUB figure)   target <= %.2fx CUB\n", op, top, g, tgt[op]
        else printf "primitives %-15s 2^%s: %s ms, CUB %s ms = %.2fx   target <= %.2fx %s\n", op, top, g, c, g / c, tgt[op], (g / c <= tgt[op] ? "met" : "MISSED") } }
  ' "$out/primitives.txt" "$([ -f "$out/cub.txt" ] && echo "$out/cub.txt" || echo /dev/null)" \
    "$([ -f "$out/primitives_top.txt" ] && echo "$out/primitives_top.txt" || echo /dev/null)" 2>/dev/null
  # Step 3 from each chunk's end beside the default, both at the largest size alone.
  awk -v top="${logs[1]}" "$primitiveRows"'
    END { split("compact 50%|exclusive scan", want, "|")
      for (k = 1; k <= 2; ++k) { op = want[k]; d = ms[ARGV[1], op]; e = ms[ARGV[2], op]; c = ms[ARGV[3], op]
        if (d == "" || e == "") continue
        printf "primitives %-15s 2^%s, step 3 from each chunk'"'"'s end: %s ms against %s (%.3fx)", op, top, e, d, e / d
        if (c != "") printf ", %.2fx CUB", e / c
        printf "\n" } }
  ' "$out/primitives_top.txt" "$out/primitives_top_from_end.txt" \
    "$([ -f "$out/cub.txt" ] && echo "$out/cub.txt" || echo /dev/null)" 2>/dev/null
  # The streaming yardstick: Paper I's chunked order with consecutive threads on consecutive vectors (at
  # sizes with no more tiles than workgroups both orders are one tile a workgroup: the bench prints those
  # as interleaved).
  awk '$1 == "dynamic" && $4 == "striped" { order[$3] = 1; line[$3, $5] = sprintf("GL compute streaming, %s u32, chunked: %s %s GB/s", $2, $5, $8) }
    END { o = ("chunked" in order) ? "chunked" : "interleaved"; if ((o, "read") in line) print line[o, "read"]; if ((o, "copy") in line) print line[o, "copy"] }' \
    "$out/bandwidth.txt" 2>/dev/null
  # GL 4.5 clustered: the header names the columns; the last five are MiB.
  awk '
    /bvh\+asg/ && !p { for (i = 1; i <= NF; ++i) if ($i == "bvh+asg") p = i; next }
    p && $2 == "clustered" && $1 ~ /^[0-9]+$/ { n = NF
      printf "GL 4.5 clustered deferred, %7d lights: BVH build + assignment %s ms, frame %s ms (GPU), %s lights per sample (exact %s), memory %.1f MiB\n",
        $1, $p, $(p + 1), $(p + 8), $(p + 9), $(n - 4) + $(n - 3) + $(n - 2) + $(n - 1) + $n
      if ($1 == 1000000) printf "  target: 1M lights assigned in <= 2 ms: %s\n", ($p <= 2 ? "met" : "MISSED")
      if ($1 == 100000) printf "  target: full frame with 100k lights <= 4 ms: %s\n", ($(p + 1) <= 4 ? "met" : "MISSED") }
  ' "$out/clustered.txt" 2>/dev/null
  awk '/^# variant:/ { v = substr($0, 12) } /bvh\+asg/ { for (i = 1; i <= NF; ++i) { if ($i == "GBuffer") g = i; if ($i == "gpu") f = i }; next }
    $2 == "clustered" && $1 ~ /^[0-9]+$/ && g { printf "GL 4.5 clustered deferred, %d lights, %s: G-buffer %s ms, frame %s ms (GPU)\n", $1, v, $g, $f }
  ' "$out/clustered_gbuffer.txt" 2>/dev/null
  # ES 3.0 client (one line per shading mode).
  awk '$1 ~ /^(clustered|tiled|brute)$/ && $4 == "ms" { printf "ES 3.0 client, %s, %s lights: %s ms median GPU frame (wall %s ms)\n", $1, $2, $3, $9 }' \
    "$out/es3_frame.txt" 2>/dev/null
  awk '$1 == "clustered" && $4 == "ms" { printf "ES 3.0 client, clustered, --slice-depth 1 (cube slices): %s ms median GPU frame (wall %s ms)\n", $3, $9 }' \
    "$out/es3_frame_cube_slices.txt" 2>/dev/null
  # Light volumes against ray marching at equal time (log-log interpolation of ray marching's error), by
  # the error against the reference (whose own noise bounds it at large sizes) and against the
  # 4,096-step march of the same shadow map (rel_l1_vs_shadowmap: what the two methods approximate).
  for metric in rel_l1 rel_l1_vs_shadowmap; do
  awk -F, -v map="$mapSize" -v metric="$metric" '
    NR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
    { m = $(col["method"]); t = $(col["ms"]); e = $(col[metric]) }
    m == "lightvolume" { lt = t; le = e; tri = $(col["triangles"]) }
    m == "lightvolume-grid" { gt = t }
    m == "raymarch" { n++; rt[n] = t; re[n] = e; rs[n] = $(col["steps"]) }
    END { if (lt == "") { if (metric == "rel_l1") print "light volume: not measured"; exit }
      against = metric == "rel_l1" ? "the reference" : "the 4096-step march"
      if (metric == "rel_l1") printf "light volume (shadow map %s, dynamic tessellation, %s triangles; fixed grid %s ms): %.3f ms, rel. L1 %.4f   target <= 1 ms: %s\n", map, tri, gt, lt, le, (lt <= 1 ? "met" : "MISSED")
      for (i = 1; i < n; ++i) for (j = i + 1; j <= n; ++j) if (rt[j] < rt[i]) { x = rt[i]; rt[i] = rt[j]; rt[j] = x; x = re[i]; re[i] = re[j]; re[j] = x }
      for (i = 1; i < n; ++i) if (rt[i] <= lt && lt <= rt[i + 1] && rt[i] > 0 && rt[i + 1] > rt[i]) {
        w = (log(lt) - log(rt[i])) / (log(rt[i + 1]) - log(rt[i])); eq = exp(log(re[i]) + w * (log(re[i + 1]) - log(re[i])))
        printf "  ray marching at equal time, against %s: rel. L1 %.4f, %.1fx the light volume'"'"'s (%.4f)   target >= 4x: %s\n", against, eq, eq / le, le, (eq / le >= 4 ? "met" : "MISSED"); exit }
      printf "  equal time, against %s: the light volume'"'"'s %.3f ms lies outside the ray-marching sweep (%.3f ... %.3f ms)\n", against, lt, rt[1], rt[n] }
  ' <(sed 's/"[^"]*"/device/g' "$out/media/media_eval.csv" 2>/dev/null)
  done
  # The hidden-boundary count against shading every boundary (samples passing the depth and stencil tests).
  awk -F, '
    FNR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
    $(col["method"]) == "lightvolume" { ms[++k] = $(col["ms"]); sp[k] = $(col["samples_passed_per_pixel"]) }
    END { if (k == 2) printf "light volume, hidden boundaries counted: %s ms, %s samples shaded a pixel; all shaded: %s ms, %s a pixel\n", ms[1], sp[1], ms[2], sp[2] }
  ' <(sed 's/"[^"]*"/device/g' "$out/media/media_eval.csv" 2>/dev/null) <(sed 's/"[^"]*"/device/g' "$out/media_shade_hidden/media_eval.csv" 2>/dev/null)
  awk -F, '
    FNR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
    $(col["method"]) == "lightvolume" { ms[++k] = $(col["ms"]) }
    END { if (k == 2) printf "light volume, boundaries counted in front of the surface: %s ms; behind it (z-fail): %s ms\n", ms[1], ms[2] }
  ' <(sed 's/"[^"]*"/device/g' "$out/media/media_eval.csv" 2>/dev/null) <(sed 's/"[^"]*"/device/g' "$out/media_count_behind/media_eval.csv" 2>/dev/null)
  # The light volume with its triangles from the compute pass, beside the default's (tessellation stages).
  awk -F, '
    FNR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
    $(col["method"]) == "lightvolume" { ms[++k] = $(col["ms"]); tri[k] = $(col["triangles"]) }
    END { if (k == 2) printf "light volume, tessellated by the stages: %s ms (%s triangles); in compute: %s ms (%s)\n", ms[1], tri[1], ms[2], tri[2] }
  ' <(sed 's/"[^"]*"/device/g' "$out/media/media_eval.csv" 2>/dev/null) <(sed 's/"[^"]*"/device/g' "$out/media_other_tessellation/media_eval.csv" 2>/dev/null)
  for t in primitives_test clustered_test; do
    [ -f "$out/$t.txt" ] && echo "$t: $(grep -E '^\[  (PASSED|FAILED)  \]' "$out/$t.txt" | tr '\n' ' ')"
  done
  [ -f "$out/assign.txt" ] && grep '^BM_Assign' "$out/assign.txt" | awk '{ printf "CPU assignment %s: %s %s\n", $1, $2, $3 }'
  [ ${#failed[@]} = 0 ] || echo "steps that failed or timed out: ${failed[*]} (logs in $out)"
}

# step NAME SECONDS COMMAND...: runs COMMAND into OUT_DIR/NAME.txt, says how it ended.
failed=()
step() {
  local name=$1 limit=$2; shift 2
  local t0=$SECONDS
  printf '== %-22s' "$name"
  timeout "$limit" "$@" > "$out/$name.txt" 2>&1
  local rc=$?
  if [ $rc = 0 ]; then echo " done in $((SECONDS - t0)) s"; else
    [ $rc = 124 ] && echo " timed out after $limit s" || echo " failed (exit $rc)"
    failed+=("$name"); fi
  summary > "$out/summary.txt"  # so far: a run cut short still leaves the figures it took
}

{ nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader 2>/dev/null || echo "no nvidia-smi"; } > "$out/device.txt"
nvccPid=
if command -v nvcc >/dev/null; then
  nvcc -O3 -std=c++17 -arch="${CUDA_ARCH:-native}" -o "$out/cub_primitives_bench" "$here/gl45/cub/cub_primitives_bench.cu" > "$out/nvcc.txt" 2>&1 &
  nvccPid=$!
fi
step primitives 120 "$bin/gl45_primitives_bench" --min-log2 "${logs[0]}" --max-log2 "${logs[1]}" --runs 5
# Paper I's three steps as written, beside the default that folds step 2 into step 3, inputs written on
# the GPU (no upload between rows).
step primitives_three_steps 90 "$bin/gl45_primitives_bench" --min-log2 "${logs[0]}" --max-log2 "${logs[1]}" --runs 5 --ops compact,scan,sort --gpu-input --three-steps
# Scan and compaction at the largest size alone, in a fresh process: after the smaller sizes in the same
# process their 2^28 rows took up to 3.4x as long in some runs on an H200 (README, "Striped tiles"); a
# slow start of the process, which the settling warm-up covers (README, "Rows that jump at 2^28").
step primitives_top 60 "$bin/gl45_primitives_bench" --min-log2 "${logs[1]}" --max-log2 "${logs[1]}" --runs 9 --ops compact,scan --gpu-input
# The same with step 3 walking each chunk from its end, so that it first re-reads what L2 still holds
# (README, "Step 3 from each chunk's end"), in its own fresh process, beside the default.
step primitives_top_from_end 60 "$bin/gl45_primitives_bench" --min-log2 "${logs[1]}" --max-log2 "${logs[1]}" --runs 9 --ops compact,scan --gpu-input --from-end
# Scan and compaction in one pass with decoupled look-back, beside them.
step primitives_single_pass 90 "$bin/gl45_primitives_bench" --min-log2 "${logs[0]}" --max-log2 "${logs[1]}" --runs 5 --ops compact,scan --gpu-input --single-pass
# The radix sort's two rankings (the multi-split is the default where subgroups carry it) and the time of
# each kernel of it.
step primitives_sort_rankings 90 bash -c '"$0" "$@" --ranking multi-split && "$0" "$@" --ranking rounds' \
  "$bin/gl45_primitives_bench" --min-log2 "${logs[0]}" --max-log2 "${logs[1]}" --runs 5 --ops sort,sortkv --gpu-input --pass-times
# What GL compute streams in the primitives' own access patterns: their yardstick (the copy row runs on a
# copy engine on NVIDIA).
[ -x "$bin/gl45_bandwidth_bench" ] && step bandwidth 60 "$bin/gl45_bandwidth_bench" --min-log2 "${logs[1]}" --max-log2 "${logs[1]}" --runs 5 --workgroups 1056
if [ -n "$nvccPid" ]; then
  if wait "$nvccPid"; then step cub 40 "$out/cub_primitives_bench" "${logs[0]}" "${logs[1]}" "$cubRuns"
  else echo "== cub: nvcc failed ($out/nvcc.txt)"; failed+=(cub); fi
else echo "== cub: no nvcc on PATH, CUB's side not run"; fi
step clustered 90 "$bin/clustered_bench" --scene "$bin/scenes/atrium/atrium.gltf" --width $width --height $height --lights $lights --frames 5
# The G-buffer's variants beside the default (100k lights) (the G-buffer pass is bound by its colour writes there).
step clustered_gbuffer 60 bash -c "for v in '' '--no-depth-prepass' '--half-gbuffer' '--compact-gbuffer'; do echo \"# variant: \${v:-default}\";
  '$bin/clustered_bench' --scene '$bin/scenes/atrium/atrium.gltf' --width $width --height $height --lights $gbufferLights --modes clustered --frames 5 \$v || exit 1; done"
step es3_frame 90 bash "$here/clustering/gpu_frame_time.sh" "$bin" $frames $width $height 6450
# The light volume shading every boundary, the hidden ones too: what the stencil count saves.
step media_shade_hidden 60 bash -c "cd '$bin' && ./lightwire-media-eval --scene scenes/fog/fog.gltf --width $width --height $height \
  --shadow-map $mapSize --frames $mediaFrames --strata 8 --steps 16 --shade-hidden-boundaries --out '$out/media_shade_hidden'"
# The hidden-boundary count the z-fail way, behind the surface (VolumetricSettings::countInFrontOfSurface off).
step media_count_behind 60 bash -c "cd '$bin' && ./lightwire-media-eval --scene scenes/fog/fog.gltf --width $width --height $height \
  --shadow-map $mapSize --frames $mediaFrames --strata 8 --steps 16 --count-behind --out '$out/media_count_behind'"
# The other way to build the dynamic tessellation's triangles (VolumetricSettings::tessellateInCompute).
step media_other_tessellation 60 bash -c "cd '$bin' && ./lightwire-media-eval --scene scenes/fog/fog.gltf --width $width --height $height \
  --shadow-map $mapSize --frames $mediaFrames --strata 8 --steps 16 --tessellate-in-compute --out '$out/media_other_tessellation'"
# Steps from 4: the light volume's time must fall inside the march's sweep for the equal-time comparison.
step media 90 bash -c "cd '$bin' && ./lightwire-media-eval --scene scenes/fog/fog.gltf --width $width --height $height \
  --shadow-map $mapSize --frames $mediaFrames --strata 8 --steps 4 8 16 32 64 128 256 --out '$out/media'"
# The grid beside the default on the front of bench/clustering/grid_sweep.py (cube slices: fewer lighting
# computations, more assignment time); the GPU's frame time decides between them.
MODES=clustered CLIENT_FLAGS="--slice-depth 1" step es3_frame_cube_slices 90 bash "$here/clustering/gpu_frame_time.sh" "$bin" $frames $width $height 6450
if [ $quick = 0 ]; then
  [ -x "$bin/gl45_primitives_test" ] && step primitives_test 60 "$bin/gl45_primitives_test" --gtest_also_run_disabled_tests
  [ -x "$bin/gl45_clustered_deferred_test" ] && step clustered_test 60 bash -c "cd '$bin' && ./gl45_clustered_deferred_test"
  step assign 40 "$bin/cluster_assign_bench" --benchmark_filter='AssignThreads|Assign(One|All)Thread.*/0$' --benchmark_min_time=0.2
fi

summary | tee "$out/summary.txt"
[ ${#failed[@]} = 0 ]  # exit status: 1 when a step failed or timed out
