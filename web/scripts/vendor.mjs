// Copies the Plotly bundle from node_modules into web/vendor/, the folder the dashboard loads
// it from, so that the served pages need no CDN and work offline.
import { copyFileSync, mkdirSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const web = join(dirname(fileURLToPath(import.meta.url)), "..");
const from = join(web, "node_modules", "plotly.js-dist-min", "plotly.min.js");
const to = join(web, "vendor", "plotly.min.js");
mkdirSync(dirname(to), { recursive: true });
copyFileSync(from, to);
console.log(`vendored ${to}`);
