#!/usr/bin/env bash
# The whole test suite, as CI runs it: native tests (GPU ones on lavapipe), then the web build
# and the browser and file-format tests in Debian's Chromium under Xvfb.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh test
export PATH="$HOME/.cargo/bin:$PATH"
# Mesa wants a private runtime directory; without one it prints a harmless warning per device.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d /tmp/strata-xdg.XXXXXX)}"
chmod 700 "$XDG_RUNTIME_DIR"

echo "== formatting (cargo fmt --check)"
cargo fmt --check

echo "== native tests (cargo test --release, the library, the command and the web crate)"
cargo test --release --locked --workspace

echo "== the headless example (examples/headless.rs), and the library's documentation"
cargo run --release --locked --example headless -- target/example
test -s target/example/terrain.png && test -s target/example/crater.glb
RUSTDOCFLAGS="-D warnings" cargo doc --release --locked --no-deps -p strata

echo "== web build (trunk build)"
trunk build

echo "== browser, embed, size and export tests (node --test, Chromium under Xvfb)"
xvfb-run -a node --test --test-reporter=spec web/tests/
