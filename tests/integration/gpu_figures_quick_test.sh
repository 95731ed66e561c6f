#!/usr/bin/env bash
# bench/gpu_figures.sh --quick on this machine's GL (llvmpipe in CI): every step runs, and the summary
# still finds each figure in its tool's output (a changed table format would otherwise only show on the
# GPU machine, as a summary with lines missing). It runs from the folder bench/gpu_bundle.sh packs, as
# the GPU machine does, so a bundle that lacks an executable or a scene fails here too.
#   gpu_figures_quick_test.sh SOURCE_DIR BUILD_DIR WORK_DIR
set -u
src=$1 build=$2 work=$3
rm -rf "$work"
bash "$src/bench/gpu_bundle.sh" "$build" "$work/bundle" || { echo "FAIL: bench/gpu_bundle.sh exited with $?"; exit 1; }
bash "$src/bench/gpu_figures.sh" "$work/bundle" "$work" --quick || { echo "FAIL: bench/gpu_figures.sh --quick exited with $?"; exit 1; }
status=0
expect() {
  grep -qE "$1" "$work/summary.txt" || { echo "FAIL: the summary has no line matching '$1'"; status=1; }
}
expect '^primitives compact 50% +2\^17: [0-9.]+ ms'
expect '^primitives exclusive scan +2\^17: [0-9.]+ ms'
expect '^primitives sort keys u32 +2\^17: [0-9.]+ ms'
for op in 'compact 50%' 'exclusive scan'; do
  expect "^primitives $op +2\\^17, step 3 from each chunk's end: [0-9.]+ ms against [0-9.]+ \\([0-9.]+x\\)"
done
expect '^GL 4.5 clustered deferred, +1000 lights: BVH build \+ assignment [0-9.]+ ms, frame [0-9.]+ ms \(GPU\), [0-9.]+ lights per sample \(exact [0-9.]+\), memory [0-9.]+ MiB'
for v in default --no-depth-prepass --half-gbuffer --compact-gbuffer; do
  expect "^GL 4.5 clustered deferred, 1000 lights, $v: G-buffer ([0-9.]+|-) ms, frame [0-9.]+ ms \\(GPU\\)"
done
for mode in clustered tiled brute; do expect "^ES 3.0 client, $mode, [0-9]+ lights: [0-9.]+ ms median GPU frame"; done
expect '^ES 3.0 client, clustered, --slice-depth 1 \(cube slices\): [0-9.]+ ms median GPU frame'
expect '^light volume \(shadow map 256, dynamic tessellation, [0-9]+ triangles; fixed grid [0-9.]+ ms\): [0-9.]+ ms, rel. L1 [0-9.]+'
expect '^  (ray marching at equal time|equal time), against the reference: '
expect '^  (ray marching at equal time|equal time), against the 4096-step march: '
expect '^light volume, hidden boundaries counted: [0-9.]+ ms, [0-9.]+ samples shaded a pixel; all shaded: [0-9.]+ ms, [0-9.]+ a pixel'
expect '^light volume, boundaries counted in front of the surface: [0-9.]+ ms; behind it \(z-fail\): [0-9.]+ ms'
expect '^light volume, tessellated by the stages: [0-9.]+ ms \([0-9]+ triangles\); in compute: [0-9.]+ ms \([0-9]+\)'
expect '^GL compute streaming, 2\^17 u32, chunked: read [0-9.]+ GB/s'
[ $status = 0 ] && echo "summary complete"
exit $status
