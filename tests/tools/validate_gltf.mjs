// Runs the Khronos glTF-Validator (npm gltf-validator) on glTF/GLB files.
// usage: node validate_gltf.mjs NODE_MODULES_DIR FILE...
// Prints one line per file, "FILE: errors N warnings N" followed by its
// error messages, and exits 1 if any file has an error.
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [modules, ...files] = process.argv.slice(2);
const validator = (await import(pathToFileURL(path.join(modules, 'gltf-validator', 'index.js')).href)).default;
let failed = false;
for (const file of files) {
  const dir = path.dirname(file);
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: path.basename(file),
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.join(dir, decodeURIComponent(uri)), (err, data) => (err ? reject(err.toString()) : resolve(new Uint8Array(data))));
      }),
  });
  const { numErrors, numWarnings, messages } = report.issues;
  console.log(`${file}: errors ${numErrors} warnings ${numWarnings}`);
  for (const m of messages) {
    if (m.severity === 0) console.log(`  ${m.code} ${m.pointer || ''}: ${m.message}`);
  }
  if (numErrors > 0) failed = true;
}
process.exit(failed ? 1 : 0);
