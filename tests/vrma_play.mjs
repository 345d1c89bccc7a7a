// vrma_play.mjs VRMA|QUAT.json AVATAR.gltf FPS NODE... - three-vrm plays shigusa's VRM
// Animation on an avatar, as a three.js + VRM application does: three.js
// (npm, ES modules) loads the .vrma with GLTFLoader and
// @pixiv/three-vrm-animation's VRMAnimationLoaderPlugin; the avatar's
// skeleton (a glTF of nodes whose names are VRM humanoid bone names, every
// bone with its own rest rotation) becomes a @pixiv/three-vrm VRMHumanoid;
// createVRMAnimationClip retargets the animation onto its normalized bones,
// an AnimationMixer plays it, humanoid.update() copies it onto the raw
// bones.  Prints one JSON object: the VRMA's humanoid bones, the clip's
// duration and tracks, and every 10th frame the world positions (mm) of the
// named nodes of the avatar.  Given a quat answer (rig vrm) instead of a
// .vrma, each frame sets every joint's normalized bone as docs/avatar.md's
// recipe does (humanoid.getNormalizedBoneNode(name).quaternion), then
// humanoid.update().  tests/test_avatar.sh runs it with
// NODE_PATH set to the test tools' node_modules.
import fs from 'fs';
import path from 'path';
import { pathToFileURL } from 'url';

const mods = process.env.NODE_PATH.split(':')[0];
const imp = (p) => import(pathToFileURL(path.join(mods, p)).href);
const THREE = await imp('three/build/three.module.js');
const { GLTFLoader } = await imp('three/examples/jsm/loaders/GLTFLoader.js');
const vrmAnim = await imp('@pixiv/three-vrm-animation/lib/three-vrm-animation.module.js');
const vrmCore = await imp('@pixiv/three-vrm-core/lib/three-vrm-core.module.js');

const [vrmaPath, avatarPath, fpsArg, ...names] = process.argv.slice(2);
const fps = Number(fpsArg);
const toAB = (b) => b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength);

const quat = vrmaPath.endsWith('.json') ? JSON.parse(fs.readFileSync(vrmaPath, 'utf8')) : null;
let vrmaGltf = null;
let vrma = null;
if (!quat) {
  const loader = new GLTFLoader();
  loader.register((parser) => new vrmAnim.VRMAnimationLoaderPlugin(parser));
  vrmaGltf = await loader.parseAsync(toAB(fs.readFileSync(vrmaPath)), '');
  vrma = vrmaGltf.userData.vrmAnimations[0];
}

const avatar = await new GLTFLoader().parseAsync(fs.readFileSync(avatarPath, 'utf8'), '');
const scene = avatar.scene;
scene.updateMatrixWorld(true);
const json = avatar.parser.json;
const humanBones = {};
for (let i = 0; i < json.nodes.length; i++) {
  const n = json.nodes[i].name;
  if (/^(hips|(right|left)(Hand|Thumb|Index|Middle|Ring|Little)[A-Za-z]*)$/.test(n)) {
    humanBones[n] = { node: await avatar.parser.getDependency('node', i) };
  }
}
const humanoid = new vrmCore.VRMHumanoid(humanBones);
scene.add(humanoid.normalizedHumanBonesRoot);
const vrm = { humanoid, meta: { metaVersion: '1' }, expressionManager: null, lookAt: null, scene };
const byName = {};
for (let i = 0; i < json.nodes.length; i++) byName[json.nodes[i].name] = await avatar.parser.getDependency('node', i);
let clip = null;
let mixer = null;
const out = { frames: [] };
if (quat) {
  out.found = quat.joints.filter((n) => humanoid.getNormalizedBoneNode(n)).length;
} else {
  clip = vrmAnim.createVRMAnimationClip(vrma, vrm);
  mixer = new THREE.AnimationMixer(scene);
  mixer.clipAction(clip).play();
  out.humanBones = Object.keys(vrmaGltf.parser.json.extensions.VRMC_vrm_animation.humanoid.humanBones);
  out.rotationTracks = [...vrma.humanoidTracks.rotation.keys()];
  out.clip = clip.duration;
  out.tracks = clip.tracks.length;
}
const nframes = quat ? quat.frames : Math.floor(clip.duration * fps + 1e-6) + 1;
for (let t = 0; t < nframes; t += 10) {
  if (quat) {
    // docs/avatar.md's recipe: the quat answer (rig vrm) on the normalized bones
    quat.joints.forEach((name, j) => {
      const node = humanoid.getNormalizedBoneNode(name);
      if (node) node.quaternion.fromArray(quat.quaternions[t], 4 * j);
    });
  } else {
    mixer.setTime(t / fps);
  }
  humanoid.update();
  scene.updateMatrixWorld(true);
  const row = [t];
  for (const n of names) {
    const p = new THREE.Vector3();
    byName[n].getWorldPosition(p);
    row.push([p.x * 1000, p.y * 1000, p.z * 1000]);
  }
  out.frames.push(row);
}
console.log(JSON.stringify(out));
