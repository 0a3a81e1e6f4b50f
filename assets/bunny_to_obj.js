// Converts the Stanford bunny of the npm package `bunny` (1.0.1, public domain; from the
// Stanford 3D Scanning Repository) into assets/bunny.obj, scaled to metres.
//
//   npm pack bunny && tar xzf bunny-1.0.1.tgz
//   node assets/bunny_to_obj.js package/index.js > assets/bunny.obj
//
// The package's bunny is y-up, 9.65 units tall; it is scaled by 0.04 (0.39 m tall) and the
// faces are kept counter-clockwise seen from outside (the signed volume is checked).
const bunny = require(require("path").resolve(process.argv[2]));
const scale = 0.04;
const p = bunny.positions.map((v) => v.map((c) => c * scale));
let volume = 0;
for (const [a, b, c] of bunny.cells) {
  const [u, v, w] = [p[a], p[b], p[c]];
  volume +=
    (u[0] * (v[1] * w[2] - v[2] * w[1]) -
      u[1] * (v[0] * w[2] - v[2] * w[0]) +
      u[2] * (v[0] * w[1] - v[1] * w[0])) / 6;
}
const flip = volume < 0;
const out = [
  "# The Stanford bunny (Stanford 3D Scanning Repository, via the npm package `bunny` 1.0.1),",
  `# scaled by ${scale} to metres, y up: ${p.length} vertices, ${bunny.cells.length} triangles.`,
  "# Made by assets/bunny_to_obj.js.",
  "o bunny",
];
// Shortest round-trip decimals, rounded to 0.1 µm.
const fmt = (c) => String(Math.round(c * 1e7) / 1e7);
for (const v of p) out.push(`v ${v.map(fmt).join(" ")}`);
for (const [a, b, c] of bunny.cells) {
  out.push(flip ? `f ${a + 1} ${c + 1} ${b + 1}` : `f ${a + 1} ${b + 1} ${c + 1}`);
}
process.stdout.write(out.join("\n") + "\n");
process.stderr.write(`volume ${Math.abs(volume)} m^3, flipped ${flip}\n`);
