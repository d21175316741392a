// What the browser tests share: arguments, skip and check, the CLI runner, image comparison, a static
// server for the work folder, Chromium (SwiftShader WebGL2 through playwright-core) and opening an
// exported page. The tolerances and their reasons are in test_export_web.mjs's header.
import { spawnSync } from "node:child_process";
import { createReadStream, existsSync, statSync } from "node:fs";
import { createServer } from "node:http";
import { createRequire } from "node:module";
import path from "node:path";

export const MAD_TOL = 0.015;  // mean |web − ours| per channel, of full scale (measured: ≤ 0.003 demo, ≤ 0.009 donut)
export const IOU_TOL = 0.97;   // silhouettes, pixels further than 40/255 from the background (measured: ≥ 0.985)
export const BG = [0, 255, 0];

// "--name value" pairs of the command line.
export function parseArgs(argv = process.argv) {
  const args = {};
  for (let i = 2; i < argv.length; i += 2) args[argv[i].replace(/^--/, "")] = argv[i + 1];
  return args;
}

// Exits 77 (ctest's SKIP_RETURN_CODE) naming why; with ANAMORPH_REQUIRE_ALL=1 (CI) a skip is a failure:
// a broken install must not pass as a skip.
export function skipper(name) {
  return (why) => {
    if (process.env.ANAMORPH_REQUIRE_ALL === "1") {
      console.log(`${name}: FAIL: ${why} (ANAMORPH_REQUIRE_ALL=1: this test may not skip here)`);
      process.exit(1);
    }
    console.log(`${name}: SKIP: ${why}`);
    process.exit(77);
  };
}

// check(ok, what) prints and records; failures lists what failed.
export function checker() {
  const failures = [];
  const check = (ok, what) => {
    console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
    if (!ok) failures.push(what);
  };
  return { check, failures };
}

// anamorph(argv, { mayFail }) runs the CLI, returning { code, out } (stdout and stderr).
export function cliRunner(bin) {
  return (argv, { mayFail = false } = {}) => {
    const r = spawnSync(bin, argv, { encoding: "utf8" });
    const out = (r.stdout || "") + (r.stderr || "");
    if (!mayFail && r.status !== 0) throw new Error(`anamorph ${argv.join(" ")} failed (${r.status}):\n${out}`);
    return { code: r.status, out };
  };
}

// playwright-core from web/node_modules (skips where it or Spark is absent).
export function playwright(webDir, skip) {
  if (!existsSync(path.join(webDir, "node_modules", "playwright-core")) || !existsSync(path.join(webDir, "node_modules", "@sparkjsdev", "spark")))
    skip(`${webDir}/node_modules is absent (run \`npm ci\` in ${webDir})`);
  return createRequire(path.join(webDir, "package.json"))("playwright-core");
}

// Headless Chromium with SwiftShader's WebGL2 (skips where it cannot start).
export async function launchChromium(chromium, skip) {
  try {
    return await chromium.launch({
      executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
      args: ["--use-angle=swiftshader", "--use-gl=angle", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist", "--no-sandbox"],
    });
  } catch (e) {
    return skip(`Chromium cannot start: ${e.message.split("\n")[0]}`);
  }
}

// ---- images: a pixel is covered when it is further than 40/255 from the background in some channel.
const covered = (img, i, bg) => Math.max(...[0, 1, 2].map((k) => Math.abs(img.rgb[3 * i + k] - bg[k]))) > 40;
export function compare(a, b, bg = BG) {
  if (a.width !== b.width || a.height !== b.height) throw new Error(`image sizes differ: ${a.width}x${a.height} vs ${b.width}x${b.height}`);
  let sum = 0, inter = 0, uni = 0;
  const n = a.width * a.height;
  for (let i = 0; i < 3 * n; ++i) sum += Math.abs(a.rgb[i] - b.rgb[i]);
  for (let i = 0; i < n; ++i) {
    const ca = covered(a, i, bg), cb = covered(b, i, bg);
    inter += ca && cb;
    uni += ca || cb;
  }
  return { mad: sum / (3 * n * 255), iou: uni ? inter / uni : 1, xor: uni ? (uni - inter) / uni : 0 };
}
export const fmt = (m) => `MAD ${m.mad.toFixed(4)}, IoU ${m.iou.toFixed(3)}`;

// ---- a static server for the work folder, on the loopback address
export function serve(root) {
  const types = { ".glb": "model/gltf-binary", ".html": "text/html", ".js": "text/javascript", ".json": "application/json", ".glsl": "text/plain", ".png": "image/png" };
  const server = createServer((req, res) => {
    const rel = decodeURIComponent(new URL(req.url, "http://x").pathname);
    const file = path.join(root, path.normalize(rel));
    if (!file.startsWith(root) || !existsSync(file) || !statSync(file).isFile()) {
      res.writeHead(404);
      res.end();
      return;
    }
    res.writeHead(200, { "Content-Type": types[path.extname(file)] || "application/octet-stream", "Content-Length": statSync(file).size });
    createReadStream(file).pipe(res);
  });
  return new Promise((resolve) => server.listen(0, "127.0.0.1", () => resolve(server)));
}

// Opens an exported page at size × size and waits until it is ready (throws with its console on error).
export async function openPage(browser, url, size) {
  const page = await browser.newPage({ viewport: { width: size, height: size } });
  // Software WebGL (SwiftShader) on a busy machine can take longer than Playwright's 30 s default for a
  // screenshot of a large capture; what is checked is the image, not the time.
  page.setDefaultTimeout(180000);
  const logs = [];
  page.on("console", (m) => logs.push(`${m.type()}: ${m.text()}`));
  page.on("pageerror", (e) => logs.push(`pageerror: ${e.message}`));
  await page.goto(url);
  try {
    await page.waitForFunction(() => window.anamorph && (window.anamorph.ready || window.anamorph.error), null, { timeout: 180000 });
  } catch (e) {
    throw new Error(`${url} did not become ready: ${e.message}\n${logs.join("\n")}`);
  }
  const err = await page.evaluate(() => window.anamorph.error);
  if (err) throw new Error(`${url}: ${err}\n${logs.join("\n")}`);
  return page;
}

// Runs a browser test: Chromium up (or the skip), run(browser), Chromium down, then the verdict from
// failures (checker()'s) or an uncaught error, as the process's exit code.
export function runBrowserTest(name, chromium, skip, failures, run) {
  const main = async () => {
    const browser = await launchChromium(chromium, skip);
    try {
      await run(browser);
    } finally {
      await browser.close();
    }
    if (failures.length) {
      console.log(`${name}: ${failures.length} check(s) failed`);
      process.exit(1);
    }
    console.log(`${name}: all checks passed`);
  };
  main().catch((e) => {
    console.error(`${name}: error: ${e.stack || e}`);
    process.exit(1);
  });
}
