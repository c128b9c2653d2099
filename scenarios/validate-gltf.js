#!/usr/bin/env node
// The Khronos glTF validator (npm gltf-validator) on export-mesh's files:
//   node scenarios/validate-gltf.js FILE.glb...
//   node scenarios/validate-gltf.js --available   (0: it can run)
// Finds the module on NODE_PATH or in PARTERRA_GLTF_VALIDATOR (a folder with
// node_modules/gltf-validator, e.g. after `npm install gltf-validator` there).
// Prints each file's counts of errors, warnings, infos and hints; exits 1 when
// any file has an error, 2 when the validator cannot be loaded.
'use strict';
const fs = require('fs');
const path = require('path');

function load() {
  const where = process.env.PARTERRA_GLTF_VALIDATOR;
  try {
    return where ? require(path.join(where, 'node_modules', 'gltf-validator')) : require('gltf-validator');
  } catch (e) {
    console.error('validate-gltf: cannot load gltf-validator (' + e.message.split('\n')[0] +
                  '): npm install gltf-validator in a folder and set PARTERRA_GLTF_VALIDATOR to it');
    process.exit(2);
  }
}

async function main() {
  const validator = load();
  const files = process.argv.slice(2);
  if (files.length === 1 && files[0] === '--available') {
    process.exit(0); // loaded: the tests can run it
  }
  if (files.length === 0) {
    console.error('usage: validate-gltf.js FILE.glb...');
    process.exit(2);
  }
  let failed = false;
  for (const file of files) {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {uri: file});
    const i = report.issues;
    console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints` +
                ` (gltf-validator ${report.validatorVersion})`);
    for (const m of i.messages.filter((m) => m.severity === 0).slice(0, 10)) {
      console.log(`  ${m.code} at ${m.pointer || '-'}: ${m.message}`);
    }
    failed = failed || i.numErrors > 0;
  }
  process.exit(failed ? 1 : 0);
}

main().catch((e) => {
  console.error('validate-gltf: ' + e.message);
  process.exit(2);
});
