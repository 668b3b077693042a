// Independent check of the glTF assets `pamip gltf` writes.
//
// Usage: node check.mjs PATH...   (each PATH a .gltf/.glb file or a directory searched for them)
//
// Per asset: the Khronos glTF Validator (npm gltf-validator) must report no error (its warnings
// and infos are printed: this validator does not know KHR_texture_basisu or MSFT_texture_dds,
// so it flags their images as unused and of unknown MIME type). Then every texture with
// KHR_texture_basisu must name a KTX2 image that ktx-parse reads with a full mip chain of
// UASTC levels (VK_FORMAT_UNDEFINED, colour model UASTC, 4x4 blocks, zstd supercompression),
// each level zstd-decoding (zstddec) to exactly its blocks, or of ETC1S levels (colour model
// ETC1S, BasisLZ global data whose image descriptors locate every level's slices), the transfer function sRGB for
// colour roles and linear for data, the PNG/JPEG fallback `source` kept. Every texture with
// MSFT_texture_dds must name a DDS image with a DX10 header and a full chain.
//
// Prints one line per asset and a final "N passed, M failed"; exits 1 on any failure, 2 when no
// asset was found.

import { readFileSync } from 'node:fs';
import { basename, dirname, join } from 'node:path';
import validator from 'gltf-validator';
import { read } from 'ktx-parse';
import { ZSTDDecoder } from 'zstddec';
import { collect, finish, pathArgs } from '../files.mjs';

const zstd = new ZSTDDecoder();
await zstd.init();

const COLOR_SLOTS = ['baseColorTexture', 'emissiveTexture'];

