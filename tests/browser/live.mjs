// `swarm serve` in a real browser: Debian's chromium, driven by playwright-core.
//
//     node tests/browser/live.mjs target/debug/swarm [--screenshot docs/live_view.png]
//
// Each check prints ok or FAIL with what it saw; the script exits 1 if any failed. It also
// prints the frame rates at 10^4 and 10^5 vehicles and the latency from a drag to the first
// frame drawn with the light in its new place.

import { spawn, execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";
import http from "node:http";
import { chromium } from "playwright-core";

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, "..", "..");
const swarm = resolve(process.argv[2] ?? join(root, "target", "debug", "swarm"));
const shotAt = process.argv.indexOf("--screenshot");
const screenshot = shotAt > 0 ? resolve(process.argv[shotAt + 1]) : null;
const scenario = join(here, "live_2b.ron");
const work = mkdtempSync(join(tmpdir(), "swarm-browser-"));
const failures = [];
const servers = [];

function check(name, ok, detail = "") {
  console.log(`${ok ? "ok  " : "FAIL"} ${name}${detail ? `: ${detail}` : ""}`);
  if (!ok) failures.push(name);
}

/** Starts `swarm serve` on a free port and resolves to its address. */
function serve(target, extra = []) {
  const child = spawn(swarm, ["serve", target, "--port", "0", ...extra], { stdio: ["ignore", "pipe", "inherit"] });
  servers.push(child);
  return new Promise((done, fail) => {
    let out = "";
    child.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/at (http:\/\/\S+\/)/);
      if (m) done({ child, url: m[1] });
    });
    child.on("exit", (code) => fail(new Error(`swarm serve exited with ${code}: ${out}`)));
    setTimeout(() => fail(new Error("swarm serve did not start")), 60000);
  });
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function until(page, what, predicate, arg, timeout = 20000) {
  try {
    await page.waitForFunction(predicate, arg, { timeout, polling: 20 });
    return true;
  } catch {
    console.log(`     (timed out waiting for ${what})`);
    return false;
  }
}

const state = (page) => page.evaluate(() => {
  const s = window.swarmView.state;
  return { step: s.step, n: s.n, poses: Array.from(s.poses), kinds: Array.from(s.kinds) };
});

const command = (page, c) => page.evaluate((c) => window.swarmView.send(c), c);

/** Opens the page of `url` and waits until it has drawn a state. */
async function open(browser, url) {
  const page = await browser.newPage({ viewport: { width: 1100, height: 760 } });
  page.on("pageerror", (e) => check("the page runs without script errors", false, String(e)));
  await page.goto(url);
  await until(page, "the first frame", () => window.swarmView.meta && window.swarmView.state && window.swarmView.drawn > 0);
  return page;
}

/** Rows of a trajectory.csv, by step. */
function trajectory(dir) {
  const rows = new Map();
  for (const line of readFileSync(join(dir, "trajectory.csv"), "utf8").trim().split("\n").slice(1)) {
    const [step, id, x, y, theta] = line.split(",").map(Number);
    if (!rows.has(step)) rows.set(step, []);
    rows.get(step)[id] = [x, y, theta];
  }
  return rows;
}

/** Whether page poses (f32) are the f64 rows rounded to f32, bit for bit. */
function samePoses(poses, rows) {
  return rows.every((r, i) => r.every((v, k) => Math.fround(v) === poses[3 * i + k]));
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});

