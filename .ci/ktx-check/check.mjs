// Independent check of pamip's KTX2 output with ktx-parse (https://github.com/donmccurdy/KTX-Parse).
//
// Usage: node check.mjs PATH...   (each PATH a .ktx2 file or a directory searched for *.ktx2)
//
// Besides the fields that ktx-parse exposes, the header's section index is read directly, and each
// file must come out byte for byte the same when ktx-parse serialises what it read.
//
// Prints one line per file and a final "N passed, M failed"; exits 1 on any failure, 2 when no
// file was found (an empty directory means the step that writes the files is broken).

import { readFileSync } from 'node:fs';
import { basename } from 'node:path';
import { read, write } from 'ktx-parse';
import { collect, finish, pathArgs } from '../files.mjs';

const TRANSFER_LINEAR = 1;
const TRANSFER_SRGB = 2;
const QUALIFIER_LINEAR = 0x10;
const QUALIFIER_SIGNED = 0x40;
const QUALIFIER_FLOAT = 0x80;
const CHANNEL_IDS = [0, 1, 2, 15]; // R, G, B, A in KHR_DF_MODEL_RGBSDA

// The formats pamip writes: bytes per texel, bytes per component, allowed transfer functions.
// 16-bit and float formats have no _SRGB variant: an sRGB transfer in the DFD is allowed there.
const FORMATS = {
	37: { name: 'R8G8B8A8_UNORM', texel: 4, typeSize: 1, float: false, transfers: [TRANSFER_LINEAR] },
	43: { name: 'R8G8B8A8_SRGB', texel: 4, typeSize: 1, float: false, transfers: [TRANSFER_SRGB] },
	91: { name: 'R16G16B16A16_UNORM', texel: 8, typeSize: 2, float: false, transfers: [TRANSFER_LINEAR, TRANSFER_SRGB] },
	109: { name: 'R32G32B32A32_SFLOAT', texel: 16, typeSize: 4, float: true, transfers: [TRANSFER_LINEAR, TRANSFER_SRGB] },
};

const asFloat = (i32) => new Float32Array(new Int32Array([i32]).buffer)[0];
const lcm = (a, b) => {
	const gcd = (x, y) => (y === 0 ? x : gcd(y, x % y));
	return (a / gcd(a, b)) * b;
};

