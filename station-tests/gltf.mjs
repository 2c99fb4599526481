// The shipped scene models against the Khronos Group's own glTF-Validator (npm gltf-validator):
// every .gltf and .glb under hw-profiles/scenes/ has no error and no warning, and the
// triangles it counts are the ones `hilbridge map check` reads from the shipped profiles that
// name it (the bridge's reader is the `gltf` crate: two implementations, one answer).
// Usage: node gltf.mjs HILBRIDGE_BINARY
import { execFileSync } from "node:child_process";
import { readdirSync, readFileSync } from "node:fs";
import { join, resolve, dirname } from "node:path";
import { fileURLToPath } from "node:url";
import { validateBytes } from "gltf-validator";

const [binary] = process.argv.slice(2);
const repo = resolve(dirname(fileURLToPath(import.meta.url)), "..");
const folder = join(repo, "hw-profiles/scenes");
const results = [];
function check(name, ok, detail = "") {
  results.push(ok);
  console.log(`test ${name} ... ${ok ? "ok" : `FAILED ${detail}`}`);
}

const checked = execFileSync(resolve(binary), ["map", "check", "hw-profiles/sub300-console.toml"], { cwd: repo, encoding: "utf8" });
const bridgeCount = Number((checked.match(/a scene of 1 model \((\d+) triangles\)/) || [])[1]);
for (const name of readdirSync(folder).filter((n) => /\.(gltf|glb)$/.test(n)).sort()) {
  const report = await validateBytes(new Uint8Array(readFileSync(join(folder, name))), {
    externalResourceFunction: (uri) => Promise.resolve(new Uint8Array(readFileSync(join(folder, decodeURIComponent(uri))))),
  });
  const { numErrors, numWarnings, messages } = report.issues;
  check(`${name}: the Khronos glTF-Validator finds no error and no warning`, numErrors === 0 && numWarnings === 0,
    JSON.stringify(messages.slice(0, 5)));
  if (name === "jacket.gltf") {
    check(`${name}: the validator counts ${report.info.totalTriangleCount} triangles, as the bridge read ${bridgeCount} from sub300-console.toml`,
      report.info.totalTriangleCount === bridgeCount, checked);
  }
}
const failed = results.filter((ok) => !ok).length;
console.log(`test result: ${failed ? "FAILED" : "ok"}. ${results.length - failed} passed; ${failed} failed`);
process.exit(failed ? 1 : 0);
