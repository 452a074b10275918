#!/usr/bin/env bash
# Refreshes static/vendor/three/ from the three.js release pinned in
# static/vendor/package.json + package-lock.json (npm ci: the lockfile's
# integrity hash is checked). The copied files are committed: the page then
# needs no network at run time and no step on a fresh clone. The add-ons'
# bare imports of 'three' are rewritten to the relative module file (an
# import map would be an inline script, which the page's CSP forbids).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
vendor="$root/static/vendor"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp "$vendor/package.json" "$vendor/package-lock.json" "$tmp/"
(cd "$tmp" && npm ci --no-audit --no-fund --ignore-scripts >/dev/null)
src="$tmp/node_modules/three"
out="$vendor/three"
rm -rf "$out"
mkdir -p "$out/addons/controls" "$out/addons/loaders" "$out/addons/utils"
cp "$src/LICENSE" "$out/LICENSE"
cp "$src/build/three.module.js" "$src/build/three.core.js" "$out/"
for f in controls/OrbitControls.js loaders/GLTFLoader.js utils/BufferGeometryUtils.js utils/SkeletonUtils.js; do
  sed -e "s#from 'three';#from '../../three.module.js';#" "$src/examples/jsm/$f" > "$out/addons/$f"
done
version=$(node -p "require('$src/package.json').version")
echo "three.js $version from npm (static/vendor/package-lock.json), copied by scripts/vendor-three.sh" > "$out/VERSION"
echo "static/vendor/three: three.js $version"
