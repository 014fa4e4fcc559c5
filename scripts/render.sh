#!/usr/bin/env bash
# A video of a recorded run, headless (MuJoCo's EGL renderer):
#   scripts/render.sh RUN_DIR|BAG --out FILE.mp4 [--camera follow|top|side] [--speed 4]
#                     [--fps 30] [--from S] [--to S] [--size 640x360] [--still [T]]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/scripts/setup.sh" >/dev/null
export MUJOCO_GL="${MUJOCO_GL:-egl}"
exec "$root/.venv/bin/usm_render" "$@"
