// Validates glTF files with the Khronos glTF validator (npm `gltf-validator`) and prints, as
// JSON, per file: the numbers of errors, warnings, infos and hints, and every error and warning.
// Usage: node validate_gltf.cjs NODE_MODULES_DIR FILE.glb...
const fs = require("fs");
const path = require("path");
const validator = require(path.join(process.argv[2], "gltf-validator"));

(async () => {
  const out = {};
  for (const file of process.argv.slice(3)) {
    const bytes = new Uint8Array(fs.readFileSync(file));
    const report = await validator.validateBytes(bytes, { maxIssues: 100 });
    const issues = report.issues;
    out[file] = {
      errors: issues.numErrors,
      warnings: issues.numWarnings,
      infos: issues.numInfos,
      hints: issues.numHints,
      messages: issues.messages
        .filter((m) => m.severity <= 1)
        .map((m) => `${m.code} ${m.pointer || ""}: ${m.message}`),
      info: report.info,
    };
  }
  console.log(JSON.stringify(out));
})().catch((e) => {
  console.error(e);
  process.exit(1);
});
