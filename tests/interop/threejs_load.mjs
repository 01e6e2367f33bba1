// Loads a BVH file with three.js's BVHLoader and dumps, per frame, the world positions of
// every bone (joints and End Sites) as JSON, evaluated the way a three.js app plays the
// clip: an AnimationMixer on the loader's root bone, then updateMatrixWorld.
//
//   NODE_PATH=<dir containing node_modules> node tests/interop/threejs_load.mjs IN.bvh OUT.json
//   NODE_PATH=... node tests/interop/threejs_load.mjs --batch LIST
// LIST: one "IN.bvh<TAB>OUT.json" per line, all loaded in this one process. In batch mode
// the positions go to the side file OUT.json.f64 (raw little-endian float64,
// [frames][bones][3]) and OUT.json names it ("positions_file") instead of holding them.
// (scripts/interop.sh installs the npm package `three` into a cache directory outside the
// repository and sets NODE_PATH; the import below resolves it from there.)
//
// Frame f is evaluated at the clip's own key time times[f] (Float32, = f * Frame Time), so
// the mixer returns the keys themselves, not an interpolation between two of them. The
// action is played once and clamped, so the last key is not wrapped back to frame 0.
// three.js keeps the file's axes and units (Y up), so positions need no mapping.
//
// Output: {"tool": "three", "version": REVISION, "frame_time": (last key time - first) /
//   (keys - 1) (the loader keeps no Frame Time field; key f is at f * Frame Time, stored in
//   single precision), "frames": key count,
//   "duration": clip.duration, "bones": [{"name", "parent" (index or -1), "end_site"}...] in
//   the loader's order (depth-first file order, End Sites where the file has them),
//   "positions": [[x, y, z, ...3 per bone], ...one list per frame]}
import { readFileSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { pathToFileURL } from 'node:url';
import path from 'node:path';

// ESM ignores NODE_PATH; resolve `three` through it explicitly (createRequire honours it).
const require = createRequire(path.join(process.cwd(), 'noop.js'));
function resolveFrom(spec) {
  for (const dir of (process.env.NODE_PATH || '').split(path.delimiter).filter(Boolean)) {
    try {
      return pathToFileURL(require.resolve(spec, { paths: [dir] })).href;
    } catch (e) { /* next */ }
  }
  return spec;
}
const THREE = await import(resolveFrom('three'));
const { BVHLoader } = await import(resolveFrom('three/examples/jsm/loaders/BVHLoader.js'));

function dump(inPath, outPath, binary) {
  const text = readFileSync(inPath, 'utf8');
  const errors = [];
  const origError = console.error;
  console.error = (...a) => { errors.push(a.join(' ')); origError(...a); };
  const result = new BVHLoader().parse(text);
  console.error = origError;
  if (errors.length) {
    console.error(`three: BVHLoader reported errors on ${inPath}; refusing to dump`);
    process.exit(1);
  }

  const { skeleton, clip } = result;
  const bones = skeleton.bones;
  const root = bones[0];
  const index = new Map(bones.map((b, i) => [b, i]));

  const keyTimes = clip.tracks.length ? clip.tracks[0].times : new Float32Array(0);
  for (const t of clip.tracks) {
    if (t.times.length !== keyTimes.length) {
      console.error(`three: ${inPath}: track ${t.name} has ${t.times.length} keys, expected ${keyTimes.length}`);
      process.exit(1);
    }
  }

  const mixer = new THREE.AnimationMixer(root);
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();

  // World positions: the translation of each bone's matrixWorld after the root's
  // updateMatrixWorld (what Object3D.getWorldPosition returns, without re-walking the
  // parents for every bone).
  const flat = new Float64Array(keyTimes.length * bones.length * 3);
  for (let f = 0; f < keyTimes.length; ++f) {
    mixer.setTime(keyTimes[f]);
    root.updateMatrixWorld(true);
    for (let i = 0; i < bones.length; ++i) {
      const e = bones[i].matrixWorld.elements;
      const o = (f * bones.length + i) * 3;
      flat[o] = e[12];
      flat[o + 1] = e[13];
      flat[o + 2] = e[14];
    }
  }

  const out = {
    tool: 'three',
    version: THREE.REVISION,
    frame_time: keyTimes.length > 1 ? (keyTimes[keyTimes.length - 1] - keyTimes[0]) / (keyTimes.length - 1) : null,
    frames: keyTimes.length,
    duration: clip.duration,
    bones: bones.map((b) => ({
      name: b.name,
      parent: b.parent && index.has(b.parent) ? index.get(b.parent) : -1,
      end_site: b.name === 'ENDSITE' && b.children.length === 0,
    })),
  };
  if (binary) {
    if (!new Uint8Array(new Uint16Array([1]).buffer)[0]) {
      console.error('three: big-endian host; the side file must be little-endian');
      process.exit(1);
    }
    writeFileSync(outPath + '.f64', new Uint8Array(flat.buffer));
    out.positions_file = outPath + '.f64';
    out.positions_layout = 'float64 positions[frames][bones][3]';
  } else {
    const stride = bones.length * 3;
    out.positions = Array.from({ length: keyTimes.length }, (_, f) => Array.from(flat.subarray(f * stride, (f + 1) * stride)));
  }
  writeFileSync(outPath, JSON.stringify(out));
}

const args = process.argv.slice(2);
if (args.length !== 2) {
  console.error('usage: node threejs_load.mjs IN.bvh OUT.json\n       node threejs_load.mjs --batch LIST');
  process.exit(2);
}
if (args[0] === '--batch') {
  const pairs = readFileSync(args[1], 'utf8').split('\n').filter((l) => l.trim()).map((l) => l.split('\t'));
  for (const p of pairs) {
    if (p.length !== 2) {
      console.error(`three: ${args[1]}: expected IN<TAB>OUT per line, got ${JSON.stringify(p)}`);
      process.exit(2);
    }
  }
  for (const [inPath, outPath] of pairs) dump(inPath, outPath, true);
} else {
  dump(args[0], args[1], false);
}
