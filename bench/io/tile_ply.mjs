// Tiles a binary little-endian splat PLY whose vertex properties are all floats (as `anamorph
// convert` writes one) into a grid of copies until it holds at least COUNT splats, each copy shifted
// along x and z by the capture's extent: a capture-like cloud of any size for the benchmarks.
//   node bench/io/tile_ply.mjs IN.ply OUT.ply COUNT
import fs from 'node:fs';

const [input, output, countArg] = process.argv.slice(2);
const want = Number(countArg);
const bytes = fs.readFileSync(input);
const end = bytes.indexOf('end_header\n');
const header = bytes.subarray(0, end).toString('latin1');
if (!header.includes('format binary_little_endian')) throw new Error(`${input}: not binary little-endian`);
const n = Number(/element vertex (\d+)/.exec(header)[1]);
const props = [...header.matchAll(/property (\w+) (\w+)/g)].map((m) => [m[1], m[2]]);
if (props.some(([t]) => t !== 'float')) throw new Error(`${input}: not all properties are floats`);
const names = props.map(([, name]) => name);
const stride = 4 * props.length;
const body = new Float32Array(bytes.buffer.slice(bytes.byteOffset + end + 11, bytes.byteOffset + end + 11 + n * stride));
const ix = names.indexOf('x'), iz = names.indexOf('z'), w = props.length;
let lo = Infinity, hi = -Infinity;
for (let i = 0; i < n; ++i) { lo = Math.min(lo, body[i * w + ix]); hi = Math.max(hi, body[i * w + ix]); }
const step = 1.1 * (hi - lo);
const copies = Math.ceil(want / n), side = Math.ceil(Math.sqrt(copies));
const out = new Float32Array(copies * n * w);
for (let c = 0; c < copies; ++c) {
  out.set(body, c * n * w);
  for (let i = 0; i < n; ++i) {
    out[(c * n + i) * w + ix] += step * (c % side);
    out[(c * n + i) * w + iz] += step * Math.floor(c / side);
  }
}
const head = header.replace(/element vertex \d+/, `element vertex ${copies * n}`) + 'end_header\n';
fs.writeFileSync(output, Buffer.concat([Buffer.from(head, 'latin1'), Buffer.from(out.buffer)]));
console.log(`${output}: ${copies * n} splats (${copies} copies of ${n})`);
