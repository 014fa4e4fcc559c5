#!/usr/bin/env bash
# Create .venv and install the pinned dependencies and the five workspace
# packages (editable). Idempotent: when nothing that affects the install has
# changed since the last successful run, it returns in well under a second.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
venv="$root/.venv"
stamp="$venv/.usm-setup-stamp"
packages=(usm_msgs_py usm_sim usm_motion_control usm_guidance usm_bringup)

# Everything that changes what gets installed goes into the fingerprint.
fingerprint() {
  cat requirements.txt constraints.txt \
    ros_ws/src/*/setup.py ros_ws/src/*/setup.cfg ros_ws/src/*/package.xml 2>/dev/null \
    | sha256sum | cut -d' ' -f1
}

want="$(fingerprint)"
if [[ -x "$venv/bin/python" && -f "$stamp" && "$(cat "$stamp")" == "$want" ]]; then
  exit 0
fi

python="${PYTHON:-python3}"
if ! "$python" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
  echo "setup.sh: Python >= 3.11 is required, '$python' is $("$python" --version 2>&1)" >&2
  exit 1
fi
if [[ ! -x "$venv/bin/python" ]]; then
  echo "setup.sh: creating $venv"
  "$python" -m venv "$venv"
fi
echo "setup.sh: installing pinned dependencies (first run takes a few minutes)"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
  -r requirements.txt -c constraints.txt
echo "setup.sh: installing workspace packages in editable mode"
args=()
for p in "${packages[@]}"; do args+=(-e "ros_ws/src/$p"); done
# The build backend is the pinned setuptools above, not whatever version an
# isolated build environment would fetch.
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
  --no-build-isolation "${args[@]}"
# Debian packages for the viewer test (tests/test_viewer.py: a real X display and a
# screenshot). Optional: without them that test is skipped with its reason.
if ! command -v Xvfb >/dev/null || ! command -v import >/dev/null; then
  if [[ $(id -u) == 0 ]] && command -v apt-get >/dev/null; then
    echo "setup.sh: installing xvfb and imagemagick (Debian) for the viewer test"
    { apt-get update -qq && apt-get install -y -qq --no-install-recommends xvfb imagemagick; } \
      >/dev/null 2>&1 || echo "setup.sh: could not install xvfb/imagemagick; the viewer test will be skipped"
  else
    echo "setup.sh: no Xvfb/ImageMagick (apt-get install xvfb imagemagick); the viewer test will be skipped"
  fi
fi
echo "$want" > "$stamp"
echo "setup.sh: ready ($venv)"
