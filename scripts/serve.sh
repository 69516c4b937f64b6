#!/usr/bin/env bash
# Builds the web app (release, WebGPU) and serves it on http://127.0.0.1:8080 (PORT overrides).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh web
export PATH="$HOME/.cargo/bin:$PATH"
port=${PORT:-8080}
echo "Strata: building the web app; it will be served at http://127.0.0.1:$port/"
echo "        (open it in Chrome or Edge 113+, or Chromium with --enable-unsafe-webgpu)"
exec trunk serve --port "$port"