try {
  const { url } = await serve(scenario);
  const page = await open(browser, url);

  // The canvas draws each vehicle where the server's state puts it, in its kind's colour.
  const pixels = await page.evaluate(() => {
    const v = window.swarmView, s = v.state, ctx = document.getElementById("view").getContext("2d");
    let hits = 0;
    for (let i = 0; i < s.n; i++) {
      const [px, py] = v.toPixel(s.poses[3 * i], s.poses[3 * i + 1]);
      const d = ctx.getImageData(Math.round(px), Math.round(py), 1, 1).data;
      const c = v.meta.colours[s.kinds[i]];
      if (Math.abs(d[0] - c[0]) + Math.abs(d[1] - c[1]) + Math.abs(d[2] - c[2]) < 30) hits += 1;
    }
    return { hits, n: s.n };
  });
  check("every vehicle is drawn at its position in its kind's colour", pixels.hits === pixels.n, `${pixels.hits} of ${pixels.n}`);

  // Pause: nothing moves.
  await command(page, { cmd: "play" });
  await until(page, "play", () => window.swarmView.state.step > 20);
  await command(page, { cmd: "pause" });
  await sleep(300);
  const paused = await state(page);
  await sleep(700);
  const later = await state(page);
  check("paused, nothing moves", paused.step === later.step && paused.poses.every((v, i) => v === later.poses[i]), `step ${paused.step} then ${later.step}`);

  // Drag the light; the 2b vehicles turn toward its new place.
  const target = [0.45, 1.55];
  const alignment = (s) => {
    let sum = 0, count = 0;
    for (let i = 0; i < s.n; i++) {
      if (s.kinds[i] !== 0) continue;
      let dx = target[0] - s.poses[3 * i], dy = target[1] - s.poses[3 * i + 1];
      dx -= 2 * Math.round(dx / 2); dy -= 2 * Math.round(dy / 2);
      sum += (Math.cos(s.poses[3 * i + 2]) * dx + Math.sin(s.poses[3 * i + 2]) * dy) / Math.hypot(dx, dy);
      count += 1;
    }
    return sum / count;
  };
  const box = await page.locator("#view").boundingBox();
  const [sx, sy] = await page.evaluate(() => window.swarmView.toPixel(1.0, 1.0));
  const [tx, ty] = await page.evaluate((t) => window.swarmView.toPixel(t[0], t[1]), target);
  const scale = box.width / (await page.evaluate(() => document.getElementById("view").width));
  await page.mouse.move(box.x + sx * scale, box.y + sy * scale);
  await page.mouse.down();
  for (let k = 1; k <= 10; k++) {
    await page.mouse.move(box.x + (sx + (tx - sx) * k / 10) * scale, box.y + (sy + (ty - sy) * k / 10) * scale);
    await sleep(30);
  }
  await page.mouse.up();
  const moved = await until(page, "the light to move", (t) => {
    const s = window.swarmView.meta.sources[0];
    return Math.hypot(s.x - t[0], s.y - t[1]) < 0.02;
  }, target);
  check("dragging the light moves it", moved);
  const before = alignment(await state(page));
  let best = -1, when = -1;
  for (let k = 5; k <= 60; k += 5) {
    const s0 = (await state(page)).step;
    await page.evaluate(() => { for (let i = 0; i < 5; i++) window.swarmView.send({ cmd: "step" }); });
    await until(page, `${k} steps`, (s) => window.swarmView.state.step === s, s0 + 5);
    const a = alignment(await state(page));
    if (a > best) [best, when] = [a, k];
  }
  check("the 2b group turns toward the light's new place within 60 steps", best > 0.4 && best > before + 0.4, `mean cosine to the light ${before.toFixed(2)} at the drag, ${best.toFixed(2)} after ${when} steps`);
  const latencies = await page.evaluate(() => window.swarmView.latencies);
  check("drags reach the screen", latencies.length > 0, `${latencies.length} drag frames`);
  const sorted = [...latencies].sort((a, b) => a - b);
  const median = sorted[Math.floor(sorted.length / 2)] ?? NaN;
  console.log(`     drag to first frame showing it: median ${median.toFixed(1)} ms, max ${(sorted[sorted.length - 1] ?? NaN).toFixed(1)} ms over ${sorted.length} moves`);

  // A gain of zero stops the 2b vehicles (no bias): the next frames show it.
  await page.locator("#gain0").fill("0");
  await until(page, "the gain to apply", () => window.swarmView.meta.groups[0].gain === 0);
  await command(page, { cmd: "play" });
  const g0 = await state(page);
  await until(page, "10 steps", (s0) => window.swarmView.state.step >= s0 + 10, g0.step);
  const g1 = await state(page);
  const still = g1.kinds.every((k, i) => k !== 0 || [0, 1, 2].every((c) => g1.poses[3 * i + c] === g0.poses[3 * i + c]));
  const fleeing = g1.kinds.some((k, i) => k !== 0 && g1.poses[3 * i] !== g0.poses[3 * i]);
  check("a gain slider at zero stops its group and no other", still && fleeing && g1.step > g0.step, `steps ${g0.step} -> ${g1.step}`);
  await page.locator("#gain0").fill("10");
  await until(page, "the gain to return", () => window.swarmView.meta.groups[0].gain === 10);
  await command(page, { cmd: "pause" });
  await sleep(200);

  // Save, then step 100 times: `swarm run` of the saved file goes the same way.
  await page.locator("#save").click();
  await until(page, "the saved scenario", () => window.swarmView.saved !== null);
  const savedAt = await state(page);
  const saved = await page.evaluate(() => window.swarmView.saved);
  const file = join(work, "saved.ron");
  writeFileSync(file, saved);
  const marks = [];
  for (const k of [50, 100]) {
    await page.evaluate((n) => { for (let i = 0; i < n; i++) window.swarmView.send({ cmd: "step" }); }, 50);
    await until(page, `${k} steps`, (s) => window.swarmView.state.step === s, savedAt.step + k);
    marks.push([k, await state(page)]);
  }
  execFileSync(swarm, ["--quiet", "run", file, "--steps", "100", "--out", join(work, "saved_run"), "--no-frames"]);
  const rows = trajectory(join(work, "saved_run"));
  const agree = marks.every(([k, s]) => samePoses(s.poses, rows.get(k)));
  check("swarm run of the saved scenario reproduces the page's next 100 steps", agree, `steps ${savedAt.step} + 50 and + 100, bit for bit in f32`);
  if (screenshot) {
    await command(page, { cmd: "play" });
    await sleep(1500);
    await page.screenshot({ path: screenshot });
    console.log(`     screenshot: ${screenshot}`);
  }

  // Malformed and oversized messages get an error frame; the server goes on serving.
  const abuse = await page.evaluate(() => new Promise((done) => {
    const ws = new WebSocket(`ws://${location.host}/ws`);
    const errors = [];
    ws.onmessage = (e) => {
      if (typeof e.data === "string") {
        const m = JSON.parse(e.data);
        if (m.type === "error") errors.push(m.message);
        if (errors.length === 4) { ws.close(); done(errors); }
      }
    };
    ws.onopen = () => {
      ws.send("{not json");
      ws.send(JSON.stringify({ cmd: "fly" }));
      ws.send(JSON.stringify({ cmd: "speed", value: 1e9 }));
      ws.send("x".repeat(100000));
    };
    setTimeout(() => done(errors), 5000);
  }));
  check("malformed and oversized commands get error frames", abuse.length === 4, JSON.stringify(abuse.map((m) => m.slice(0, 50))));
  const huge = await page.evaluate(() => new Promise((done) => {
    const ws = new WebSocket(`ws://${location.host}/ws`);
    ws.onopen = () => ws.send("y".repeat(3 << 20));
    ws.onclose = () => done("closed");
    setTimeout(() => done("open"), 5000);
  }));
  const framesBefore = await page.evaluate(() => window.swarmView.frames);
  await sleep(500);
  const framesAfter = await page.evaluate(() => window.swarmView.frames);
  check("a message past the limit closes only its own connection", huge === "closed" && framesAfter > framesBefore, `${huge}; frames ${framesBefore} -> ${framesAfter}`);
  const status = (path, headers = {}) => new Promise((done, fail) => {
    const u = new URL(url);
    http.get({ host: u.hostname, port: u.port, path, headers }, (r) => { r.resume(); done(r.statusCode); }).on("error", fail);
  });
  const other = await status("/../../etc/passwd");
  const foreign = await status("/ws", { Origin: "http://evil.example", Connection: "Upgrade", Upgrade: "websocket", "Sec-WebSocket-Version": "13", "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==" });
  check("it serves nothing but its page, and no other origin", other === 404 && foreign === 403, `path ${other}, foreign origin ${foreign}`);
  await page.close();

  // A replay scrubbed to step k shows row k of trajectory.csv.
  const runDir = join(work, "recorded");
  execFileSync(swarm, ["--quiet", "run", scenario, "--steps", "40", "--out", runDir, "--no-frames"]);
  const replay = await serve(runDir);
  const rpage = await open(browser, replay.url);
  await rpage.locator("#scrub").fill("17");
  await until(rpage, "step 17", () => window.swarmView.state.step === 17);
  const r17 = await state(rpage);
  check("a replay scrubbed to step 17 shows row 17 of trajectory.csv", r17.step === 17 && samePoses(r17.poses, trajectory(runDir).get(17)));
  await rpage.close();

  // Obstacles: the arena's are drawn in grey where the server says they are.
  const arena = await serve(join(root, "scenarios", "arena.ron"));
  const apage = await open(browser, arena.url);
  const grey = await apage.evaluate(() => {
    const v = window.swarmView, ctx = document.getElementById("view").getContext("2d");
    const at = (x, y) => { const [px, py] = v.toPixel(x, y); return Array.from(ctx.getImageData(Math.round(px), Math.round(py), 1, 1).data.slice(0, 3)); };
    const o = v.meta.obstacles;
    // The first disc's centre, the box's centre (the mean of its corners), and open floor.
    const box = o.find((b) => b.outline && b.outline.length === 4);
    const mid = box.outline.reduce(([a, b], [x, y]) => [a + x / 4, b + y / 4], [0, 0]);
    return { n: o.length, disc: at(o[0].circle[0], o[0].circle[1]), box: at(mid[0], mid[1]), floor: at(0.02, 3.98) };
  });
  const isGrey = (c) => c[0] === 150 && c[1] === 150 && c[2] === 150;
  check("obstacles are drawn in grey at their places", grey.n === 7 && isGrey(grey.disc) && isGrey(grey.box) && !isGrey(grey.floor), JSON.stringify(grey));
  await apage.close();
  arena.child.kill("SIGINT");

  // Frame rates at 10^4 and 10^5 vehicles, counted with requestAnimationFrame over 10 s.
  for (const count of [10000, 100000]) {
    const big = await serve(scenario, ["--set", `vehicles[0].count=${count / 2}`, "--set", `vehicles[1].count=${count / 2}`]);
    const bpage = await open(browser, big.url);
    await command(bpage, { cmd: "play" });
    await sleep(1000);
    const [r0, d0, f0] = await bpage.evaluate(() => [window.swarmView.rafs, window.swarmView.drawn, window.swarmView.frames]);
    await sleep(10000);
    const [r1, d1, f1] = await bpage.evaluate(() => [window.swarmView.rafs, window.swarmView.drawn, window.swarmView.frames]);
    console.log(`     ${count} vehicles: ${((r1 - r0) / 10).toFixed(1)} animation frames/s, ${((d1 - d0) / 10).toFixed(1)} drawn/s, ${((f1 - f0) / 10).toFixed(1)} states received/s`);
    check(`${count} vehicles are drawn while playing`, d1 > d0);
    await bpage.close();
    big.child.kill("SIGINT");
  }
} catch (e) {
  check("the browser tests ran to the end", false, e.stack ?? String(e));
} finally {
  await browser.close();
  // Ctrl-C stops every server cleanly.
  for (const child of servers) {
    if (child.exitCode === null) {
      const exited = new Promise((r) => child.on("exit", (code, signal) => r(code ?? signal)));
      child.kill("SIGINT");
      const code = await Promise.race([exited, sleep(10000).then(() => "still running")]);
      check("Ctrl-C stops swarm serve cleanly", code === 0, `exit ${code}`);
    }
  }
}
console.log(failures.length ? `${failures.length} browser checks failed` : "all browser checks passed");
process.exit(failures.length ? 1 : 0);
