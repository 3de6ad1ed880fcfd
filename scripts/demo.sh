#!/usr/bin/env bash
# The main job on a default input that needs nothing from the user: a real MRI
# head (Colin27, Debian's mricron-data) is turned into a ~1M-triangle scalp
# surface, then decimated 8.5:1 with topology kept, and the result measured
# against the input (Hausdorff, mean distance, normals). Output in ./out/.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

pare_install_deps "${PARE_DEMO_PACKAGES[@]}"
pare_build "$PARE_BUILD" -DCMAKE_BUILD_TYPE=Release -DPARE_BUILD_TESTS=OFF -DPARE_BUILD_BENCH=OFF

out="${PARE_OUT:-$PWD/out}"
mkdir -p "$out"
input="$out/skin.ply"
if [ ! -f "$input" ]; then
  echo "== Making the default input: the scalp of /usr/share/mricron/templates/ch2.nii.gz"
  /usr/bin/python3 "$PARE_ROOT/bench/scripts/make_surface.py" /usr/share/mricron/templates/ch2.nii.gz \
    25 0.9 "$input" --sigma 0.7 > "$out/skin.json"
fi
pare="$PARE_BUILD/cli/pare"
"$pare" info "$input"
echo "== Decimating 8.5:1"
"$pare" decimate "$input" -o "$out/skin_8.5.ply" --ratio 8.5 --measure --report "$out/skin_8.5.json"
"$pare" info "$out/skin_8.5.ply"
echo "Result: $out/skin_8.5.ply (report: $out/skin_8.5.json)"