function checkFile(path) {
	const problems = [];
	const expect = (cond, msg) => {
		if (!cond) problems.push(msg);
	};
	// A fresh copy: its ArrayBuffer starts at file offset 0, so view offsets are file offsets,
	// and a level that points past the end of the file makes ktx-parse throw.
	const bytes = new Uint8Array(readFileSync(path));
	const c = read(bytes);
	const view = new DataView(bytes.buffer);

	const f = FORMATS[c.vkFormat];
	if (!f) return { problems: [`vkFormat ${c.vkFormat} is not one pamip writes`], c };

	expect(c.typeSize === f.typeSize, `typeSize ${c.typeSize}, expected ${f.typeSize}`);
	expect(c.pixelWidth >= 1 && c.pixelHeight >= 1, `size ${c.pixelWidth}x${c.pixelHeight}`);
	expect(c.pixelDepth === 0, `pixelDepth ${c.pixelDepth}`);
	expect(c.layerCount === 0, `layerCount ${c.layerCount}`);
	expect(c.faceCount === 1, `faceCount ${c.faceCount}`);
	expect(c.supercompressionScheme === 0, `supercompressionScheme ${c.supercompressionScheme}`);

	const w = c.pixelWidth;
	const h = c.pixelHeight;
	const full = Math.floor(Math.log2(Math.max(w, h))) + 1;
	expect(c.levelCount === full, `levelCount ${c.levelCount}, a ${w}x${h} chain has ${full}`);
	expect(c.levels.length === c.levelCount, `${c.levels.length} levels read, levelCount ${c.levelCount}`);

	// Level data: sizes, alignment, smallest level first in the file.
	const align = lcm(f.texel, 4);
	let previousOffset = Infinity;
	c.levels.forEach((level, l) => {
		const wl = Math.max(1, w >> l);
		const hl = Math.max(1, h >> l);
		const want = wl * hl * f.texel;
		const got = level.levelData.byteLength;
		expect(got === want, `level ${l} (${wl}x${hl}) holds ${got} bytes, expected ${want}`);
		expect(level.uncompressedByteLength === want, `level ${l} uncompressedByteLength ${level.uncompressedByteLength}`);
		const offset = level.levelData.byteOffset;
		expect(offset % align === 0, `level ${l} at offset ${offset}, not ${align}-aligned`);
		expect(offset < previousOffset, `level ${l} at ${offset} is not stored before level ${l - 1}`);
		previousOffset = offset;
	});
	if (c.levels.length > 0) {
		const l0 = c.levels[0].levelData;
		expect(l0.byteOffset + l0.byteLength === bytes.byteLength, 'level 0 does not end the file');
	}

	// Section index (read directly: ktx-parse does not expose it).
	const dfdOffset = view.getUint32(48, true);
	const dfdLength = view.getUint32(52, true);
	const kvdOffset = view.getUint32(56, true);
	const kvdLength = view.getUint32(60, true);
	expect(dfdOffset === 80 + 24 * Math.max(1, c.levelCount), `dfdByteOffset ${dfdOffset}`);
	expect(view.getUint32(dfdOffset, true) === dfdLength, 'dfdTotalSize != dfdByteLength');
	expect(kvdOffset % 4 === 0 && kvdLength % 4 === 0, 'key/value data not 4-aligned');
	expect(view.getBigUint64(64, true) === 0n && view.getBigUint64(72, true) === 0n, 'unexpected SGD');
	const lastLevel = c.levels[c.levels.length - 1]?.levelData;
	expect(!lastLevel || lastLevel.byteOffset >= kvdOffset + kvdLength, 'level data overlaps the key/value data');

	// Data format descriptor.
	expect(c.dataFormatDescriptor.length === 1, `${c.dataFormatDescriptor.length} DFD blocks`);
	const d = c.dataFormatDescriptor[0];
	expect(d.vendorId === 0 && d.descriptorType === 0, `DFD block ${d.vendorId}/${d.descriptorType} is not Khronos basic`);
	expect(d.versionNumber === 2, `DFD version ${d.versionNumber}`);
	expect(d.colorModel === 1, `colorModel ${d.colorModel}, expected RGBSDA`);
	expect(d.colorPrimaries === 1, `colorPrimaries ${d.colorPrimaries}, expected BT709`);
	expect(f.transfers.includes(d.transferFunction), `transferFunction ${d.transferFunction} does not match ${f.name}`);
	expect(d.flags === 0, `flags ${d.flags}, expected straight alpha`);
	expect(d.texelBlockDimension.every((x) => x === 0), `texelBlockDimension ${d.texelBlockDimension}`);
	expect(
		d.bytesPlane[0] === f.texel && d.bytesPlane.slice(1).every((x) => x === 0),
		`bytesPlane ${d.bytesPlane}`,
	);
	expect(d.samples.length === 4, `${d.samples.length} samples`);
	const bits = 8 * f.typeSize;
	d.samples.forEach((s, i) => {
		const id = s.channelType & 0x0f;
		const q = s.channelType & 0xf0;
		const srgb = d.transferFunction === TRANSFER_SRGB;
		let wantQ = f.float ? QUALIFIER_FLOAT | QUALIFIER_SIGNED : 0;
		if (id === 15 && srgb) wantQ |= QUALIFIER_LINEAR;
		expect(id === CHANNEL_IDS[i], `sample ${i} channel ${id}`);
		expect(q === wantQ, `sample ${i} qualifiers 0x${q.toString(16)}, expected 0x${wantQ.toString(16)}`);
		expect(s.bitOffset === i * bits, `sample ${i} bitOffset ${s.bitOffset}`);
		expect(s.bitLength === bits - 1, `sample ${i} bitLength ${s.bitLength + 1}`);
		expect(s.samplePosition.every((x) => x === 0), `sample ${i} position ${s.samplePosition}`);
		if (f.float) {
			const lo = asFloat(s.sampleLower);
			const hi = asFloat(s.sampleUpper);
			expect(lo === -1 && hi === 1, `sample ${i} float range [${lo}, ${hi}]`);
		} else {
			expect(s.sampleLower === 0 && s.sampleUpper === 2 ** bits - 1, `sample ${i} range [${s.sampleLower}, ${s.sampleUpper}]`);
		}
	});

	const writer = c.keyValue.KTXwriter;
	expect(typeof writer === 'string' && writer.startsWith('pamip '), `KTXwriter ${JSON.stringify(writer)}`);

	// ktx-parse's own writer lays a container out as the spec does: it must give the same bytes.
	const again = write(c, { keepWriter: true });
	if (again.byteLength !== bytes.byteLength || again.some((x, i) => x !== bytes[i])) {
		const at = again.findIndex((x, i) => x !== bytes[i]);
		problems.push(`ktx-parse write() gives other bytes (${again.byteLength} vs ${bytes.byteLength}, first difference at ${at})`);
	}
	return { problems, c, f };
}

const args = pathArgs();
let files;
try {
	files = collect(args, (name) => name.endsWith('.ktx2'));
} catch (e) {
	console.error(`check.mjs: ${e.message}`);
	process.exit(2);
}
let passed = 0;
let failed = 0;
for (const file of files) {
	let result;
	try {
		result = checkFile(file);
	} catch (e) {
		result = { problems: [`unreadable: ${e.message}`] };
	}
	const { problems, c, f } = result;
	if (problems.length === 0) {
		passed++;
		const tf = c.dataFormatDescriptor[0].transferFunction === TRANSFER_SRGB ? 'sRGB' : 'linear';
		console.log(`ok   ${basename(file)}: ${f.name} ${c.pixelWidth}x${c.pixelHeight}, ${c.levelCount} level${c.levelCount === 1 ? '' : 's'}, ${tf}`);
	} else {
		failed++;
		console.log(`FAIL ${basename(file)}: ${problems.join('; ')}`);
	}
}
finish(passed, failed, files.length, 'no .ktx2 files found');
