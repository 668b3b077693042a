// Loads an HTML page in headless Chromium through the DevTools protocol (over a pipe, no
// network port; cdp.mjs) and checks that every <img> loaded and that nothing reached the
// console as an error (page exceptions, console.error, failed resource loads).
//
//   node tests/chromium/check_html.mjs PATH/index.html        (CHROMIUM=... picks the binary)
//
// Prints one line per problem and "html check: N passed, M failed" (N images loaded, M problems);
// exits 0 when there is no problem, 1 otherwise, 2 when Chromium cannot be run.
import { existsSync } from 'node:fs';
import { resolve } from 'node:path';
import { pathToFileURL } from 'node:url';
import { launch } from './cdp.mjs';

const page = process.argv[2];
if (!page || !existsSync(page)) {
    console.error(`usage: check_html.mjs PAGE.html (no such file: ${page})`);
    process.exit(2);
}
const url = pathToFileURL(resolve(page)).href;
const b = launch({
    label: 'html check',
    timeoutMs: 90000,
    args: ['--disable-gpu', '--allow-file-access-from-files'],
});
const { problems } = b;

try {
    const session = await b.open(url);
    // Give late console messages a moment.
    await new Promise((r) => setTimeout(r, 300));
    const images = JSON.parse(await b.evaluate(session, `JSON.stringify(Array.from(document.images).map(i => ({
        src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0 })))`));
    let ok = 0;
    for (const img of images) {
        if (img.ok) ok++;
        else problems.push(`image not loaded: ${img.src}`);
    }
    if (images.length === 0) problems.push('the page has no image');
    await b.close();
    const lines = problems.map((p) => `problem: ${p}`);
    lines.push(`html check: ${images.length} images, ${ok} loaded, ${problems.length} problems`);
    lines.push(`html check: ${ok} passed, ${problems.length} failed`);
    b.finish(problems.length === 0 ? 0 : 1, lines);
} catch (e) {
    b.finish(2, [`html check: DevTools protocol error: ${e.message}`, b.stderr().slice(-2000)]);
}
