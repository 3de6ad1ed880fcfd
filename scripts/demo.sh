#!/usr/bin/env bash
# The main job on a default input that needs nothing from the user: a real MRI
# head (Colin27, Debian's mricron-data) becomes its scalp surface with pare's
# own marching cubes, is decimated 8.5:1 with topology kept, written as Draco,
# and measured against the extracted surface (Hausdorff, mean distance).
# Output in ./out/ (skin.ply, skin_8.5.drc and its JSON report).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

pare_install_deps "${PARE_DEMO_PACKAGES[@]}"
# note: the options are explicit: ./build is shared with scripts/test.sh,
# which sets its own (tests ON), and neither may inherit the other's cache.
# three.js for the page `pare serve` shows (pinned by server/web/package-lock.json);
# the demo itself does not need it, so a machine without the npm registry still runs it.
(cd "$PARE_ROOT/server/web" && npm ci --no-audit --no-fund) ||
  echo "warning: npm ci in server/web failed: pare serve's page will have no viewer"
pare_build "$PARE_BUILD" -DCMAKE_BUILD_TYPE=Release -DPARE_BUILD_TESTS=OFF -DPARE_BUILD_BENCH=OFF

out="${PARE_OUT:-$PWD/out}"
mkdir -p "$out"
pare="$PARE_BUILD/cli/pare"
"$pare" demo --out "$out"
"$pare" info "$out/skin_8.5.drc"
