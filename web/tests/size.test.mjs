// The release wasm stays small enough to download quickly: at most 2.5 MB gzipped.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { gzipSync } from 'node:zlib';

const dist = join(new URL('../..', import.meta.url).pathname, 'dist');

test('the release wasm is at most 2.5 MB gzipped', () => {
  const wasm = readFileSync(join(dist, 'strata-web_bg.wasm'));
  const gz = gzipSync(wasm, { level: 9 }).length;
  console.log(`strata-web_bg.wasm: ${(wasm.length / 1e6).toFixed(2)} MB, ${(gz / 1e6).toFixed(2)} MB gzipped`);
  assert.ok(gz <= 2.5e6, `${(gz / 1e6).toFixed(2)} MB gzipped`);
});
