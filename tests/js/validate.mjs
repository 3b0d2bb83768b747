// Runs the Khronos glTF-Validator on one .gltf or .glb (resources beside it) and prints
// its report as JSON: node tests/js/validate.mjs FILE
import { readFile } from 'node:fs/promises';
import { dirname, join } from 'node:path';
import { validateBytes } from 'gltf-validator';

const file = process.argv[2];
const report = await validateBytes(new Uint8Array(await readFile(file)), {
  uri: file,
  maxIssues: 0,
  externalResourceFunction: (uri) => readFile(join(dirname(file), decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
});
console.log(JSON.stringify(report));
