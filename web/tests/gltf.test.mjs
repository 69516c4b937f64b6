// `strata export` writes glTF 2.0 binaries that the Khronos glTF validator accepts.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { mkdirSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import validator from 'gltf-validator';

const root = new URL('../..', import.meta.url).pathname;
const strata = join(root, 'target', 'release', 'strata');
const out = join(root, 'target', 'browser');

for (const [name, args] of [
  ['terrain', ['--seed', '7', '--centre', '0,0,0', '--radius', '1']],
  ['sphere', ['--density', 'sphere:radius=20', '--chunks', '-1,-1,-1:0,0,0']],
]) {
  test(`the exported ${name} passes the Khronos glTF validator`, { timeout: 120_000 }, async () => {
    mkdirSync(out, { recursive: true });
    const file = join(out, `${name}.glb`);
    execFileSync(strata, ['export', ...args, '--out', file], { stdio: ['ignore', 'ignore', 'inherit'] });
    const report = await validator.validateBytes(new Uint8Array(readFileSync(file)));
    const problems = report.issues.messages.filter((m) => m.severity <= 1).map((m) => `${m.code} ${m.pointer ?? ''}: ${m.message}`);
    assert.deepEqual(problems, [], 'no errors or warnings');
    assert.equal(report.issues.numErrors, 0);
    assert.ok(report.info.totalTriangleCount > 1000, `${report.info.totalTriangleCount} triangles`);
  });
}
