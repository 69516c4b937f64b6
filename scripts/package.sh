#!/usr/bin/env bash
# Builds the npm package `strata-terrain` from the web build (dist/) and packs it:
# target/npm/strata-terrain-VERSION.tgz, its version the web crate's. The tests install that
# tarball, as an embedder would, never this folder.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH="$HOME/.cargo/bin:$PATH"
trunk build
version=$(awk -F'"' '/^version = /{print $2; exit}' web/Cargo.toml)
: "${version:?web/Cargo.toml names no version}"
out=target/npm
pkg=$out/strata-terrain
rm -rf "$pkg" && mkdir -p "$pkg"
cp dist/strata.js dist/strata-web.js dist/strata-web_bg.wasm web/strata.d.ts web/package/README.md LICENSE "$pkg/"
sed "s/\"version\": \"0.0.0\"/\"version\": \"$version\"/" web/package/package.json >"$pkg/package.json"
grep -qF "\"version\": \"$version\"" "$pkg/package.json" || { echo "package: web/package/package.json has no version 0.0.0 to fill" >&2; exit 1; }
# Each file's SHA-384 in Subresource Integrity's form, for pinning the script from a CDN.
node --input-type=module - "$pkg" <<'JS'
import { createHash } from 'node:crypto';
import { readFileSync, writeFileSync } from 'node:fs';
const dir = process.argv[2];
const sri = (f) => `sha384-${createHash('sha384').update(readFileSync(`${dir}/${f}`)).digest('base64')}`;
const files = ['strata.js', 'strata-web.js', 'strata-web_bg.wasm'];
const hashes = Object.fromEntries(files.map((f) => [f, sri(f)]));
// The built strata.js checks the wasm against the hash Trunk's hook wrote into it.
if (!readFileSync(`${dir}/strata.js`, 'utf8').includes(`const WASM_INTEGRITY = '${hashes['strata-web_bg.wasm']}';`)) {
  console.error("package: dist/strata.js does not carry the wasm's SHA-384 (scripts/wasm-integrity.sh, Trunk's post-build hook)");
  process.exit(1);
}
writeFileSync(`${dir}/integrity.json`, `${JSON.stringify(hashes, null, 2)}\n`);
JS
rm -f "$out"/strata-terrain-*.tgz
(cd "$out" && npm pack "./strata-terrain" --pack-destination . --json >pack.json)
node -e "const [p] = require('./$out/pack.json'); console.log('package: $out/' + p.filename + ', ' + (p.size / 1e6).toFixed(2) + ' MB packed, ' + (p.unpackedSize / 1e6).toFixed(2) + ' MB unpacked, ' + p.entryCount + ' files')"
