// make test-interop: elastori's FOLD output read by the FOLD project's own library (npm "fold",
// E. Demaine et al.): its faces -> edges conversion (which must give back our edges
// and our boundary), and its ORIPA exporter must all accept every file.
//   node tests/interop/check_fold.mjs FILE.fold ...
import fs from 'node:fs';
import { createRequire } from 'node:module';
const FOLD = createRequire(import.meta.url)('fold');

let passed = 0, failed = 0;
function check(file, what, ok, detail = '') {
  if (ok) passed++; else failed++;
  if (!ok) console.log(`FAIL ${file}: ${what}${detail ? ': ' + detail : ''}`);
}

for (const file of process.argv.slice(2)) {
  const text = fs.readFileSync(file, 'utf8');
  let fold;
  try { fold = JSON.parse(text); } catch (e) { check(file, 'it is JSON', false, String(e)); continue; }
  check(file, 'it is JSON', typeof fold === 'object');
  check(file, 'file_spec 1.2', fold.file_spec === 1.2, String(fold.file_spec));
  check(file, 'file_creator', typeof fold.file_creator === 'string' && fold.file_creator.length > 0);
  check(file, 'frame_classes foldedForm', Array.isArray(fold.frame_classes) && fold.frame_classes.includes('foldedForm'));
  check(file, 'frame_attributes 3D', Array.isArray(fold.frame_attributes) && fold.frame_attributes.includes('3D'));
  const nv = fold.vertices_coords.length;
  check(file, 'vertices_coords are finite 3D points',
        fold.vertices_coords.every((p) => p.length === 3 && p.every(Number.isFinite)));
  check(file, 'edges_vertices in range', fold.edges_vertices.every(([a, b]) => a >= 0 && a < nv && b >= 0 && b < nv && a !== b));
  check(file, 'edges_assignment per edge, in the spec\'s letters',
        fold.edges_assignment.length === fold.edges_vertices.length && fold.edges_assignment.every((a) => 'BMVFUCJ'.includes(a)));
  check(file, 'edges_foldAngle per edge, finite',
        fold.edges_foldAngle.length === fold.edges_vertices.length && fold.edges_foldAngle.every(Number.isFinite));
  // the library rebuilds the edges from the faces: they must be ours, boundary included
  const mesh = { faces_vertices: fold.faces_vertices.map((f) => f.slice()) };
  FOLD.convert.faces_vertices_to_edges(mesh);
  const key = ([a, b]) => (a < b ? `${a},${b}` : `${b},${a}`);
  const ours = new Map(fold.edges_vertices.map((e, i) => [key(e), fold.edges_assignment[i]]));
  const theirs = new Map(mesh.edges_vertices.map((e, i) => [key(e), mesh.edges_assignment[i]]));
  check(file, 'faces give back exactly our edges', ours.size === theirs.size && [...theirs.keys()].every((k) => ours.has(k)),
        `${ours.size} ours, ${theirs.size} from the faces`);
  check(file, 'faces give back exactly our boundary', [...theirs].every(([k, a]) => (a === 'B') === (ours.get(k) === 'B')));
  // consistent orientation: every interior edge is walked once in each direction
  const directed = new Set();
  let twice = 0;
  for (const f of fold.faces_vertices)
    for (let i = 0; i < f.length; i++) {
      const d = `${f[i]}>${f[(i + 1) % f.length]}`;
      if (directed.has(d)) twice++;
      directed.add(d);
    }
  check(file, 'faces consistently oriented', twice === 0, `${twice} edges walked twice the same way`);
  // and the library's own exporter (ORIPA) takes it
  let opx = '';
  try { opx = FOLD.convert.convertTo(fold, '.opx'); } catch (e) { opx = ''; check(file, 'exports to ORIPA', false, String(e)); }
  if (opx) check(file, 'exports to ORIPA', opx.includes('oripa') && opx.length > 100);
  console.log(`ok   ${file}: ${nv} vertices, ${fold.edges_vertices.length} edges, ${fold.faces_vertices.length} faces`);
}
console.log(`${passed} passed, ${failed} failed, 0 skipped`);
process.exit(failed ? 1 : 0);
