// Loads an HTML page in headless Chromium through the DevTools protocol (over a pipe, no
// network port) and checks that every <img> loaded and that nothing reached the console as an
// error (page exceptions, console.error, failed resource loads).
//
//   node tests/chromium/check_html.mjs PATH/index.html        (CHROMIUM=... picks the binary)
//
// Prints one line per problem and "html check: N passed, M failed" (N images loaded, M problems);
// exits 0 when there is no problem, 1 otherwise, 2 when Chromium cannot be run.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const page = process.argv[2];
if (!page || !existsSync(page)) {
    console.error(`usage: check_html.mjs PAGE.html (no such file: ${page})`);
    process.exit(2);
}
const url = pathToFileURL(resolve(page)).href;
const binary = process.env.CHROMIUM || 'chromium';
const profile = mkdtempSync(join(tmpdir(), 'pamip-chromium-'));
const args = [
    '--headless',
    '--no-sandbox',
    '--disable-gpu',
    '--disable-background-networking',
    '--disable-component-update',
    '--disable-sync',
    '--no-first-run',
    '--no-default-browser-check',
    '--allow-file-access-from-files',
    `--user-data-dir=${profile}`,
    '--remote-debugging-pipe',
    'about:blank',
];
const proc = spawn(binary, args, { stdio: ['ignore', 'ignore', 'pipe', 'pipe', 'pipe'] });
let stderr = '';
proc.stderr.on('data', (d) => { stderr += d.toString(); });

let finished = false;
function finish(code, lines) {
    if (finished) return;
    finished = true;
    for (const l of lines) console.log(l);
    try { proc.kill('SIGKILL'); } catch { /* gone */ }
    try { rmSync(profile, { recursive: true, force: true }); } catch { /* best effort */ }
    process.exit(code);
}
proc.on('error', (e) => finish(2, [`html check: cannot run ${binary}: ${e.message}`]));
proc.on('exit', (code) => {
    if (!finished) finish(2, [`html check: ${binary} exited early (${code}): ${stderr.slice(-2000)}`]);
});
const timer = setTimeout(() => finish(1, ['html check: timed out after 90 s', 'html check: 0 passed, 1 failed']), 90000);

const toChrome = proc.stdio[3];
const fromChrome = proc.stdio[4];
let nextId = 0;
const pending = new Map();
const waiters = [];
const problems = [];
let buffer = '';
fromChrome.on('data', (chunk) => {
    buffer += chunk.toString('utf8');
    let end;
    while ((end = buffer.indexOf('\0')) >= 0) {
        const msg = JSON.parse(buffer.slice(0, end));
        buffer = buffer.slice(end + 1);
        if (msg.id !== undefined && pending.has(msg.id)) {
            const { ok, fail } = pending.get(msg.id);
            pending.delete(msg.id);
            if (msg.error) fail(new Error(JSON.stringify(msg.error)));
            else ok(msg.result);
        } else {
            onEvent(msg);
        }
    }
});
function send(method, params = {}, sessionId) {
    const id = ++nextId;
    const msg = { id, method, params };
    if (sessionId) msg.sessionId = sessionId;
    toChrome.write(JSON.stringify(msg) + '\0');
    return new Promise((ok, fail) => pending.set(id, { ok, fail }));
}
function onEvent(msg) {
    const p = msg.params || {};
    if (msg.method === 'Runtime.exceptionThrown') {
        problems.push(`exception: ${p.exceptionDetails?.exception?.description || p.exceptionDetails?.text}`);
    } else if (msg.method === 'Runtime.consoleAPICalled' && (p.type === 'error' || p.type === 'assert')) {
        problems.push(`console.${p.type}: ${(p.args || []).map((a) => a.value ?? a.description).join(' ')}`);
    } else if (msg.method === 'Log.entryAdded' && p.entry?.level === 'error') {
        problems.push(`console error (${p.entry.source}): ${p.entry.text} ${p.entry.url || ''}`.trim());
    }
    for (const w of waiters.slice()) {
        if (w.method === msg.method) {
            waiters.splice(waiters.indexOf(w), 1);
            w.resolve(msg);
        }
    }
}
function waitFor(method) {
    return new Promise((resolve) => waiters.push({ method, resolve }));
}

try {
    const { targetId } = await send('Target.createTarget', { url: 'about:blank' });
    const { sessionId } = await send('Target.attachToTarget', { targetId, flatten: true });
    await send('Runtime.enable', {}, sessionId);
    await send('Log.enable', {}, sessionId);
    await send('Page.enable', {}, sessionId);
    const loaded = waitFor('Page.loadEventFired');
    const nav = await send('Page.navigate', { url }, sessionId);
    if (nav.errorText) problems.push(`navigation failed: ${nav.errorText}`);
    await loaded;
    // Give late console messages a moment.
    await new Promise((r) => setTimeout(r, 300));
    const { result } = await send('Runtime.evaluate', {
        expression: `JSON.stringify(Array.from(document.images).map(i => ({
            src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0 })))`,
        returnByValue: true,
    }, sessionId);
    const images = JSON.parse(result.value);
    let ok = 0;
    for (const img of images) {
        if (img.ok) ok++;
        else problems.push(`image not loaded: ${img.src}`);
    }
    if (images.length === 0) problems.push('the page has no image');
    clearTimeout(timer);
    await send('Browser.close').catch(() => {});
    const lines = problems.map((p) => `problem: ${p}`);
    lines.push(`html check: ${images.length} images, ${ok} loaded, ${problems.length} problems`);
    lines.push(`html check: ${ok} passed, ${problems.length} failed`);
    finish(problems.length === 0 ? 0 : 1, lines);
} catch (e) {
    finish(2, [`html check: DevTools protocol error: ${e.message}`, stderr.slice(-2000)]);
}
