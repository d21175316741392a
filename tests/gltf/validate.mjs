// Validates glTF 2.0 files (.glb, or .gltf with its .bin and images beside it) with the Khronos glTF
// Validator (npm `gltf-validator`, pinned in web/package.json as a devDependency).
//
//   node validate.mjs [--web WEB_DIR] FILE...
//
// Prints every issue the validator reports (errors, warnings, infos, hints) with its code and JSON
// pointer, and a summary line per file. Exit 0: no file has an error; 1: an error in some file, or a
// file that cannot be read; 77 (ctest's SKIP_RETURN_CODE): WEB_DIR/node_modules/gltf-validator is
// absent (`npm ci` in web/ installs it). WEB_DIR defaults to ../../web from this script.
import { readFile } from "node:fs/promises";
import { existsSync } from "node:fs";
import { createRequire } from "node:module";
import path from "node:path";
import { fileURLToPath } from "node:url";

const SEVERITY = ["error", "warning", "info", "hint"];

export function loadValidator(webDir) {
  const pkg = path.join(webDir, "node_modules", "gltf-validator");
  if (!existsSync(path.join(pkg, "package.json"))) return null;
  return createRequire(path.join(webDir, "package.json"))("gltf-validator");
}

// The validator's report for one file, external resources (buffers, images) read beside it.
export async function validateFile(validator, file) {
  const bytes = new Uint8Array(await readFile(file));
  return validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: async (uri) =>
      new Uint8Array(await readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)))),
  });
}

export function formatReport(file, report) {
  const lines = [];
  for (const m of report.issues.messages)
    lines.push(`${file}: ${SEVERITY[m.severity] ?? m.severity}: ${m.code}: ${m.message}` +
               (m.pointer ? ` (at ${m.pointer})` : m.offset !== undefined ? ` (at byte ${m.offset})` : ""));
  const i = report.issues;
  lines.push(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints` +
             ` (gltf-validator ${report.validatorVersion})`);
  return lines.join("\n");
}

async function main(argv) {
  let webDir = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..", "..", "web");
  const files = [];
  for (let i = 0; i < argv.length; ++i) {
    if (argv[i] === "--web") webDir = path.resolve(argv[++i]);
    else files.push(argv[i]);
  }
  if (files.length === 0) {
    console.error("usage: node validate.mjs [--web WEB_DIR] FILE...");
    return 1;
  }
  const validator = loadValidator(webDir);
  if (!validator) {
    console.log(`validate: SKIP: ${webDir}/node_modules/gltf-validator is absent (run \`npm ci\` in ${webDir})`);
    return 77;
  }
  let failed = false;
  for (const file of files) {
    try {
      const report = await validateFile(validator, file);
      console.log(formatReport(file, report));
      if (report.issues.numErrors > 0) failed = true;
    } catch (e) {
      console.log(`${file}: error: cannot validate: ${e?.message ?? e}`);
      failed = true;
    }
  }
  return failed ? 1 : 0;
}

if (process.argv[1] && path.resolve(process.argv[1]) === fileURLToPath(import.meta.url))
  process.exit(await main(process.argv.slice(2)));
