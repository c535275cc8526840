// Validates .glb/.gltf files with the Khronos glTF-Validator; prints a summary per file and
// exits non-zero when any file has errors.
//   cd tools/validators && npm install && node validate.mjs out/map.glb [--json report.json]
import { readFile, writeFile } from 'node:fs/promises';
import path from 'node:path';
import validator from 'gltf-validator';

const args = process.argv.slice(2);
const jsonAt = args.indexOf('--json');
const jsonOut = jsonAt >= 0 ? args.splice(jsonAt, 2)[1] : null;
if (args.length === 0) {
  console.error('usage: node validate.mjs FILE.glb [FILE2.glb ...] [--json report.json]');
  process.exit(2);
}

let failed = false;
const reports = [];
for (const file of args) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 1000,
    externalResourceFunction: (uri) =>
      readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
  });
  reports.push(report);
  const i = report.issues;
  const info = report.info || {};
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ` +
              `${i.numHints} hints; ${info.drawCallCount ?? '?'} draw calls, ` +
              `${info.totalTriangleCount ?? '?'} triangles, ${info.totalVertexCount ?? '?'} vertices`);
  // Show the distinct issue codes with a count and a first example.
  const byCode = new Map();
  for (const m of i.messages) {
    const e = byCode.get(m.code) || { n: 0, first: m };
    e.n += 1;
    byCode.set(m.code, e);
  }
  const sev = ['error', 'warning', 'info', 'hint'];
  for (const [code, e] of byCode)
    console.log(`  ${sev[e.first.severity]} ${code} x${e.n}: ${e.first.message} (${e.first.pointer ?? ''})`);
  if (i.numErrors > 0) failed = true;
}
if (jsonOut) await writeFile(jsonOut, JSON.stringify(reports.length === 1 ? reports[0] : reports, null, 2));
process.exit(failed ? 1 : 0);
