// Loads the glTF assets `pamip gltf` writes in three.js, in headless Chromium (WebGL on
// SwiftShader), and checks that every texture it made from a KHR_texture_basisu image has every
// level of the KTX2 file, and that every KHR_texture_transform reached three.js's texture.
//
// Usage: node check.mjs PATH...   (each PATH a .gltf/.glb file or a directory searched for them;
//                                  assets without a KHR_texture_basisu texture are skipped)
//
// Everything is served from 127.0.0.1 by this script (three.js and its Basis transcoder from
// node_modules/three, installed from the npm registry by .ci/run): nothing else is fetched.
// Per asset: GLTFLoader + KTX2Loader load it and it is rendered once; then, for every texture
// of every material, three.js's texture must be a CompressedTexture with every level of a full
// chain, level 0 the KTX2 file's size (read from its header here) down to 1 x 1, every KHR_texture_basisu texture the materials
// use must have been seen, a transformed texture info's scale and rotation must be the
// texture's repeat and rotation, and WebGL must report no error, the console none.
//
// Prints one line per asset and "N passed, M failed"; exits 1 on any failure, 2 when no asset
// with a KHR_texture_basisu texture was found or Chromium cannot be run.

import { createServer } from 'node:http';
import { readFileSync, statSync, existsSync } from 'node:fs';
import { basename, dirname, extname, join, normalize, resolve, sep } from 'node:path';
import { fileURLToPath } from 'node:url';
import { launch } from '../../tests/chromium/cdp.mjs';
import { collect, imageBytes, parseAsset, pathArgs } from '../files.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const three = join(here, 'node_modules', 'three');
if (!existsSync(join(three, 'build', 'three.module.js'))) {
	console.error(`three check: ${three} is missing; run npm ci in ${here}`);
	process.exit(2);
}

// The level sizes of a full chain for a KTX2 file's level 0 (its header's pixelWidth and
// pixelHeight), down to 1 x 1, and the level count the header says.
function ktx2Levels(bytes) {
	const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
	const w = v.getUint32(20, true);
	const h = v.getUint32(24, true);
	const full = Math.floor(Math.log2(Math.max(w, h))) + 1;
	const sizes = Array.from({ length: full }, (_, l) => [Math.max(1, w >> l), Math.max(1, h >> l)]);
	return { sizes, count: v.getUint32(40, true) };
}

// Every texture info of every material: [texture index, its KHR_texture_transform or null].
function textureInfos(json) {
	const out = [];
	const visit = (v) => {
		if (!v || typeof v !== 'object') return;
		if (typeof v.index === 'number') out.push([v.index, v.extensions?.KHR_texture_transform ?? null]);
		for (const [k, x] of Object.entries(v)) if (k !== 'extensions' || typeof v.index !== 'number') visit(x);
	};
	for (const m of json.materials ?? []) visit(m);
	return out;
}

const assets = [];
for (const file of collect(pathArgs(), (name) => /\.(gltf|glb)$/i.test(name))) {
	const asset = parseAsset(new Uint8Array(readFileSync(file)));
	const levels = new Map();
	(asset.json.textures ?? []).forEach((t, i) => {
		const src = t.extensions?.KHR_texture_basisu?.source;
		if (src !== undefined) levels.set(i, ktx2Levels(imageBytes(asset, dirname(file), asset.json.images[src])));
	});
	if (levels.size > 0) assets.push({ file, json: asset.json, levels });
}
if (assets.length === 0) {
	console.error('three check: no asset with a KHR_texture_basisu texture');
	process.exit(2);
}

