#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# docs/viewer.md's cmu_avatar.map, taken from the page itself: it loads, and onto castle-game-engine-doc's
# avatar.gltf it leaves no target joint unmapped (the automatic map leaves the arms out). Skipped (77)
# when the avatar is not installed.
# Usage: doc_avatar_map_test.sh ANIMERA_BINARY CAPTURE.bvh DOCS_DIR
set -euo pipefail
animera=$1
capture=$2
docs=$3
avatar=/usr/share/doc/castle-game-engine-doc/examples/third_person_navigation/data/avatar/avatar.gltf
[ -f "$avatar" ] || { echo "SKIP: castle-game-engine-doc is not installed"; exit 77; }
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
sed -n '/^    # cmu_avatar.map/,/^$/p' "$docs/viewer.md" | sed 's/^    //' > "$dir/cmu_avatar.map"
[ "$(grep -c ' = ' "$dir/cmu_avatar.map")" -ge 10 ] || { echo "FAIL: no map found in docs/viewer.md"; exit 1; }
"$animera" retarget --source "$capture" --target "$avatar" --map "$dir/cmu_avatar.map" --out "$dir/out.csv" > "$dir/with" 2>&1
grep -q "unmapped target joints (keep their rest rotation): (none)" "$dir/with" || { echo "FAIL: with the map:"; cat "$dir/with"; exit 1; }
"$animera" retarget --source "$capture" --target "$avatar" --out "$dir/out.csv" > "$dir/without" 2>&1
grep "unmapped target joints" "$dir/without" | grep -q "Arm1.L" || { echo "FAIL: the automatic map already maps the arms:"; cat "$dir/without"; exit 1; }
echo "ok"
