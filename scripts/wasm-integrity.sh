#!/usr/bin/env bash
# Trunk's post-build hook (Trunk.toml): writes the SHA-384 of the wasm just built into the built
# strata.js, which checks the wasm it downloads against it. A page that pins strata.js with
# Subresource Integrity so pins the wasm as well.
set -euo pipefail
dir=${TRUNK_STAGING_DIR:?run by trunk build, which sets TRUNK_STAGING_DIR}
hex=$(sha384sum "$dir/strata-web_bg.wasm" | cut -d' ' -f1)
# Subresource Integrity's form: "sha384-" and the digest's bytes in base64.
sri="sha384-$(printf '%b' "$(sed 's/../\\x&/g' <<<"$hex")" | base64 -w0)"
sed -i "s|^const WASM_INTEGRITY = null;\$|const WASM_INTEGRITY = '$sri';|" "$dir/strata.js"
grep -qF "const WASM_INTEGRITY = '$sri';" "$dir/strata.js" || { echo "wasm-integrity: strata.js has no WASM_INTEGRITY line to fill" >&2; exit 1; }
