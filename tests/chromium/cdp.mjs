// Headless Chromium driven through the DevTools protocol over a pipe (no network port), for the
// checks that load pages in it (check_html.mjs, .ci/three-check/check.mjs).
//
//   const b = launch({ label: 'html check', timeoutMs: 90000, args: [...] });
//   const session = await b.open(url);          // a new page, console and errors recorded
//   const value = await b.evaluate(session, 'expression', { awaitPromise: true });
//   b.finish(code, lines);                      // prints the lines, kills Chromium, exits
//
// Every page exception, console.error/assert and failed resource load is pushed to
// `b.problems`. CHROMIUM=... picks the binary (default `chromium`). Exits 2 when Chromium
// cannot be run, 1 at the timeout.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export function launch({ label, timeoutMs = 90000, args = [] }) {
    const binary = process.env.CHROMIUM || 'chromium';
    const profile = mkdtempSync(join(tmpdir(), 'pamip-chromium-'));
    const flags = [
        '--headless',
        '--no-sandbox',
        '--disable-background-networking',
        '--disable-component-update',
        '--disable-sync',
        '--no-first-run',
        '--no-default-browser-check',
        ...args,
        `--user-data-dir=${profile}`,
        '--remote-debugging-pipe',
        'about:blank',
    ];
    const proc = spawn(binary, flags, { stdio: ['ignore', 'ignore', 'pipe', 'pipe', 'pipe'] });
    let stderr = '';
    proc.stderr.on('data', (d) => { stderr += d.toString(); });

    let finished = false;
    const problems = [];
    function finish(code, lines) {
        if (finished) return;
        finished = true;
        clearTimeout(timer);
        for (const l of lines) console.log(l);
        try { proc.kill('SIGKILL'); } catch { /* gone */ }
        try { rmSync(profile, { recursive: true, force: true }); } catch { /* best effort */ }
        process.exit(code);
    }
    proc.on('error', (e) => finish(2, [`${label}: cannot run ${binary}: ${e.message}`]));
    proc.on('exit', (code) => {
        if (!finished) finish(2, [`${label}: ${binary} exited early (${code}): ${stderr.slice(-2000)}`]);
    });
    const timer = setTimeout(
        () => finish(1, [...problems.map((p) => `problem: ${p}`), `${label}: timed out after ${timeoutMs / 1000} s`, `${label}: 0 passed, 1 failed`]),
        timeoutMs,
    );

    const toChrome = proc.stdio[3];
    const fromChrome = proc.stdio[4];
    let nextId = 0;
    const pending = new Map();
    const waiters = [];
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
    // A new page at `url`, with its console and errors recorded; resolves once it has loaded.
    async function open(url) {
        const { targetId } = await send('Target.createTarget', { url: 'about:blank' });
        const { sessionId } = await send('Target.attachToTarget', { targetId, flatten: true });
        await send('Runtime.enable', {}, sessionId);
        await send('Log.enable', {}, sessionId);
        await send('Page.enable', {}, sessionId);
        const loaded = waitFor('Page.loadEventFired');
        const nav = await send('Page.navigate', { url }, sessionId);
        if (nav.errorText) problems.push(`navigation failed: ${nav.errorText}`);
        await loaded;
        return sessionId;
    }
    // The value of `expression` in the page (a promise's value with `awaitPromise`).
    async function evaluate(sessionId, expression, { awaitPromise = false } = {}) {
        const { result, exceptionDetails } = await send('Runtime.evaluate', {
            expression,
            returnByValue: true,
            awaitPromise,
        }, sessionId);
        if (exceptionDetails) {
            throw new Error(exceptionDetails.exception?.description || exceptionDetails.text);
        }
        return result.value;
    }
    async function close() {
        await send('Browser.close').catch(() => {});
    }
    return { send, open, evaluate, close, finish, problems, stderr: () => stderr };
}
