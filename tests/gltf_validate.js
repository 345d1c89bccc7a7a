// gltf_validate.js - the Khronos glTF-Validator (npm gltf-validator) on GLB
// files: one line per file, "FILE errors N warnings N infos N hints N", then
// every message.  NODE_PATH must reach the installed package.
const fs = require('fs');
const validator = require('gltf-validator');
(async () => {
  for (const f of process.argv.slice(2)) {
    const r = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)));
    const i = r.issues;
    console.log(`${f} errors ${i.numErrors} warnings ${i.numWarnings} infos ${i.numInfos} hints ${i.numHints}`);
    for (const m of i.messages) console.log(`  ${m.severity} ${m.code} ${m.pointer || ''} ${m.message}`);
  }
})().catch((e) => { console.error(e); process.exit(1); });