const types = { '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm', '.html': 'text/html', '.json': 'application/json' };
// Serves /three/... from the three package, /asset/<k>/... from asset k's directory, /page.html.
const server = createServer((req, res) => {
	const path = decodeURIComponent(new URL(req.url, 'http://x').pathname);
	let file = null;
	const inside = (root, rel) => {
		const f = normalize(join(root, rel));
		return f === root || f.startsWith(root + sep) ? f : null;
	};
	if (path === '/page.html') file = join(here, 'page.html');
	else if (path.startsWith('/three/')) file = inside(three, path.slice('/three/'.length));
	else {
		const m = /^\/asset\/(\d+)\/(.*)$/.exec(path);
		if (m && assets[+m[1]]) file = inside(resolve(dirname(assets[+m[1]].file)), m[2]);
	}
	if (!file || !existsSync(file) || !statSync(file).isFile()) {
		res.writeHead(404).end();
		return;
	}
	res.writeHead(200, { 'Content-Type': types[extname(file)] ?? 'application/octet-stream' });
	res.end(readFileSync(file));
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const base = `http://127.0.0.1:${server.address().port}`;

const b = launch({
	label: 'three check',
	timeoutMs: 120000,
	args: ['--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
});
let passed = 0;
let failed = 0;
const lines = [];
try {
	const session = await b.open(`${base}/page.html`);
	for (let tries = 0; !(await b.evaluate(session, 'window.ready === true')); tries++) {
		if (tries > 200) throw new Error('the page did not become ready');
		await new Promise((r) => setTimeout(r, 50));
	}
	for (const [k, a] of assets.entries()) {
		const problems = [];
		const before = b.problems.length;
		let r;
		let detail = null;
		try {
			const url = `${base}/asset/${k}/${encodeURIComponent(basename(a.file))}`;
			r = JSON.parse(await b.evaluate(session, `window.check(${JSON.stringify(url)})`, { awaitPromise: true }));
		} catch (e) {
			problems.push(`load failed: ${e.message}`);
		}
		if (r) {
			if (r.glError !== 0) problems.push(`WebGL error ${r.glError}`);
			const seen = new Set();
			for (const t of r.textures) {
				const want = a.levels.get(t.texture);
				if (!want) continue;
				seen.add(t.texture);
				const what = `texture ${t.texture} (${t.material}.${t.slot})`;
				if (!t.compressed) problems.push(`${what}: not a CompressedTexture (the KTX2 image was not used)`);
				if (JSON.stringify(t.sizes) !== JSON.stringify(want.sizes)) {
					problems.push(`${what}: three.js has levels ${JSON.stringify(t.sizes)}, a full chain is ${JSON.stringify(want.sizes)} (the KTX2 header says ${want.count} levels)`);
				}
			}
			for (const [index, transform] of textureInfos(a.json)) {
				if (a.levels.has(index) && !seen.has(index)) problems.push(`texture ${index}: used by a material, not seen in three.js`);
				if (!transform) continue;
				const scale = transform.scale ?? [1, 1];
				const rotation = transform.rotation ?? 0;
				const match = r.textures.some((t) => t.texture === index && Math.abs(t.repeat[0] - scale[0]) < 1e-6
					&& Math.abs(t.repeat[1] - scale[1]) < 1e-6 && Math.abs(t.rotation - rotation) < 1e-6);
				if (!match) problems.push(`texture ${index}: no three.js texture has its KHR_texture_transform (scale ${scale}, rotation ${rotation})`);
			}
			const counts = [...a.levels.values()].map((l) => l.count);
			detail = `     ${r.textures.length} material textures, ${a.levels.size} KTX2 images (${counts.join(', ')} levels), ${r.renderer}`;
		}
		problems.push(...b.problems.slice(before));
		if (problems.length === 0) passed++;
		else failed++;
		lines.push(`${problems.length === 0 ? 'ok  ' : 'FAIL'} ${basename(a.file)}`, ...problems.map((p) => `     ${p}`));
		if (detail) lines.push(detail);
	}
	await b.close();
} catch (e) {
	server.close();
	b.finish(2, [...lines, `three check: ${e.message}`, b.stderr().slice(-2000)]);
}
server.close();
lines.push(`${passed} passed, ${failed} failed`);
b.finish(failed === 0 ? 0 : 1, lines);
