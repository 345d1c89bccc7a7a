/* viewer.js - the shigusa viewer: asks the daemon for a label sequence as
 * glTF (POST /v1/synthesize, format glb), plays the skinned hand with
 * three.js (Debian's libjs-three, served by the daemon under /static/),
 * and shows the label timeline from the file's animation extras.
 *
 * For tests and scripts the page keeps its state in window.shigusa
 * (status: starting|loading|playing|paused|error, frame, frames, fps,
 * label, model, error, body) and mirrors status in <body data-status>. */
'use strict';
(function () {
  const $ = (id) => document.getElementById(id);
  const ui = {
    form: $('request'), labels: $('labels'), leftRow: $('left-row'), leftLabels: $('left-labels'),
    speed: $('speed'), variation: $('variation'), gv: $('gv'), hand: $('hand'),
    error: $('error'), stage: $('stage'), view: $('view'), now: $('now'), play: $('play'),
    scrub: $('scrub'), counter: $('counter'), timeline: $('timeline'), model: $('model'),
    downloads: document.querySelectorAll('#downloads button'),
  };
  const PALETTE = ['#c8553d', '#2e86ab', '#3c9d5d', '#8e5ea2', '#d4a017', '#5b7065',
                   '#b5446e', '#3f5aa8', '#7a6c2f', '#2f8f8f'];

  const state = {
    status: 'starting', frame: 0, frames: 0, fps: 30, label: '', model: '', error: '',
    body: null,
  };
  window.shigusa = state;
  function setStatus(s) {
    state.status = s;
    document.body.dataset.status = s;
  }

  /* ---- the scene ---------------------------------------------------- */
  const renderer = new THREE.WebGLRenderer({ canvas: ui.view, antialias: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
  renderer.outputEncoding = THREE.sRGBEncoding;
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f1ec);
  const camera = new THREE.PerspectiveCamera(35, 1, 0.005, 20);
  camera.position.set(0.25, 0.2, 0.45);
  const controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.enableDamping = true;
  controls.target.set(0, 0.09, 0);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8d7c6a, 0.75));
  const keyLight = new THREE.DirectionalLight(0xffffff, 0.85);
  keyLight.position.set(0.6, 1.0, 1.2);
  scene.add(keyLight);
  const rimLight = new THREE.DirectionalLight(0xffffff, 0.35);
  rimLight.position.set(-1.0, 0.4, -0.8);
  scene.add(rimLight);
  const grid = new THREE.GridHelper(0.4, 16, 0xc4bcb0, 0xdcd6cc);
  scene.add(grid);

  function resize() {
    const w = Math.max(1, ui.stage.clientWidth), h = Math.max(1, ui.stage.clientHeight);
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  window.addEventListener('resize', resize);
  resize();

  /* ---- what is shown ------------------------------------------------- */
  let shown = null;     /* {root, mixer, action, frames, fps, hands, glb, body} */
  let generation = 0;   /* the latest request; older answers are dropped */

  function dispose(obj) {
    obj.traverse((o) => {
      if (o.geometry) o.geometry.dispose();
      if (o.material) [].concat(o.material).forEach((m) => m.dispose());
    });
  }

  /* Stop and remove the animation (on an error: nothing stale stays on). */
  function clearShown() {
    if (shown) {
      shown.mixer.stopAllAction();
      scene.remove(shown.root);
      dispose(shown.root);
    }
    shown = null;
    state.frames = 0;
    state.frame = 0;
    state.label = '';
    ui.timeline.textContent = '';
    ui.now.textContent = '';
    ui.counter.textContent = '–';
    ui.scrub.max = 0;
    ui.scrub.value = 0;
    ui.scrub.disabled = true;
    ui.play.disabled = true;
    ui.downloads.forEach((b) => { b.disabled = true; });
  }

  function showError(msg) {
    clearShown();
    state.error = msg;
    ui.error.textContent = msg;
    ui.error.hidden = false;
    setStatus('error');
  }

  function clearError() {
    state.error = '';
    ui.error.hidden = true;
    ui.error.textContent = '';
    [ui.speed, ui.variation, ui.labels, ui.leftLabels].forEach((i) => i.removeAttribute('aria-invalid'));
  }

  /* ---- the request ----------------------------------------------------- */
  class InputError extends Error {
    constructor(input, msg) { super(msg); this.input = input; }
  }

  function number(input, name, lo, hi) {
    const text = input.value.trim();
    const v = Number(text);
    if (text === '' || !Number.isFinite(v) || v < lo || v > hi)
      throw new InputError(input, `${name} must be a number from ${lo} to ${hi}` +
                                  (text === '' ? '' : ` (not "${text}")`));
    return v;
  }

  function requestBody() {
    const labels = ui.labels.value.trim().replace(/\s+/g, ' ');
    if (!labels)
      throw new InputError(ui.labels, 'type at least one label, e.g. g 1 c 3 4 p');
    const body = {
      labels,
      speed: number(ui.speed, 'speed', 0.1, 10),
      gv: ui.gv.checked,
      hand: ui.hand.value,
    };
    const variation = number(ui.variation, 'variation', 0, 2);
    if (variation > 0) {
      body.variation = variation;
      /* a seed of the page's choosing: the downloads repeat what is shown */
      body.seed = Math.floor(Math.random() * 2147483647);
    }
    if (body.hand === 'both')
      body.left_labels = ui.leftLabels.value.trim().replace(/\s+/g, ' ') || labels;
    return body;
  }

  /* POST it; on an error status the problem's detail becomes the message. */
  async function synthesize(body) {
    const r = await fetch('/v1/synthesize', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify(body),
    });
    if (!r.ok) {
      let msg = '';
      try {
        const p = await r.json();
        msg = p.detail || p.title || '';
      } catch (e) { /* not a problem document */ }
      throw new Error(msg || `the daemon answered ${r.status} ${r.statusText}`);
    }
    return r;
  }

  function parseGlb(buf) {
    return new Promise((resolve, reject) =>
      new THREE.GLTFLoader().parse(buf, '', resolve,
                                   (e) => reject(new Error('the GLB did not load: ' + (e.message || e)))));
  }

  async function generate() {
    const seq = ++generation;
    clearError();
    let body;
    try {
      body = requestBody();
    } catch (e) {
      if (e.input) e.input.setAttribute('aria-invalid', 'true');
      showError(e.message);
      return;
    }
    setStatus('loading');
    ui.counter.textContent = 'generating…';
    try {
      const r = await synthesize(Object.assign({ format: 'glb' }, body));
      const buf = await r.arrayBuffer();
      const gltf = await parseGlb(buf);
      if (seq !== generation) return;
      show(gltf, buf, body, r.headers.get('X-Model-Version') || '');
    } catch (e) {
      if (seq === generation) showError(e.message || String(e));
    }
  }

  /* ---- playing it ------------------------------------------------------ */
  function colour(label) {
    let h = 0;
    for (const ch of label) h = (h * 31 + ch.codePointAt(0)) >>> 0;
    return PALETTE[h % PALETTE.length];
  }

  function buildTimeline(hands, frames) {
    ui.timeline.textContent = '';
    for (const hand of hands) {
      const row = document.createElement('div');
      row.className = 'row';
      row.dataset.side = hand.side;
      const side = document.createElement('span');
      side.className = 'side';
      side.textContent = hand.side === 'left' ? 'left' : 'right';
      const track = document.createElement('div');
      track.className = 'track';
      hand.blocks = hand.segments.map((s) => {
        const b = document.createElement('div');
        b.className = 'seg';
        b.textContent = s.label;
        b.title = `${s.label}: frames ${s.first}–${s.last}`;
        b.style.width = (100 * (s.last - s.first + 1) / frames) + '%';
        b.style.background = colour(s.label);
        b.addEventListener('click', () => { pause(); seek(s.first); });
        track.appendChild(b);
        return b;
      });
      row.appendChild(side);
      row.appendChild(track);
      ui.timeline.appendChild(row);
    }
  }

  function show(gltf, buf, body, model) {
    clearShown();
    const json = gltf.parser.json;
    const extras = (json.animations && json.animations[0] && json.animations[0].extras) || {};
    const fps = extras.fps || 30;
    const hands = (extras.hands || []).map((h) => ({ side: h.side, frames: h.frames, segments: h.segments || [] }));
    const frames = Math.max(1, ...hands.map((h) => h.frames));
    const root = gltf.scene;
    scene.add(root);
    const mixer = new THREE.AnimationMixer(root);
    const action = mixer.clipAction(gltf.animations[0]);
    action.setLoop(THREE.LoopRepeat);
    action.play();
    shown = { root, mixer, action, frames, fps, hands, glb: buf, body };

    /* frame the hand(s): the camera looks at the bounding box's centre */
    root.updateMatrixWorld(true);
    const box = new THREE.Box3().setFromObject(root);
    const size = box.getSize(new THREE.Vector3()), centre = box.getCenter(new THREE.Vector3());
    const r = Math.max(size.x, size.y, size.z, 0.05);
    controls.target.copy(centre);
    camera.position.set(centre.x + 0.75 * r, centre.y + 0.45 * r, centre.z + 1.5 * r);
    grid.position.set(centre.x, box.min.y - 0.005, centre.z);
    controls.update();

    state.frames = frames;
    state.fps = fps;
    state.model = model;
    state.body = body;
    ui.model.textContent = 'model ' + (model || '?');
    ui.scrub.max = frames - 1;
    ui.scrub.disabled = false;
    ui.play.disabled = false;
    ui.downloads.forEach((b) => { b.disabled = false; });
    buildTimeline(hands, frames);
    play();
    update();
  }

  function play() {
    if (!shown) return;
    shown.action.paused = false;
    ui.play.textContent = 'Pause';
    setStatus('playing');
  }

  function pause() {
    if (!shown) return;
    shown.action.paused = true;
    ui.play.textContent = 'Play';
    setStatus('paused');
  }

  function seek(f) {
    if (!shown) return;
    f = Math.max(0, Math.min(shown.frames - 1, Math.round(f)));
    shown.action.time = f / shown.fps;
    shown.mixer.update(0);
    update();
  }

  /* the counters, the scrubber and the timeline follow the animation */
  function update() {
    if (!shown) return;
    const f = Math.max(0, Math.min(shown.frames - 1, Math.round(shown.action.time * shown.fps)));
    state.frame = f;
    const labels = [];
    for (const hand of shown.hands) {
      const k = hand.segments.findIndex((s) => f >= s.first && f <= s.last);
      hand.blocks.forEach((b, i) => b.classList.toggle('now', i === k));
      labels.push(k >= 0 ? hand.segments[k].label : '');
    }
    state.label = shown.hands.length > 1 ? labels.join(' | ') : labels[0] || '';
    ui.now.textContent = state.label;
    ui.scrub.value = f;
    const secs = (x) => (x / shown.fps).toFixed(2);
    ui.counter.textContent = `frame ${f} / ${shown.frames - 1} · ${secs(f)} s / ` +
                             `${secs(shown.frames - 1)} s · ${shown.fps} fps`;
  }

  const clock = new THREE.Clock();
  function tick() {
    requestAnimationFrame(tick);
    const dt = clock.getDelta();
    if (shown) {
      shown.mixer.update(dt);
      update();
    }
    controls.update();
    renderer.render(scene, camera);
  }

  /* ---- downloads: the same request (and seed) in the other formats ---- */
  function slug(s) {
    return s.replace(/[^A-Za-z0-9]+/g, '_').replace(/^_|_$/g, '').slice(0, 40) || 'labels';
  }

  function save(blob, name) {
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = name;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  }

  async function download(format) {
    if (!shown) return;
    const body = shown.body, base = 'shigusa-' + slug(body.labels);
    try {
      if (format === 'glb') {
        save(new Blob([shown.glb], { type: 'model/gltf-binary' }), base + '.glb');
        return;
      }
      /* BVH and CSV hold one hand: with both, one file each */
      const parts = body.hand === 'both'
        ? [['right', body.labels], ['left', body.left_labels]] : [[body.hand, body.labels]];
      for (const [hand, labels] of parts) {
        const one = Object.assign({}, body, { hand, labels, format });
        delete one.left_labels;
        const r = await synthesize(one);
        save(await r.blob(), base + (parts.length > 1 ? '-' + hand : '') + '.' + format);
      }
    } catch (e) {
      ui.error.textContent = 'download failed: ' + (e.message || e);
      ui.error.hidden = false;
    }
  }

  /* ---- controls ------------------------------------------------------- */
  ui.form.addEventListener('submit', (e) => { e.preventDefault(); generate(); });
  ui.hand.addEventListener('change', () => { ui.leftRow.hidden = ui.hand.value !== 'both'; });
  ui.play.addEventListener('click', () => (shown && shown.action.paused ? play() : pause()));
  ui.scrub.addEventListener('input', () => { pause(); seek(Number(ui.scrub.value)); });
  ui.downloads.forEach((b) => b.addEventListener('click', () => download(b.dataset.format)));
  document.addEventListener('keydown', (e) => {
    if (e.key === ' ' && !/^(INPUT|SELECT|BUTTON)$/.test(document.activeElement.tagName) && shown) {
      e.preventDefault();
      ui.play.click();
    }
  });

  ui.leftRow.hidden = ui.hand.value !== 'both';
  tick();
  generate();
})();
