#!/usr/bin/env bash
# Installs the system packages the test suite needs: Debian's chromium (browser tests), the AVR
# toolchain, simavr and GoogleTest (firmware), avrdude (flashing, and its test on the simulated bootloader),
# node/npm (dashboard packages), python3-venv.
# As root on Debian it uses apt-get; elsewhere it says exactly what is missing and fails.
set -euo pipefail

packages=(chromium nginx-light openssl mosquitto nats-server gcc-avr avr-libc arduino-core-avr avrdude simavr libsimavr-dev libelf-dev libgtest-dev g++ make nodejs npm python3-venv)
# a command or file per package: present means nothing to install
declare -A probe=(
  [chromium]=/usr/lib/chromium/chromium [gcc-avr]=avr-gcc [avr-libc]=/usr/lib/avr/include/avr/io.h
  [arduino-core-avr]=/usr/share/arduino/hardware/arduino/avr/cores/arduino/Arduino.h
  [avrdude]=avrdude [simavr]=simavr [libsimavr-dev]=/usr/include/simavr/sim_avr.h [libelf-dev]=/usr/include/libelf.h
  [libgtest-dev]=/usr/include/gtest/gtest.h [g++]=g++ [make]=make [nodejs]=node [npm]=npm
  [python3-venv]=python3-venv [nginx-light]=/usr/sbin/nginx [openssl]=openssl
  [mosquitto]=/usr/sbin/mosquitto [nats-server]=/usr/sbin/nats-server
)

have() {
  local what=$1
  if [[ $what == python3-venv ]]; then python3 -c 'import venv, ensurepip' 2>/dev/null; return; fi
  if [[ $what == /* ]]; then [[ -e $what ]]; else command -v "$what" >/dev/null 2>&1; fi
}

# a browser of your own (e.g. Playwright's Chromium) stands in for Debian's
[[ -n ${IMUSCOPE_CHROMIUM:-} && -x ${IMUSCOPE_CHROMIUM:-} ]] && probe[chromium]=$IMUSCOPE_CHROMIUM

missing=()
for p in "${packages[@]}"; do have "${probe[$p]}" || missing+=("$p"); done
[[ ${#missing[@]} -eq 0 ]] && { echo "system packages: all present"; exit 0; }

if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
  echo "system packages: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${missing[@]}" >/dev/null
  echo "system packages: installed"
  exit 0
fi

echo "system packages missing: ${missing[*]}" >&2
echo "install them, e.g. on Debian/Ubuntu: sudo apt-get install ${missing[*]}" >&2
echo "(for the browser tests, a Playwright-installed Chromium also works: set IMUSCOPE_CHROMIUM to its binary)" >&2
exit 1
