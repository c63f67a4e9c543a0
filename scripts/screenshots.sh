#!/usr/bin/env bash
# Re-takes the viewer pictures of the README and docs/viewer.md, headless, from the commands the
# README shows:
#   docs/img/viewer.png           skidlab run scenarios/paper-circle.toml --plant all --controller robust --duration 30 --record-every 0.05 --save ...
#   docs/img/viewer-ice-strip.png skidlab validate scenarios/ice-patch-asphalt.toml --duration 16 --record-every 0.05 --save ...
# Needs the rerun viewer of the crate's version (pip install rerun-sdk==0.36.3; set RERUN to
# its path if it is not on PATH) and, without a GPU, software Vulkan (Debian:
# apt-get install mesa-vulkan-drivers).
set -euo pipefail
cd "$(dirname "$0")/.."
RERUN=${RERUN:-rerun}
want=0.36
if ! "$RERUN" --version 2>/dev/null | grep -q " $want"; then
  echo "error: \`$RERUN --version\` is not rerun $want (pip install rerun-sdk==0.36.3, or set RERUN)" >&2
  exit 2
fi
"$RERUN" analytics disable >/dev/null 2>&1 || true
# The headless viewer needs a runtime folder (without one it exits with wgpu errors, no PNG).
if [ -z "${XDG_RUNTIME_DIR:-}" ]; then
  XDG_RUNTIME_DIR=$(mktemp -d)
  export XDG_RUNTIME_DIR
fi
dir=target/screenshots
mkdir -p "$dir" docs/img
cargo run --release -q -p skidlab -- run scenarios/paper-circle.toml --plant all \
  --controller robust --duration 30 --record-every 0.05 --save "$dir/paper-robust.rrd" >/dev/null
cargo run --release -q -p skidlab -- validate scenarios/ice-patch-asphalt.toml --duration 16 --record-every 0.05 \
  --save "$dir/ice-strip.rrd" >/dev/null
shot() {
  "$RERUN" --bind 127.0.0.1 --headless --window-size 1920x1080 --screenshot-to "$2" "$1" \
    >"$dir/rerun.log" 2>&1 || { cat "$dir/rerun.log" >&2; exit 1; }
  echo "wrote $2"
}
shot "$dir/paper-robust.rrd" docs/img/viewer.png
shot "$dir/ice-strip.rrd" docs/img/viewer-ice-strip.png
