#!/usr/bin/env bash
# Regenerates the replay viewer's bundle, core/assets/replay-viewer.js (committed; the Rust
# side embeds it with include_str!, so neither a build nor CI needs npm): three.js and
# OrbitControls (viewer/package.json pins them, viewer/package-lock.json locks them) and
# knuckle's viewer (viewer/src/viewer.js), bundled, tree-shaken and minified by esbuild
# into one script (an IIFE) that is inlined in every replay page.
set -euo pipefail
cd "$(dirname "$0")/../viewer"
npm ci --no-audit --no-fund
./node_modules/.bin/esbuild src/viewer.js --bundle --minify --format=iife --target=es2020 \
    --legal-comments=inline --outfile=../core/assets/replay-viewer.js
if grep -q '</script' ../core/assets/replay-viewer.js; then
    echo "error: the bundle contains </script and cannot be inlined" >&2
    exit 2
fi
ls -l ../core/assets/replay-viewer.js
