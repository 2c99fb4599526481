// The debrief's speed and memory with a long recording, in headless Chromium: a station over a
// folder holding one recording (`cargo run --release --example long_recording -- DIR/NAME 2`
// makes a 2-hour, 100 Hz one); the list, the summary (one pass over every row) and the pieces
// timed against reading the whole file once (`dd bs=256K`, the baseline, same run); the page's load
// to its first shown cycle, and its JS heap and the station's memory after loading, after
// playing at 16× and after scrubbing. Three runs of each timing.
// Usage: node debrief-bench.mjs HILBRIDGE_BINARY FOLDER
import { spawn, spawnSync } from "node:child_process";
import { readFileSync, readdirSync, statSync } from "node:fs";
import { join, resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const [binary, folder] = process.argv.slice(2);
const repo = resolve(dirname(fileURLToPath(import.meta.url)), "..");
const name = readdirSync(folder).find((n) => statSync(join(folder, n)).isDirectory());
const file = join(folder, name, "cycles.bin");
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const ms = (start) => Number(process.hrtime.bigint() - start) / 1e6;
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const memory = (pid) => Object.fromEntries(readFileSync(`/proc/${pid}/status`, "utf8").split("\n")
  .filter((l) => /^Vm(RSS|HWM):/.test(l)).map((l) => [l.split(":")[0], Number(l.match(/(\d+)/)[1]) / 1024]));

const station = spawn(resolve(binary), ["demo", "--duration-s", "3600", "--station", "127.0.0.1:0", "--station-recordings", folder],
  { cwd: repo, stdio: ["ignore", "pipe", "pipe"] });
let said = "";
station.stderr.on("data", (chunk) => (said += chunk));
station.stdout.on("data", () => {});
let url;
while (!(url = said.match(/instructor station: (http:\/\/\S+)/)?.[1])) await sleep(50);
const base = url.replace(/\/(\?.*)?$/, "");
console.log(`${file}: ${(statSync(file).size / 2 ** 20).toFixed(0)} MiB`);

for (let run = 1; run <= 3; run += 1) {
  let start = process.hrtime.bigint();
  spawnSync("dd", [`if=${file}`, "of=/dev/null", "bs=256K"], { stdio: ["ignore", "ignore", "ignore"] });
  const whole = ms(start);
  start = process.hrtime.bigint();
  const list = await (await fetch(`${base}/api/recordings`)).json();
  const listed = ms(start);
  start = process.hrtime.bigint();
  const summary = await (await fetch(`${base}/api/recordings/${name}`)).json();
  const opened = ms(start);
  const [first, last] = [summary.first_tick, summary.last_tick];
  const pieceTimes = [];
  const rowTimes = [];
  for (let k = 0; k < 20; k += 1) {
    const at = Math.floor(first + ((last - first - 6000) * ((k * 7919) % 20)) / 20);
    start = process.hrtime.bigint();
    await (await fetch(`${base}/api/recordings/${name}/rows?from_tick=${at}&count=600&every=10`)).arrayBuffer();
    pieceTimes.push(ms(start));
    start = process.hrtime.bigint();
    await (await fetch(`${base}/api/recordings/${name}/rows?from_tick=${at + 3333}&count=1`)).arrayBuffer();
    rowTimes.push(ms(start));
  }
  console.log(`run ${run}: dd the whole file ${whole.toFixed(0)} ms; list ${listed.toFixed(1)} ms (${list.length}); summary ${opened.toFixed(0)} ms (${(opened / whole).toFixed(2)}× the dd; ${summary.entry.cycles} cycles, ${summary.marks.length} marks, ${summary.commands.length} commands); a piece of 600 rows of a minute: median ${median(pieceTimes).toFixed(1)} ms; one row: median ${median(rowTimes).toFixed(1)} ms`);
}

const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", args: ["--no-sandbox", "--disable-gpu"] });
for (let run = 1; run <= 3; run += 1) {
  const page = await browser.newPage({ viewport: { width: 1400, height: 1500 } });
  const cdp = await page.context().newCDPSession(page);
  await cdp.send("Performance.enable");
  const heap = async () => {
    await cdp.send("HeapProfiler.collectGarbage");
    const { metrics } = await cdp.send("Performance.getMetrics");
    return metrics.find((m) => m.name === "JSHeapUsedSize").value / 2 ** 20;
  };
  let start = process.hrtime.bigint();
  await page.goto(`${base}/debrief`);
  await page.waitForFunction(() => Number.isFinite(Number(document.getElementById("clock").dataset.tick)), null, { timeout: 120000 });
  const loaded = ms(start);
  const afterLoad = await heap();
  await page.selectOption("#speed", "16");
  await page.click("#play");
  const frames = await page.evaluate(() => new Promise((done) => {
    let count = 0;
    const started = performance.now();
    const gaps = [];
    let before = started;
    const tick = (now) => {
      gaps.push(now - before);
      before = now;
      count += 1;
      if (now - started < 20000) requestAnimationFrame(tick);
      else done({ count, longest: Math.max(...gaps.slice(1)) });
    };
    requestAnimationFrame(tick);
  }));
  await page.click("#play");
  const afterPlay = await heap();
  const seekTimes = [];
  for (let k = 0; k < 10; k += 1) {
    const seconds = ((k * 2741) % 7000) + 60;
    start = process.hrtime.bigint();
    await page.fill("#goto", String(seconds));
    await page.press("#goto", "Enter");
    await page.waitForFunction((s) => Math.abs(Number(document.getElementById("clock").dataset.tick) - 1 - s * 100) < 1, seconds, { timeout: 30000 });
    seekTimes.push(ms(start));
  }
  const afterScrubs = await heap();
  const rss = memory(station.pid);
  console.log(`page ${run}: loaded to its first cycle in ${loaded.toFixed(0)} ms; JS heap ${afterLoad.toFixed(1)} MiB loaded, ${afterPlay.toFixed(1)} MiB after 20 s at 16× (${frames.count} frames, longest gap ${frames.longest.toFixed(0)} ms), ${afterScrubs.toFixed(1)} MiB after 10 scrubs (median ${median(seekTimes).toFixed(0)} ms to the exact cycle); the station process ${rss.VmRSS.toFixed(0)} MiB resident, ${rss.VmHWM.toFixed(0)} MiB at most`);
  await page.close();
}
await browser.close();
station.kill("SIGINT");
