#!/usr/bin/env bash
# Installs the Debian packages Droplet Rig needs, idempotently: only the missing ones.
# Runs apt-get as root, through sudo otherwise; says what to install by hand on other systems.
set -euo pipefail

PACKAGES=(
    # build the firmware, flash a real board
    gcc-avr avr-libc binutils-avr avrdude
    # the emulated board (libsimavr 1.6) and the host build of the C core
    libsimavr-dev pkg-config gcc make
    # headless OpenGL (Mesa llvmpipe through EGL) and a virtual display for window tests
    libegl1 libgl1 xvfb xauth libxrender1 libglfw3
    # Python virtual environment
    python3 python3-venv python3-dev
)

if ! command -v dpkg-query >/dev/null 2>&1 || ! command -v apt-get >/dev/null 2>&1; then
    echo "install-system-packages: this is not a Debian-like system (no apt-get)." >&2
    echo "Install the equivalents of: ${PACKAGES[*]}" >&2
    exit 1
fi

missing=()
for pkg in "${PACKAGES[@]}"; do
    status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
    [[ "$status" == "install ok installed" ]] || missing+=("$pkg")
done
# python3-venv is only needed when the interpreter in use lacks a working venv/ensurepip.
if python3 -c 'import ensurepip, venv' >/dev/null 2>&1; then
    filtered=()
    for pkg in "${missing[@]}"; do
        case "$pkg" in python3|python3-venv|python3-dev) ;; *) filtered+=("$pkg") ;; esac
    done
    missing=("${filtered[@]}")
fi
[[ ${#missing[@]} -eq 0 ]] && exit 0

if [[ $(id -u) -eq 0 ]]; then
    SUDO=()
elif command -v sudo >/dev/null 2>&1; then
    SUDO=(sudo)
else
    echo "install-system-packages: need root or sudo to install: ${missing[*]}" >&2
    exit 1
fi
echo "install-system-packages: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${SUDO[@]}" apt-get update -qq
"${SUDO[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
