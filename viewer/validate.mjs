// Checks glTF files with the Khronos glTF-Validator and fails on any issue it reports.
//
// Usage: node viewer/validate.mjs FILE.glb|FILE.gltf ...
// Prints the validator's counts per file and every message; exits 1 if any file has an
// error, warning, info or hint.
import { readFile } from "node:fs/promises";
import validator from "gltf-validator";

let failed = false;
for (const file of process.argv.slice(2)) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    maxIssues: 100,
    externalResourceFunction: (uri) =>
      Promise.reject(new Error(`external resource ${uri} not expected`)),
  });
  const i = report.issues;
  console.log(
    `${file}: validator ${report.validatorVersion}: ${i.numErrors} errors, ` +
      `${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`
  );
  for (const m of i.messages) {
    console.log(`  [${m.severity}] ${m.code} ${m.pointer ?? ""}: ${m.message}`);
  }
  if (i.numErrors + i.numWarnings + i.numInfos + i.numHints > 0) failed = true;
}
process.exit(failed ? 1 : 0);
