#!/usr/bin/env bash
# Builds the ROS interface packages that the pip wheels of ROS 2 Jazzy lack (nav2_msgs' planner
# actions, tf2_msgs' TFMessage) from the definitions under interfaces/, with rosidl, and installs
# them into the venv the way the wheels install theirs: libraries in <venv>/lib (which the
# wheels' bootstrapper puts on the library path), the Python package in site-packages, the ament
# index and cmake files in <venv>/share. Then `import nav2_msgs.action` works in the venv's
# python with no environment to set.
#
# Usage: scripts/build_interfaces.sh [VENV]   (default .venv; `make setup` calls it)
# A package that is already importable from elsewhere (a full ROS 2 install) is left alone; one
# this script installed before is rebuilt only when its definitions changed.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENV="${1:-$ROOT/.venv}"
PY="$VENV/bin/python"
if [[ ! -x "$PY" ]]; then
  echo "build_interfaces: no python at $PY (make the venv first: make setup)" >&2
  exit 1
fi
PREFIX="$("$PY" -c 'import sys; print(sys.prefix)')"
BUILD="$ROOT/build/interfaces"
JOBS="${JOBS:-$(nproc 2>/dev/null || echo 2)}"

# package name -> a module it must provide
declare -A PROBE=(
  [tf2_msgs]="tf2_msgs.msg:TFMessage"
  [nav2_msgs]="nav2_msgs.action:ComputePathToPose,ComputePathThroughPoses"
)

importable() {  # $1 = module:names
  "$PY" - "$1" <<'EOF' >/dev/null 2>&1
import importlib, sys
module, names = sys.argv[1].split(":")
m = importlib.import_module(module)
for name in names.split(","):
    getattr(m, name)
EOF
}

needs_build() {  # $1 = package
  local pkg="$1" src="$ROOT/interfaces/$1"
  if ! importable "${PROBE[$pkg]}"; then
    return 0
  fi
  if [[ ! -f "$PREFIX/share/$pkg/.built-from-rgg-ros" ]]; then
    echo "build_interfaces: $pkg is importable from elsewhere (a ROS install); using it"
    return 1
  fi
  # ours: rebuild when a definition differs from the installed one
  local f rel
  while IFS= read -r f; do
    rel="${f#"$src"/}"
    if ! cmp -s "$f" "$PREFIX/share/$pkg/$rel"; then
      echo "build_interfaces: $pkg/$rel changed; rebuilding"
      return 0
    fi
  done < <(find "$src/msg" "$src/action" "$src/srv" -type f 2>/dev/null)
  echo "build_interfaces: $pkg up to date in $PREFIX"
  return 1
}

for tool in cmake cc c++; do
  command -v "$tool" >/dev/null || { echo "build_interfaces: $tool not found (apt-get install cmake gcc g++)" >&2; exit 1; }
done

# tf2_msgs first: nothing of ours depends on it, but keep a fixed order for readable logs
for pkg in tf2_msgs nav2_msgs; do
  needs_build "$pkg" || continue
  start=$SECONDS
  log="$BUILD/$pkg.log"
  rm -rf "$BUILD/$pkg"
  mkdir -p "$BUILD/$pkg"
  echo "build_interfaces: building $pkg into $PREFIX (log $log)"
  # AMENT_PREFIX_PATH: rosidl looks its generators and typesupports up in the ament index
  if ! (
    export AMENT_PREFIX_PATH="$PREFIX${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export PATH="$VENV/bin:$PATH"
    cmake -S "$ROOT/interfaces/$pkg" -B "$BUILD/$pkg" \
      -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_PREFIX_PATH="$PREFIX" \
      -DCMAKE_INSTALL_PREFIX="$PREFIX" \
      -DPython3_EXECUTABLE="$PY" \
      -DBUILD_TESTING=OFF
    cmake --build "$BUILD/$pkg" -j "$JOBS"
    cmake --install "$BUILD/$pkg"
  ) >"$log" 2>&1; then
    tail -40 "$log" >&2
    echo "build_interfaces: building $pkg failed; the full log is $log" >&2
    exit 1
  fi
  touch "$PREFIX/share/$pkg/.built-from-rgg-ros"
  if ! importable "${PROBE[$pkg]}"; then
    echo "build_interfaces: $pkg was installed into $PREFIX but ${PROBE[$pkg]} does not import" >&2
    "$PY" -c "import ${PROBE[$pkg]%%:*}" >&2 || true
    exit 1
  fi
  echo "build_interfaces: $pkg built and installed in $((SECONDS - start)) s"
done
