#!/usr/bin/env bash
# GPU frame time of the ES 3.0 client through EGL: clustered vs tiled vs brute-force shading of the
# atrium lit by a lightwire-server's VPLs (issue 5; thesis §4.2 for the clustered client, §5.2 for the
# tiled baseline). Meant for the GPU machine; runs anywhere (on llvmpipe: small sizes, few frames).
#
#   bench/clustering/gpu_frame_time.sh BUILD_DIR [FRAMES=60] [WIDTH=1920] [HEIGHT=1080] [VPLS=4096]
#
# Environment: MODES (default "clustered tiled brute") picks the shading modes; CLIENT_FLAGS adds flags to
# every client run, e.g. another cluster grid: CLIENT_FLAGS="--cascades 3 --slice-depth 1" MODES=clustered.
# Starts lightwire-server --scene atrium --vpls VPLS on a free port, then per shading mode runs
#   lightwire-client --headless --scene atrium --server 127.0.0.1:PORT --require-server
#                    --width W --height H --frames N --shading MODE
# and prints its per-frame summary: the sum of the passes' GPU timer queries (GL_EXT_disjoint_timer_query)
# where the context has them, else the wall time to glFinish(); frame 0 (allocation) is left out.
# The camera is the scene's default view, so clustered assigns once, while tiled runs its depth
# pre-pass, read-back and assignment every frame, as §5.2 describes; the wall column shows that cost.
set -euo pipefail
build=${1:?usage: $0 BUILD_DIR [FRAMES] [WIDTH] [HEIGHT] [VPLS]}
frames=${2:-60}
width=${3:-1920}
height=${4:-1080}
vpls=${5:-4096}
for exe in lightwire-server lightwire-client; do
  [ -x "$build/$exe" ] || { echo "$0: $build/$exe not found: build it first (ninja -C $build $exe lightwire-scenes)" >&2; exit 2; }
done
work=$(mktemp -d)
server=
cleanup() {
  if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT
"$build/lightwire-server" --scene atrium --vpls "$vpls" --port 0 --port-file "$work/port" > "$work/server.log" 2>&1 &
server=$!
for _ in $(seq 3000); do
  [ -s "$work/port" ] && break
  kill -0 "$server" 2>/dev/null || { echo "$0: lightwire-server exited:" >&2; cat "$work/server.log" >&2; exit 1; }
  sleep 0.1
done
[ -s "$work/port" ] || { echo "$0: lightwire-server did not report a port in 300 s" >&2; exit 1; }
port=$(cat "$work/port")

echo "atrium, ${width}x${height}, $frames frames per mode, server --vpls $vpls on port $port${CLIENT_FLAGS:+, client $CLIENT_FLAGS}"
printf '%-10s %8s %12s %12s %12s %12s  %s\n' mode lights "gpu median" "gpu mean" "gpu min" "wall median" "gpu time from"
read -r -a extra <<< "${CLIENT_FLAGS:-}"
for mode in ${MODES:-clustered tiled brute}; do
  log="$work/$mode.txt"
  if ! "$build/lightwire-client" --headless --scene atrium --server "127.0.0.1:$port" --require-server --wait 300 \
      --width "$width" --height "$height" --frames "$frames" --shading "$mode" --out "$work/$mode.png" ${extra[@]+"${extra[@]}"} > "$log" 2>&1; then
    echo "$0: lightwire-client --shading $mode failed:" >&2; cat "$log" >&2; exit 1
  fi
  gpu=$(grep '^gpu:' "$log")
  wall=$(grep '^wall:' "$log")
  shaded=$(sed -n 's/^lights: *\([0-9]*\) shaded.*/\1/p' "$log")
  num() { sed -n "s/.*$1 \([0-9.]*\) ms.*/\1/p" <<< "$2"; }
  from=$(sed -n 's/.*(\([^()]*\))$/\1/p' <<< "$gpu")
  printf '%-10s %8s %9s ms %9s ms %9s ms %9s ms  %s\n' "$mode" "$shaded" "$(num median "$gpu")" "$(num mean "$gpu")" "$(num min "$gpu")" \
    "$(num median "$wall")" "$from"
  if [ -n "${LIGHTWIRE_KEEP_LOGS:-}" ]; then cp "$log" "$LIGHTWIRE_KEEP_LOGS/gpu_frame_time_$mode.txt"; fi
done
grep -h '^context:' "$work/clustered.txt" || true
