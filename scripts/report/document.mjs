// The report as a list of blocks, rendered twice: Markdown (report.md, figures as linked SVG
// files) and one self-contained HTML page (report.html, figures inlined).
// Blocks: {h, level}, {p}, {list: [...]}, {code}, {table: {head, rows}}, {figure: {file, svg, caption}}.
// Table cells are strings or {text, bold}. Text may hold `code` and **bold** spans. A table row
// is an array of cells or {cells, kind}: kind 'reference' rows (the trivial predictors under the
// model rows) are set apart, and a {label, kind: 'divider'} row heads them.
import { escapeXml } from './svg.mjs';

const cellText = (c) => (typeof c === 'object' && c !== null ? c.text : String(c));
const cellBold = (c) => typeof c === 'object' && c !== null && c.bold;

const rowCells = (r) => (Array.isArray(r) ? r : r.cells);
const rowKind = (r) => (Array.isArray(r) ? null : r.kind);

function markdownTable({ head, rows }) {
  const line = (cells) => `| ${cells.join(' | ')} |`;
  const cell = (c) => (cellBold(c) ? `**${cellText(c)}**` : cellText(c)).replace(/\|/g, '\\|');
  const row = (r) => {
    if (rowKind(r) === 'divider') return line([`*${r.label}*`, ...head.slice(1).map(() => '')]);
    const cells = rowCells(r).map(cell);
    if (rowKind(r) === 'reference' && cells[0]) cells[0] = `*${cells[0]}*`;
    return line(cells);
  };
  return [line(head.map(cell)), line(head.map((_, i) => (i === 0 ? '---' : '---:'))), ...rows.map(row)].join('\n');
}

export function renderMarkdown(title, blocks) {
  const out = [`# ${title}`];
  for (const b of blocks) {
    if (b.h) out.push(`${'#'.repeat(b.level || 2)} ${b.h}`);
    else if (b.p) out.push(b.p);
    else if (b.list) out.push(b.list.map((item) => `- ${item}`).join('\n'));
    else if (b.code) out.push('```\n' + b.code + '\n```');
    else if (b.table) out.push(markdownTable(b.table));
    else if (b.figure) out.push(`![${b.figure.caption}](${b.figure.file})\n\n*${b.figure.caption}*`);
  }
  return out.join('\n\n') + '\n';
}

// Escapes text, then turns `code` and **bold** spans into elements.
function inline(s) {
  return escapeXml(s)
    .replace(/`([^`]+)`/g, '<code>$1</code>')
    .replace(/\*\*([^*]+)\*\*/g, '<b>$1</b>');
}

function htmlTable({ head, rows }) {
  const cell = (tag, c, i) => {
    const body = inline(cellText(c));
    return `<${tag}${i > 0 ? ' class="num"' : ''}>${cellBold(c) ? `<b>${body}</b>` : body}</${tag}>`;
  };
  const tr = (tag, cells, kind) => `<tr${kind ? ` class="${kind}"` : ''}>${cells.map((c, i) => cell(tag, c, i)).join('')}</tr>`;
  const row = (r) => (rowKind(r) === 'divider'
    ? `<tr class="divider"><td colspan="${head.length}">${inline(r.label)}</td></tr>`
    : tr('td', rowCells(r), rowKind(r)));
  return `<table><thead>${tr('th', head)}</thead><tbody>${rows.map(row).join('')}</tbody></table>`;
}

const STYLE = `body{font-family:sans-serif;max-width:1300px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:13px}th,td{border:1px solid #ccc;padding:3px 7px}
th{background:#f3f3f3}td.num,th.num{text-align:right;font-variant-numeric:tabular-nums}
tr.divider td{border-top:3px double #888;background:#eee;color:#555;font-style:italic}
tr.reference td{background:#f7f7f7;color:#666;font-style:italic}
figure{margin:1.5em 0}figcaption{font-size:13px;color:#444;max-width:900px}svg{max-width:100%;height:auto}
code,pre{background:#f6f6f6}pre{padding:.6em;overflow-x:auto}`;

export function renderHtml(title, blocks) {
  const body = blocks.map((b) => {
    if (b.h) return `<h${b.level || 2}>${inline(b.h)}</h${b.level || 2}>`;
    if (b.p) return `<p>${inline(b.p)}</p>`;
    if (b.list) return `<ul>${b.list.map((item) => `<li>${inline(item)}</li>`).join('')}</ul>`;
    if (b.code) return `<pre>${escapeXml(b.code)}</pre>`;
    if (b.table) return htmlTable(b.table);
    if (b.figure) return `<figure>${b.figure.svg}<figcaption>${inline(b.figure.caption)}</figcaption></figure>`;
    return '';
  });
  return `<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>${escapeXml(title)}</title>
<style>${STYLE}</style></head>
<body><h1>${escapeXml(title)}</h1>
${body.join('\n')}
</body></html>
`;
}
