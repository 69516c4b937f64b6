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
# Each stage says how long the run has taken so far, so a slow stage shows in CI's log.
stage() { echo "== $1 (at $((SECONDS / 60)) min $((SECONDS % 60)) s)"; }

stage "formatting (cargo fmt --check)"
cargo fmt --check

stage "strata-core and strata-server depend on no GPU, UI or browser crate (cargo tree)"
# A server or converter links core alone: none of these may enter their trees. Core builds for
# the browser too, so it is checked on every target; the server runs natively only, so on the
# native ones (tokio-postgres's user-name crate reaches web-sys on wasm32 alone).
for check in "strata-core all" "strata-server x86_64-unknown-linux-gnu" "strata-server aarch64-unknown-linux-gnu"; do
  read -r crate target <<<"$check"
  if cargo tree --locked -p "$crate" -e normal,build --target "$target" --prefix none \
      | grep -E '^(wgpu|naga|eframe|egui|egui-wgpu|winit|web-sys|js-sys|wasm-bindgen|rexie|idb|pollster) '; then
    echo "$crate depends on the crates above ($target); it must build without a GPU" >&2
    exit 1
  fi
done

stage "a throwaway PostgreSQL for the server's tests (initdb and pg_ctl in a temporary folder)"
pg_dir=$(mktemp -d /tmp/strata-pg.XXXXXX)
trap 'scripts/postgres.sh stop "$pg_dir"' EXIT
STRATA_TEST_POSTGRES=$(scripts/postgres.sh start "$pg_dir")
export STRATA_TEST_POSTGRES

stage "native tests (cargo test --release: core, the server, the library, the command and the web crate)"
cargo test --release --locked --workspace

stage "the headless example (examples/headless.rs), and the library's documentation"
cargo run --release --locked --example headless -- target/example
test -s target/example/terrain.png && test -s target/example/crater.glb
RUSTDOCFLAGS="-D warnings" cargo doc --release --locked --no-deps -p strata-core -p strata-server -p strata

stage "web build and npm package (scripts/package.sh: trunk build, npm pack into target/npm/)"
scripts/package.sh

stage "browser, embed, package, size and export tests (node --test, Chromium under Xvfb)"
# --test-force-exit: a test that times out must not keep its file's browser, and so the run, alive.
# The bound is far above the ~15 minutes the browser tests take, and well inside CI's 90.
timeout --kill-after=30s 45m xvfb-run -a node --test --test-force-exit --test-reporter=spec web/tests/
stage "all tests passed"
