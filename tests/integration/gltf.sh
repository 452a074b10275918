#!/usr/bin/env bash
# The service's scene.glb and `cranesim animate -o scene.glb` through the
# Khronos glTF validator (tests/gltf, pinned); see gltf_test.py.
here=$(cd "$(dirname "$0")" && pwd)
gl="$here/../gltf"
if [ ! -d "$gl/node_modules/gltf-validator" ]; then
  (cd "$gl" && npm ci --no-audit --no-fund >/dev/null 2>&1) || { echo "npm ci failed in tests/gltf"; echo "0 passed, 1 failed"; exit 1; }
fi
cd "$here" && exec /usr/bin/python3 gltf_test.py
