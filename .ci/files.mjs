// What the checks under .ci share: the files named on their command line, and how they end.

import { readdirSync, statSync } from 'node:fs';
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
