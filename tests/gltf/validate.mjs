// Validates glTF files with the Khronos glTF validator (pinned in
// package-lock.json); prints one JSON line per file: its name and the
// validator's counts and messages of severity error or warning.
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
const require = createRequire(import.meta.url);
const validator = require("gltf-validator");

for (const file of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(file)));
  const { numErrors, numWarnings, numInfos, messages } = report.issues;
  const bad = messages.filter((m) => m.severity <= 1).map((m) => `${m.code} ${m.pointer || ""}`);
  console.log(JSON.stringify({ file, numErrors, numWarnings, numInfos, bad,
    animations: report.info ? report.info.animationCount : null }));
}
