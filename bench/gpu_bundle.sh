#!/usr/bin/env bash
# Packs what bench/gpu_figures.sh runs into one folder for a GPU machine that has a driver, CUDA and a
# compiler but no package registry: the executables (stripped), the shared libraries they load that a bare
# system lacks (found with ldd, so a changed dependency is picked up), and the scenes the figures use.
#
#   bench/gpu_bundle.sh BUILD_DIR OUT_DIR
#
# Left out, as the GPU machine has its own: the C and C++ runtimes, and the GL loaders (glvnd's libEGL,
# libGLESv2, libOpenGL, libGLdispatch), which must come from that machine's driver install. There:
#   LD_LIBRARY_PATH=OUT_DIR/lib bench/gpu_figures.sh OUT_DIR FIGURES_DIR
# (gpu_figures.sh adds BIN_DIR/lib to LD_LIBRARY_PATH itself when it is there).
set -euo pipefail
[ $# = 2 ] || { echo "usage: $0 BUILD_DIR OUT_DIR" >&2; exit 2; }
build=$1 out=$2
[ -d "$build" ] || { echo "$0: no folder $build" >&2; exit 2; }
# The executables gpu_figures.sh names: those it needs, then those it runs where present.
{ read -r -a executables; read -r -a optional; } < <(bash "$(dirname "$0")/gpu_figures.sh" --executables)
for e in "${executables[@]}"; do
  [ -x "$build/$e" ] || { echo "$0: $build/$e not found: build it first (./lightwire build)" >&2; exit 2; }
done
for s in atrium fog cornell; do
  [ -d "$build/scenes/$s" ] || { echo "$0: $build/scenes/$s not found (ninja -C $build lightwire-scenes)" >&2; exit 2; }
done

rm -rf "$out"
mkdir -p "$out/lib" "$out/scenes"
packed=()
for e in "${executables[@]}" "${optional[@]}"; do
  [ -x "$build/$e" ] || continue
  strip -o "$out/$e" "$build/$e"
  packed+=("$out/$e")
done
# What a bare system has: glibc's libraries, the compiler's C++ runtime, and the GL loaders.
system='^(libc|libm|libpthread|libdl|librt|libresolv|ld-linux-x86-64|libstdc\+\+|libgcc_s|libEGL|libGLESv2|libGL|libGLX|libOpenGL|libGLdispatch)\.so'
ldd "${packed[@]}" | awk '$2 == "=>" && $3 ~ /^\// { print $1, $3 }' | sort -u | while read -r name path; do
  [[ $name =~ $system ]] || cp -L "$path" "$out/lib/$name"
done
for s in atrium fog cornell; do cp -r "$build/scenes/$s" "$out/scenes/"; done
echo "packed ${#packed[@]} executables, $(ls "$out/lib" | wc -l) libraries ($(ls "$out/lib" | tr '\n' ' ')) and 3 scenes into $out: $(du -sh "$out" | cut -f1)"
