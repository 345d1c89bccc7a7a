// three_tracks.js SKELETON.gltf QUAT.json NODE... - an avatar's own skeleton
// (a glTF with nodes only) loaded by three.js's GLTFLoader (Debian
// libjs-three r111), driven by shigusa's quat output the way an engine
// applies tracks by name: each frame, every joint the answer names gets its
// quaternion as the node's local rotation.  Prints one JSON object: every
// 10th frame the world positions (mm) of the named nodes, and how many of
// the answer's joints were found (by node name, or by a VRM file's humanoid
// map, as VRM engines find bones).  tests/test_avatar.sh runs it.
const fs = require('fs');
global.THREE = require('/usr/share/javascript/three/build/three.js');
require('vm').runInThisContext(fs.readFileSync('/usr/share/javascript/three/examples/js/loaders/GLTFLoader.js', 'utf8'));
const q = JSON.parse(fs.readFileSync(process.argv[3], 'utf8'));
new THREE.GLTFLoader().parse(fs.readFileSync(process.argv[2], 'utf8'), '', (gltf) => {
  const scene = gltf.scene;
  // GLTFLoader makes names unique and strips characters three.js reserves
  // ("mixamorig:..." keeps its colon): look them up as they are in the file
  const byName = {};
  gltf.parser.json.nodes.forEach((n, i) => { byName[n.name] = i; });
  // a VRM's bones by its humanoid map, as VRM engines find them (the
  // answer's joint names for the vrm and vrm0 rigs are VRM bone names)
  const ext = gltf.parser.json.extensions || {};
  const v1 = ext.VRMC_vrm && ext.VRMC_vrm.humanoid.humanBones;
  const v0 = ext.VRM && ext.VRM.humanoid.humanBones;
  if (v1) Object.entries(v1).forEach(([b, h]) => { byName[b] = h.node; });
  if (v0) v0.forEach((h) => { byName[h.bone] = h.node; });
  const nodes = {};
  const get = (name) => {
    if (!(name in nodes)) {
      nodes[name] = null;
      if (name in byName) gltf.parser.getDependency('node', byName[name]).then((o) => { nodes[name] = o; });
    }
    return nodes[name];
  };
  const names = process.argv.slice(4);
  q.joints.forEach(get);
  names.forEach(get);
  setImmediate(() => {
    const out = {frames: [], found: q.joints.filter((n) => nodes[n]).length};
    for (let t = 0; t < q.frames; t += 10) {
      q.joints.forEach((name, j) => {
        if (nodes[name]) nodes[name].quaternion.fromArray(q.quaternions[t], 4 * j);
      });
      scene.updateMatrixWorld(true);
      const row = [t];
      for (const n of names) {
        const p = new THREE.Vector3();
        nodes[n].getWorldPosition(p);
        row.push([p.x * 1000, p.y * 1000, p.z * 1000]);
      }
      out.frames.push(row);
    }
    console.log(JSON.stringify(out));
  });
}, (e) => { console.error('parse error', e); process.exit(1); });