function parseAsset(bytes) {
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

function imageBytes(asset, dir, image) {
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

// The roles' colour classes of each texture: true if some use is a colour slot.
function colorTextures(json) {
	const color = new Set();
	for (const m of json.materials ?? []) {
		const slots = { ...m, ...(m.pbrMetallicRoughness ?? {}) };
		for (const s of COLOR_SLOTS) if (slots[s]) color.add(slots[s].index);
	}
	return color;
}

// ETC1S (KHR_DF_MODEL_ETC1S, BasisLZ): the global data's header and one image descriptor per
// level, each level's RGB (and alpha) slice inside its data, codebooks and tables whose lengths
// add up to the global data's.
function checkEtc1s(c, bytes, srgb, problems, what) {
	const expect = (x, m) => x || problems.push(`${what}: ${m}`);
	expect(c.vkFormat === 0, `vkFormat ${c.vkFormat}, expected 0 (ETC1S)`);
	expect(c.supercompressionScheme === 1, `supercompressionScheme ${c.supercompressionScheme}, expected 1 (BasisLZ)`);
	const d = c.dataFormatDescriptor[0];
	expect(d.texelBlockDimension.join() === '3,3,0,0', `texelBlockDimension ${d.texelBlockDimension}`);
	expect(d.transferFunction === (srgb ? 2 : 1), `transferFunction ${d.transferFunction}, expected ${srgb ? 'sRGB' : 'linear'}`);
	const g = c.globalData;
	expect(g && g.endpointCount > 0 && g.selectorCount > 0, 'no BasisLZ global data');
	const full = Math.floor(Math.log2(Math.max(c.pixelWidth, c.pixelHeight))) + 1;
	expect(c.levelCount === full && c.levels.length === full, `${c.levels.length} levels, expected ${full}`);
	expect(g.imageDescs.length === c.levelCount, `${g.imageDescs.length} image descriptors for ${c.levelCount} levels`);
	c.levels.forEach((level, l) => {
		const im = g.imageDescs[l];
		const end = Math.max(im.rgbSliceByteOffset + im.rgbSliceByteLength, im.alphaSliceByteOffset + im.alphaSliceByteLength);
		expect(im.rgbSliceByteLength > 0 && end === level.levelData.byteLength, `level ${l}: slices end at ${end} of ${level.levelData.byteLength} bytes`);
	});
	expect(typeof c.keyValue.KTXwriter === 'string' && c.keyValue.KTXwriter.startsWith('pamip '), 'no pamip KTXwriter');
	return `ETC1S ${c.pixelWidth}x${c.pixelHeight} ${c.levelCount} levels ${srgb ? 'sRGB' : 'linear'} ${g.endpointCount} endpoints ${g.selectorCount} selectors ${bytes.byteLength} B`;
}

function checkKtx(bytes, srgb, problems, what) {
	const expect = (c, m) => c || problems.push(`${what}: ${m}`);
	const c = read(bytes);
	if (c.dataFormatDescriptor[0].colorModel === 163) return checkEtc1s(c, bytes, srgb, problems, what);
	expect(c.vkFormat === 0, `vkFormat ${c.vkFormat}, expected 0 (UASTC)`);
	expect(c.typeSize === 1, `typeSize ${c.typeSize}`);
	expect(c.supercompressionScheme === 2, `supercompressionScheme ${c.supercompressionScheme}, expected 2 (zstd)`);
	const d = c.dataFormatDescriptor[0];
	expect(d.colorModel === 166, `colorModel ${d.colorModel}, expected 166 (UASTC)`);
	expect(d.texelBlockDimension.join() === '3,3,0,0', `texelBlockDimension ${d.texelBlockDimension}`);
	expect(d.bytesPlane[0] === 16, `bytesPlane0 ${d.bytesPlane[0]}`);
	expect(d.transferFunction === (srgb ? 2 : 1), `transferFunction ${d.transferFunction}, expected ${srgb ? 'sRGB' : 'linear'}`);
	const w = c.pixelWidth;
	const h = c.pixelHeight;
	const full = Math.floor(Math.log2(Math.max(w, h))) + 1;
	expect(c.levelCount === full && c.levels.length === full, `${c.levels.length} levels, a ${w}x${h} chain has ${full}`);
	let raw = 0;
	c.levels.forEach((level, l) => {
		const wl = Math.max(1, w >> l);
		const hl = Math.max(1, h >> l);
		const want = Math.ceil(wl / 4) * Math.ceil(hl / 4) * 16;
		expect(level.uncompressedByteLength === want, `level ${l} uncompressedByteLength ${level.uncompressedByteLength}, expected ${want}`);
		const blocks = zstd.decode(level.levelData, level.uncompressedByteLength);
		expect(blocks.byteLength === want, `level ${l} decodes to ${blocks.byteLength} bytes, expected ${want}`);
		raw += blocks.byteLength;
	});
	expect(typeof c.keyValue.KTXwriter === 'string' && c.keyValue.KTXwriter.startsWith('pamip '), 'no pamip KTXwriter');
	return `UASTC ${w}x${h} ${c.levelCount} levels ${srgb ? 'sRGB' : 'linear'} ${bytes.byteLength}/${raw} B`;
}

function checkDds(bytes, problems, what) {
	const expect = (c, m) => c || problems.push(`${what}: ${m}`);
	const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
	expect(new TextDecoder().decode(bytes.subarray(0, 4)) === 'DDS ', 'no DDS magic');
	expect(new TextDecoder().decode(bytes.subarray(84, 88)) === 'DX10', 'no DX10 header');
	const h = v.getUint32(12, true);
	const w = v.getUint32(16, true);
	const mips = v.getUint32(28, true);
	const dxgi = v.getUint32(128, true);
	const full = Math.floor(Math.log2(Math.max(w, h))) + 1;
	expect(mips === full, `${mips} levels, a ${w}x${h} chain has ${full}`);
	const block = { 80: 8, 83: 16, 98: 16, 99: 16 }[dxgi];
	let size = 0;
	for (let l = 0; l < mips; l++) {
		const wl = Math.max(1, w >> l);
		const hl = Math.max(1, h >> l);
		size += block ? Math.ceil(wl / 4) * Math.ceil(hl / 4) * block : wl * hl * 4;
	}
	expect(bytes.byteLength === 148 + size, `${bytes.byteLength} bytes, expected ${148 + size}`);
	return `DDS dxgi ${dxgi} ${w}x${h} ${mips} levels`;
}

async function checkAsset(file) {
	const problems = [];
	const bytes = new Uint8Array(readFileSync(file));
	const dir = dirname(file);
	const report = await validator.validateBytes(bytes, {
		uri: basename(file),
		maxIssues: 0,
		externalResourceFunction: (uri) =>
			Promise.resolve(new Uint8Array(readFileSync(join(dir, decodeURIComponent(uri))))),
	});
	const { numErrors, numWarnings, numInfos } = report.issues;
	const codes = [...new Set(report.issues.messages.filter((m) => m.severity <= 1).map((m) => m.code))];
	for (const m of report.issues.messages.filter((m) => m.severity === 0)) {
		problems.push(`validator: ${m.code} at ${m.pointer}: ${m.message}`);
	}
	const asset = parseAsset(bytes);
	const json = asset.json;
	const color = colorTextures(json);
	const lines = [];
	let processed = 0;
	(json.textures ?? []).forEach((t, i) => {
		const basisu = t.extensions?.KHR_texture_basisu;
		const dds = t.extensions?.MSFT_texture_dds;
		if (!basisu && !dds) return;
		processed++;
		const what = `texture ${i}`;
		const fallback = json.images?.[t.source];
		if (!fallback) {
			problems.push(`${what}: no fallback source`);
		} else {
			const fb = imageBytes(asset, dir, fallback);
			const png = fb[0] === 0x89 && fb[1] === 0x50;
			const jpeg = fb[0] === 0xff && fb[1] === 0xd8;
			if (!png && !jpeg) problems.push(`${what}: fallback source is not PNG or JPEG`);
		}
		try {
			const img = json.images[(basisu ?? dds).source];
			const data = imageBytes(asset, dir, img);
			if (basisu) {
				if (img.mimeType !== 'image/ktx2') problems.push(`${what}: mimeType ${img.mimeType}`);
				lines.push(`${what}: ${checkKtx(data, color.has(i), problems, what)}`);
			} else {
				if (img.mimeType !== 'image/vnd-ms.dds') problems.push(`${what}: mimeType ${img.mimeType}`);
				lines.push(`${what}: ${checkDds(data, problems, what)}`);
			}
		} catch (e) {
			problems.push(`${what}: ${e.message}`);
		}
	});
	if (processed === 0) problems.push('no texture carries KHR_texture_basisu or MSFT_texture_dds');
	const summary = `validator ${numErrors} errors, ${numWarnings} warnings, ${numInfos} infos${codes.length ? ` (${codes.join(', ')})` : ''}`;
	return { problems, summary, lines };
}

const files = collect(pathArgs(), (name) => /\.(gltf|glb)$/i.test(name));
let passed = 0;
let failed = 0;
for (const file of files) {
	let r;
	try {
		r = await checkAsset(file);
	} catch (e) {
		r = { problems: [`unreadable: ${e.message}`], summary: '', lines: [] };
	}
	if (r.problems.length === 0) {
		passed++;
		console.log(`ok   ${basename(file)}: ${r.summary}`);
	} else {
		failed++;
		console.log(`FAIL ${basename(file)}: ${r.summary}`);
		for (const p of r.problems) console.log(`     ${p}`);
	}
	for (const l of r.lines) console.log(`     ${l}`);
}
finish(passed, failed, files.length, 'no .gltf or .glb files found');
