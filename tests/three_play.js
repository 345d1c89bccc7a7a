// three_play.js GLB FPS NODE... - three.js (Debian libjs-three r111) loads a GLB
// with its GLTFLoader, plays the animation with an AnimationMixer, and prints
// one JSON object: the clip's duration, its bones, and every 10th frame the
// world positions (mm) of the named nodes.  tests/test_gltf.sh runs it.
const fs = require('fs');
global.THREE = require('/usr/share/javascript/three/build/three.js');
// the UMD file wants ./three when it sees CommonJS: run it as a browser script would
require('vm').runInThisContext(fs.readFileSync('/usr/share/javascript/three/examples/js/loaders/GLTFLoader.js', 'utf8'));
const buf = fs.readFileSync(process.argv[2]);
const ab = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);
new THREE.GLTFLoader().parse(ab, '', (gltf) => {
  const scene = gltf.scene;
  const mixer = new THREE.AnimationMixer(scene);
  mixer.clipAction(gltf.animations[0]).play();
  const fps = Number(process.argv[3]);
  const names = process.argv.slice(4);
  const out = {frames: [], clip: gltf.animations[0].duration, bones: 0};
  scene.traverse((o) => { if (o.isBone) out.bones++; });
  for (let t = 0; t < 1e6; t += 10) {
    if (t / fps > gltf.animations[0].duration + 1e-9) break;
    mixer.setTime(t / fps);
    scene.updateMatrixWorld(true);
    const row = [t];
    for (const n of names) {
      const o = scene.getObjectByName(n);
      const p = new THREE.Vector3();
      o.getWorldPosition(p);
      row.push([p.x * 1000, p.y * 1000, p.z * 1000]);
    }
    out.frames.push(row);
  }
  console.log(JSON.stringify(out));
}, (e) => { console.error('parse error', e); process.exit(1); });
