#!/usr/bin/env bash
# Installs every Debian package that the build, the tests (clang: the sanitizer stages of
# scripts/test.sh), the fuzz targets (clang + libclang-rt-14-dev: libFuzzer), the benchmarks, the
# Python package, the figures and the studio (cpp-httplib; its browser tests: Debian's chromium
# driven by playwright-core from npm, installed from the committed package-lock.json with
# `npm ci`, never a browser download) need. Idempotent and non-interactive; run as root (or with
# sudo available).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libnlopt-cxx-dev libnlopt-dev nlohmann-json3-dev libcli11-dev zlib1g-dev
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  pybind11-dev python3-dev python3-numpy python3-matplotlib python3-pytest
  python3-setuptools python3-wheel python3-venv  # pip install . (pyproject.toml, setup.py)
  clang libclang-rt-14-dev
  libcpp-httplib-dev chromium  # tpgmm studio and its browser tests (tests/browser)
  libarmadillo-dev  # bench/bench_vs_armadillo: the EM against Armadillo's gmm_full (issue 13)
)
# Node.js and npm for the browser tests: the machine's own when it has them (nodesource), else
# Debian's.
if ! command -v npm > /dev/null; then packages+=(nodejs npm); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages already installed"
else
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  echo "setup: packages done"
fi

# playwright-core, exactly as package-lock.json records it (no browser download: the tests launch
# /usr/bin/chromium). Skipped when the installed version is already the lockfile's.
cd "$(dirname "$0")/.."
if [ -f package-lock.json ]; then
  if node -e "const l = require('./package-lock.json').packages['node_modules/playwright-core'];
              const i = require('./node_modules/playwright-core/package.json');
              process.exit(l && l.version === i.version ? 0 : 1)" 2> /dev/null; then
    echo "setup: node_modules has the lockfile's playwright-core"
  else
    echo "setup: npm ci (playwright-core for the browser tests)"
    PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error
  fi
fi
