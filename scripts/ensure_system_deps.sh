#!/usr/bin/env bash
# Headless rendering needs Mesa's EGL (libegl1, libegl-mesa0, libgl1-mesa-dri, libgbm1). Install them
# with apt-get where we are root and they are missing; otherwise say what to install and go on:
# everything but video rendering works without them.
set -u
pkgs="libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"
missing=""
for p in $pkgs; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing system packages for headless rendering:$missing"
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing) >/dev/null \
    || echo "warning: could not install$missing; videos will not be rendered" >&2
else
  echo "note: headless rendering needs:$missing (apt-get install$missing); videos are skipped" >&2
fi
exit 0
