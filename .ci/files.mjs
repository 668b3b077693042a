// What the checks under .ci share: the files named on their command line, a glTF asset's JSON,
// binary chunk and image bytes, and how they end.

import { readFileSync, readdirSync, statSync } from 'node:fs';
import { join } from 'node:path';

// The command line's paths; without any, prints the usage and exits with status 2.
export function pathArgs() {
	const args = process.argv.slice(2);
	if (args.length === 0) {
		console.error('usage: node check.mjs PATH...');
		process.exit(2);
	}
	return args;
}

// The files of `paths`: each one a file, or a directory whose entries that `wanted(name)` are
// taken, in name order.
export function collect(paths, wanted) {
	const files = [];
	for (const p of paths) {
		if (statSync(p).isDirectory()) {
			for (const name of readdirSync(p).sort()) {
				if (wanted(name)) files.push(join(p, name));
			}
		} else {
			files.push(p);
		}
	}
	return files;
}

// Prints "N passed, M failed" and exits: 2 with `nothing` when no file was found, 1 on any
// failure, 0 otherwise.
export function finish(passed, failed, found, nothing) {
	console.log(`${passed} passed, ${failed} failed`);
	if (found === 0) {
		console.error(nothing);
		process.exit(2);
	}
	process.exit(failed === 0 ? 0 : 1);
}

// A .gltf (JSON) or .glb asset's JSON and binary chunk (null for .gltf).
export function parseAsset(bytes) {
	const magic = new TextDecoder().decode(bytes.subarray(0, 4));
	if (magic !== 'glTF') return { json: JSON.parse(new TextDecoder().decode(bytes)), bin: null };
	const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
	let at = 12;
	let json = null;
	let bin = null;
	while (at + 8 <= bytes.byteLength) {
		const len = view.getUint32(at, true);
		const type = view.getUint32(at + 4, true);
		const data = bytes.subarray(at + 8, at + 8 + len);
		if (type === 0x4e4f534a) json = JSON.parse(new TextDecoder().decode(data));
		if (type === 0x004e4942) bin = data;
		at += 8 + len;
	}
	return { json, bin };
}

// The bytes of `image` (an entry of the asset's images): a data URI, a file beside the asset
// (in `dir`), or a buffer view of the GLB binary chunk.
export function imageBytes(asset, dir, image) {
	if (image.uri !== undefined) {
		if (image.uri.startsWith('data:')) {
			return new Uint8Array(Buffer.from(image.uri.split(',')[1], 'base64'));
		}
		return new Uint8Array(readFileSync(join(dir, decodeURIComponent(image.uri))));
	}
	const v = asset.json.bufferViews[image.bufferView];
	if (v.buffer !== 0 || !asset.bin) throw new Error(`image in buffer ${v.buffer}, not the GLB chunk`);
	return asset.bin.slice(v.byteOffset ?? 0, (v.byteOffset ?? 0) + v.byteLength);
}
