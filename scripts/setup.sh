#!/usr/bin/env bash
# Installs what the web build (`setup.sh web`) or the whole test suite (`setup.sh test`) needs
# on a fresh Debian 12 machine. Idempotent: each step checks first and is skipped when its tool
# is already there, so a second run takes a second.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-test}

need_apt=()
command -v cc >/dev/null || need_apt+=(build-essential)
command -v pkg-config >/dev/null || need_apt+=(pkg-config)
if [ "$mode" = test ]; then
  [ -e /usr/share/vulkan/icd.d/lvp_icd.x86_64.json ] || need_apt+=(mesa-vulkan-drivers)
  [ -x /usr/bin/chromium ] || need_apt+=(chromium)
  command -v xvfb-run >/dev/null || need_apt+=(xvfb xauth)
  command -v npm >/dev/null || need_apt+=(npm)
  # The server's PostgreSQL tests run a throwaway cluster of their own (scripts/postgres.sh).
  compgen -G '/usr/lib/postgresql/*/bin/initdb' >/dev/null || need_apt+=(postgresql)
fi
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "setup: apt-get install ${need_apt[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
fi

export PATH="$HOME/.cargo/bin:$PATH"
if ! command -v rustup >/dev/null; then
  echo "setup: Strata needs Rust through rustup (https://rustup.rs); install it, then run this again." >&2
  exit 1
fi
rustup target list --installed | grep -q wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
cargo fmt --version >/dev/null 2>&1 || rustup component add rustfmt
if ! trunk --version 2>/dev/null | grep -q '0.21.14'; then
  echo "setup: cargo install trunk 0.21.14"
  cargo install trunk --version 0.21.14 --locked
fi

# wasm-bindgen-cli must match the wasm-bindgen crate in Cargo.lock exactly.
wb=$(awk '/^name = "wasm-bindgen"$/{getline; gsub(/[^0-9.]/,""); print; exit}' Cargo.lock)
if ! wasm-bindgen --version 2>/dev/null | grep -q "$wb"; then
  echo "setup: cargo install wasm-bindgen-cli $wb"
  # Not --locked: one of its locked dependencies is missing from the registry here.
  cargo install wasm-bindgen-cli --version "$wb"
fi

# The tests' packages (web/tests/package.json, exact versions), installed again when one is
# missing or another version (after a bump).
installed='for (const [p, v] of Object.entries(require("./package.json").devDependencies)) if (require(p + "/package.json").version !== v.replace(/^npm:.*@/, "")) process.exit(1)'
if [ "$mode" = test ] && ! (cd web/tests && node -e "$installed" 2>/dev/null); then
  echo "setup: npm ci (playwright-core, gltf-validator, vite, typescript)"
  (cd web/tests && npm ci --no-audit --no-fund --silent)
fi
