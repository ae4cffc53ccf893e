// Test-only oracle: parse a .vmd with the independent mmd-parser package and print a JSON summary.
// usage: node vmd_json.js FILE.vmd
'use strict';
const fs = require('fs');
const { Parser } = require('mmd-parser');

const buf = fs.readFileSync(process.argv[2]);
const ab = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);
const vmd = new Parser().parseVmd(ab, false);
const key = (m) => m && {
  name: m.boneName, frame: m.frameNum, position: Array.from(m.position),
  rotation: Array.from(m.rotation), interpolation: Array.from(m.interpolation) };
const morph = (m) => m && { name: m.morphName, frame: m.frameNum, weight: m.weight };
let frameSum = 0, posSum = 0, rotSum = 0;
for (const m of vmd.motions) {
  frameSum += m.frameNum;
  posSum += m.position[0] + m.position[1] + m.position[2];
  rotSum += m.rotation[0] + m.rotation[1] + m.rotation[2] + m.rotation[3];
}
const cam = (c) => c && {
  frame: c.frameNum, distance: c.distance, position: Array.from(c.position), rotation: Array.from(c.rotation),
  interpolation: Array.from(c.interpolation), fov: c.fov, perspective: c.perspective };
let camSum = 0;
for (const c of vmd.cameras || []) {
  camSum += c.frameNum + c.distance + c.fov + c.perspective;
  for (let i = 0; i < 3; i++) camSum += c.position[i] + c.rotation[i];
  for (const b of c.interpolation) camSum += b;
}
let morphFrameSum = 0, morphWeightSum = 0;
for (const m of vmd.morphs) {
  morphFrameSum += m.frameNum;
  morphWeightSum += m.weight;
}
const md = vmd.metadata;
process.stdout.write(JSON.stringify({
  magic: md.magic, name: md.name,
  motionCount: md.motionCount, morphCount: md.morphCount, cameraCount: md.cameraCount,
  firstMotion: key(vmd.motions[0]), lastMotion: key(vmd.motions[vmd.motions.length - 1]),
  firstMorph: morph(vmd.morphs[0]), lastMorph: morph(vmd.morphs[vmd.morphs.length - 1]),
  firstCamera: cam((vmd.cameras || [])[0]), lastCamera: cam((vmd.cameras || [])[(vmd.cameras || []).length - 1]),
  frameSum, posSum, rotSum, camSum, morphFrameSum, morphWeightSum,
}));
