#!/usr/bin/env bash
# The test command: brings what the tests need, then runs `cargo test --release`.
#
#   scripts/test.sh [ARGS...]      # ARGS go to cargo test, e.g. scripts/test.sh --test walls
#
# - the Rerun viewer of the SDK's exact version (pip `rerun-sdk`, which ships the `rerun`
#   binary) and VTK's XML readers (pip `vtk`), in a virtual environment under
#   target/test-env (made once; `rm -rf target/test-env` starts afresh);
# - a software Vulkan (Debian's mesa-vulkan-drivers) so the viewer renders without a GPU,
#   installed with apt when run as root, otherwise named with the line that installs it.
# The viewer and VTK tests fail, naming what is missing, rather than pass without their tool.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
env_dir=$root/target/test-env
rerun_version=$(sed -n 's/^re_sdk = { version = "=\([0-9.]*\)".*/\1/p' Cargo.toml)
vtk_version=9.7.1
want="rerun-sdk==$rerun_version vtk==$vtk_version"

python=$(command -v python3 || true)
[ -n "$python" ] || { echo "error: python3 is needed for the viewer and VTK tests" >&2; exit 2; }

if [ "$(cat "$env_dir/.installed" 2>/dev/null)" != "$want" ]; then
  echo "== test environment: $want into target/test-env"
  rm -rf "$env_dir"
  mkdir -p "$root/target"
  if "$python" -m venv "$env_dir" 2>/dev/null && [ -x "$env_dir/bin/pip" ]; then
    pip=("$env_dir/bin/python" -m pip)
  else
    # Debian's bare python3 has no venv module (python3-venv): fall back to a plain target dir.
    rm -rf "$env_dir"
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null && ! "$python" -m pip --version >/dev/null 2>&1; then
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-pip >/dev/null 2>&1 \
        || { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-pip >/dev/null; }
    fi
    pip=("$python" -m pip)
    "${pip[@]}" --version >/dev/null 2>&1 \
      || { echo "error: neither venv nor pip works for $python (apt-get install python3-venv)" >&2; exit 2; }
    mkdir -p "$env_dir"
    pip+=(--target "$env_dir/lib/site")
  fi
  "${pip[@]}" install --quiet --disable-pip-version-check "rerun-sdk==$rerun_version" "vtk==$vtk_version"
  echo "$want" >"$env_dir/.installed"
fi
export PATH="$env_dir/bin:$env_dir/lib/site/bin:$PATH"
[ -d "$env_dir/lib/site" ] && export PYTHONPATH="$env_dir/lib/site${PYTHONPATH:+:$PYTHONPATH}"
export RERUN_ANALYTICS=false

if ! dpkg -s mesa-vulkan-drivers >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "== software Vulkan: apt-get install mesa-vulkan-drivers"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -qq mesa-vulkan-drivers >/dev/null 2>&1 \
      || { apt-get update -qq && apt-get install -y -qq mesa-vulkan-drivers >/dev/null; }
  elif command -v dpkg >/dev/null; then
    echo "note: the viewer's screenshot test needs a Vulkan driver: sudo apt-get install mesa-vulkan-drivers" >&2
  fi
fi

rerun_line=$(rerun --version)
echo "== viewer: ${rerun_line%%$'\n'*}"
echo "== cargo test --release $*"
exec cargo test --release "$@"
