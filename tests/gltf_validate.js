// Validate glTF/GLB files with the Khronos glTF validator (npm "gltf-validator").
// Usage: node tests/gltf_validate.js MODULE_DIR FILE...  -> one JSON line per file:
// {"file", "errors", "warnings", "messages": [first error/warning texts]}.
const fs = require("fs");
const path = require("path");
const validator = require(path.resolve(process.argv[2], "gltf-validator"));
(async () => {
  for (const file of process.argv.slice(3)) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
      uri: path.basename(file),
      maxIssues: 50,
    });
    const msgs = report.issues.messages
      .filter((m) => m.severity <= 1)
      .slice(0, 10)
      .map((m) => `${m.code} ${m.pointer || ""}: ${m.message}`);
    console.log(JSON.stringify({ file, errors: report.issues.numErrors,
      warnings: report.issues.numWarnings, messages: msgs }));
  }
})().catch((e) => { console.error(String(e)); process.exit(2); });
