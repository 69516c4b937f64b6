#!/usr/bin/env bash
# Builds the web app (release, WebGPU) and the `strata` command, then runs `strata serve`: the
# page at http://127.0.0.1:8080/ (PORT overrides) and the shared worlds it keeps in
# worlds.sqlite (STRATA_DB overrides). Ctrl-C stops it; what it acknowledged is on disk.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh web
export PATH="$HOME/.cargo/bin:$PATH"
port=${PORT:-8080}
echo "Strata: building the web app and the server; the page will be at http://127.0.0.1:$port/"
echo "        (open it in Chrome or Edge 113+, or Chromium with --enable-unsafe-webgpu)"
trunk build
cargo build --release --locked -p strata-cli
exec target/release/strata serve --web dist --addr "127.0.0.1:$port" --db "${STRATA_DB:-worlds.sqlite}"
