#!/usr/bin/env bash
# Camera set-up (optional part of `make setup`; `make camera-setup` runs it strictly):
# Debian's Aravis 0.8 (library, GObject-introspection typelib, tools) and python3-gi,
# then Debian's `gi` package linked into the venv -- `gi` alone, not the rest of
# /usr/lib/python3/dist-packages (the venv's CPython 3.11 loads Debian's 3.11 build).
# Needed by the `aravis` camera source and by the camera tests (tests/emulated_camera.py).
#
#   tools/setup_camera.sh           as part of make setup: a failure warns, never fails the set-up
#   tools/setup_camera.sh --strict  a failure is an error (make camera-setup)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PACKAGES=(libaravis-0.8-0 gir1.2-aravis-0.8 aravis-tools python3-gi)
APT_CMD="apt-get install -y ${PACKAGES[*]}"
SYSTEM_GI=/usr/lib/python3/dist-packages/gi
strict=0
[ "${1:-}" = "--strict" ] && strict=1

give_up() {
  if [ "$strict" = 1 ]; then
    echo "camera-setup: failed: $*" >&2
    exit 1
  fi
  echo "bootstrap: camera step skipped (only the aravis camera source and the camera tests need it): $*" >&2
  exit 0
}

missing=()
for pkg in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  command -v apt-get >/dev/null 2>&1 || give_up "missing ${missing[*]} and apt-get is not available (not Debian?)"
  if [ "$(id -u)" != 0 ]; then
    give_up "missing ${missing[*]}; as root run: $APT_CMD   (then: make camera-setup)"
  fi
  echo "bootstrap: installing the camera packages (${missing[*]})"
  { apt-get install -y -qq "${missing[@]}" >/dev/null 2>&1 \
      || { apt-get update -qq && apt-get install -y -qq "${missing[@]}" >/dev/null; }; } \
    || give_up "apt-get could not install ${missing[*]}: $APT_CMD"
fi

[ -x "$VENV/bin/python" ] || give_up "no venv at $VENV (run make setup first)"
site="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
[ -L "$site/gi" ] && [ ! -e "$site/gi" ] && rm "$site/gi"   # a link left by an older python3-gi
if [ ! -e "$site/gi" ]; then
  [ -d "$SYSTEM_GI" ] || give_up "python3-gi is installed but $SYSTEM_GI is missing"
  ln -s "$SYSTEM_GI" "$site/gi"
fi
"$VENV/bin/python" -c 'import gi; gi.require_version("Aravis", "0.8"); from gi.repository import Aravis' 2>/dev/null \
  || give_up "the venv cannot import Aravis 0.8 through gi ($site/gi -> $(readlink "$site/gi" || echo '?'))"
