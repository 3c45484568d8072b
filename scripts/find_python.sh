#!/usr/bin/env bash
# Print the interpreter to build the virtual environment with: Python 3.12 (ROS 2 Jazzy's) on PATH
# or through pyenv, else 3.11 (the other version the ros-jazzy wheels exist for).
set -eu
ok() { "$1" -c 'import sys; sys.exit(0 if sys.version_info[:2] in ((3, 12), (3, 11)) else 1)' 2>/dev/null; }
for minor in 3.12 3.11; do
  for cand in "python$minor" \
              "$(pyenv root 2>/dev/null)/versions/$minor"*/bin/python \
              "$HOME/.pyenv/versions/$minor"*/bin/python \
              "/usr/bin/python$minor"; do
    if command -v "$cand" >/dev/null 2>&1 && ok "$(command -v "$cand")"; then
      command -v "$cand"; exit 0
    fi
  done
done
if command -v python3 >/dev/null 2>&1 && ok python3; then command -v python3; exit 0; fi
echo "error: need Python 3.12 or 3.11 (the ros-jazzy wheels exist for these only);" \
     "install one, e.g. 'pyenv install 3.12'" >&2
exit 1
