#!/usr/bin/env python3
"""Checks that the documentation names only files that exist: README.md, docs/*.md and every
README.md below docs/.

- Markdown links and images, inline (`[text](target)`) or by reference (`[label]: target`):
  a relative target must exist, resolved from the page's folder (from the repository's root
  when it starts with /); a target `page.md#anchor` must also have that heading (GitHub's
  anchor of it) or an `<a id>`/`<a name>` of that name. URLs (`scheme:`) and anchor-only links
  (`#...`) are not checked.
- Paths in backticks: a code span that starts with a folder or file of the repository's top
  level (`engine/src/train/trainer.cc`, `scripts/run.sh`, `.ci/run`), with ./ or ../, or with
  a folder beside the page (`perf-runs/...` in docs/) must exist; a bare file name with a
  source extension (`.cc`, `.h`, `.py`, `.mjs`, `.sh`, `.md`, ...) must be the name of some file
  of the repository. Not paths, and not checked: spans with spaces, globs (`*`, `?`, `[`),
  placeholders (`<id>`, `{id}`, `$VAR`), `=`, `:` or `…`; routes and system paths (a leading /);
  names and paths of the data folder's and reports' files (`manifest.json`, `phri.db`,
  `jobs/`), whose first folder is not one of the repository's; and paths under what .gitignore
  leaves out of the repository (`build*/`, `web/vendor/`).
Fenced code blocks are skipped: they hold commands and output, not references.

Usage: tests/scripts/check_links.py [ROOT]   (default: the repository); prints each broken
reference as FILE:LINE: ... and exits 1 when there is one.
"""
import fnmatch
import glob
import os
import re
import sys

SOURCE_EXTS = {
    ".c", ".cc", ".cpp", ".h", ".hpp", ".py", ".mjs", ".js", ".sh", ".sql", ".md", ".html",
    ".css", ".cmake", ".txt", ".yaml", ".yml",
}
FENCE = re.compile(r"^\s*(`{3,}|~{3,})")
INLINE_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\[\]]*\])*\]\(\s*<?([^)\s>]*)>?(?:\s+[\"'(][^)]*)?\)")
REF_DEF = re.compile(r"^ {0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+(?:\"[^\"]*\"|'[^']*'|\([^)]*\)))?\s*$")
HTML_REF = re.compile(r"<(?:a|img)\s[^>]*?(?:href|src)=\"([^\"]+)\"", re.I)
CODE_SPAN = re.compile(r"(`+)(?!`)(.+?)(?<!`)\1(?!`)", re.S)
HEADING = re.compile(r"^ {0,3}#{1,6}\s+(.*?)\s*#*\s*$")
HTML_ANCHOR = re.compile(r"<a\s[^>]*?(?:id|name)=\"([^\"]+)\"", re.I)
NOT_A_PATH = re.compile(r"[\s*?\[\]<>{}$=:…|\\@#%&,;!^\"'()]")
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def pages(root):
    found = {os.path.join(root, "README.md")}
    found.update(glob.glob(os.path.join(root, "docs", "*.md")))
    found.update(glob.glob(os.path.join(root, "docs", "**", "README.md"), recursive=True))
    return sorted(p for p in found if os.path.isfile(p))


def ignored_patterns(root):
    """.gitignore's folder patterns: rooted ones (/build*/) and names anywhere (node_modules/)."""
    rooted, anywhere = [], []
    try:
        with open(os.path.join(root, ".gitignore"), encoding="utf-8") as f:
            lines = f.read().splitlines()
    except OSError:
        lines = []
    for line in lines:
        line = line.strip()
        if not line or line.startswith(("#", "!")) or not line.endswith("/"):
            continue
        if line.startswith("/"):
            rooted.append(line.strip("/"))
        else:
            anywhere.append(line.strip("/"))
    return rooted, anywhere


class Repo:
    def __init__(self, root):
        self.root = os.path.abspath(root)
        self.rooted, self.anywhere = ignored_patterns(self.root)
        self.top = {name for name in os.listdir(self.root)
                    if name != ".git" and not self.ignored(name)}
        self._names = None
        self._anchors = {}

    def ignored(self, rel):
        parts = rel.replace(os.sep, "/").strip("/").split("/")
        if any(fnmatch.fnmatch(p, a) for p in parts for a in self.anywhere):
            return True
        for pattern in self.rooted:
            depth = pattern.count("/") + 1
            if len(parts) >= depth and fnmatch.fnmatch("/".join(parts[:depth]), pattern):
                return True
        return False

    def names(self):
        """The name of every file and folder of the repository (for bare file names)."""
        if self._names is None:
            self._names = set()
            for folder, dirs, files in os.walk(self.root):
                rel = os.path.relpath(folder, self.root)
                dirs[:] = [d for d in dirs if d != ".git"
                           and not self.ignored(os.path.join(rel, d) if rel != "." else d)]
                self._names.update(files)
                self._names.update(dirs)
        return self._names

    def anchors(self, path):
        if path not in self._anchors:
            found, seen = set(), {}
            with open(path, encoding="utf-8") as f:
                for line in prose_lines(f.read()):
                    found.update(HTML_ANCHOR.findall(line))
                    m = HEADING.match(line)
                    if not m:
                        continue
                    slug = github_slug(m.group(1))
                    n = seen.get(slug, 0)
                    seen[slug] = n + 1
                    found.add(slug if n == 0 else f"{slug}-{n}")
            self._anchors[path] = found
        return self._anchors[path]


def github_slug(heading):
    """GitHub's anchor of a heading: its text, lower case, without punctuation, spaces as -."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text only
    text = re.sub(r"<[^>]+>", "", text).replace("`", "")
    text = re.sub(r"[^\w\- ]", "", text.lower())
    return text.replace(" ", "-")


def prose_lines(text):
    """The page's lines with those of fenced code blocks blanked (line numbers kept)."""
    out, fence = [], None
    for line in text.split("\n"):
        m = FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)
            out.append("")
        elif fence is not None:
            if m and m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence) \
                    and not line.strip()[len(m.group(1)):].strip():
                fence = None
            out.append("")
        else:
            out.append(line)
    return out


def check_link(repo, page, target):
    if not target or target.startswith("#") or SCHEME.match(target):
        return None
    path, _, anchor = target.partition("#")
    path = path.split("?")[0]
    base = repo.root if path.startswith("/") else os.path.dirname(page)
    full = os.path.normpath(os.path.join(base, path.lstrip("/")))
    if not os.path.exists(full):
        return f"link target {target} does not exist"
    if anchor and os.path.isfile(full) and full.endswith(".md") \
            and anchor not in repo.anchors(full):
        return f"link target {target}: {os.path.relpath(full, repo.root)} has no heading #{anchor}"
    return None


def check_code_span(repo, page, span):
    s = span.strip()
    if not s or NOT_A_PATH.search(s) or s.startswith("/"):
        return None
    here = os.path.dirname(page)
    if "/" in s:
        first = s.split("/")[0]
        if first in (".", ".."):
            full = os.path.normpath(os.path.join(here, s))
        elif first in repo.top:
            if repo.ignored(s):
                return None
            full = os.path.join(repo.root, s)
        elif here != repo.root and os.path.isdir(os.path.join(here, first)):
            full = os.path.join(here, s)
        else:
            return None  # a data folder's or report's path, a MIME type, ...
        if not os.path.exists(full):
            return f"`{s}` does not exist"
        return None
    if os.path.splitext(s)[1] in SOURCE_EXTS and s not in repo.names():
        return f"`{s}` names no file of the repository"
    return None


def check_page(repo, page):
    problems = []
    with open(page, encoding="utf-8") as f:
        lines = prose_lines(f.read())
    text = "\n".join(lines)
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line) + 1)

    def line_of(offset):
        lo, hi = 0, len(starts) - 1
        while lo < hi - 1:
            mid = (lo + hi) // 2
            if starts[mid] <= offset:
                lo = mid
            else:
                hi = mid
        return lo + 1

    spans = [(m.start(), m.end(), m.group(2)) for m in CODE_SPAN.finditer(text)]
    for start, _, span in spans:
        problem = check_code_span(repo, page, span)
        if problem:
            problems.append((line_of(start), problem))
    # Links outside code spans: blank the spans, keeping offsets.
    prose = list(text)
    for start, end, _ in spans:
        prose[start:end] = " " * (end - start)
    prose = "".join(prose)
    targets = [(m.start(), m.group(1)) for m in INLINE_LINK.finditer(prose)]
    targets += [(m.start(), m.group(1)) for m in HTML_REF.finditer(prose)]
    offset, previous = 0, ""
    for line in prose.split("\n"):
        m = REF_DEF.match(line)
        if m and not previous.strip():  # a definition cannot interrupt a paragraph
            targets.append((offset, m.group(1)))
        offset += len(line) + 1
        previous = line
    for start, target in sorted(targets):
        problem = check_link(repo, page, target)
        if problem:
            problems.append((line_of(start), problem))
    rel = os.path.relpath(page, repo.root)
    return [f"{rel}:{line}: {problem}" for line, problem in sorted(problems)]


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "..")
    repo = Repo(root)
    broken = []
    for page in pages(repo.root):
        broken.extend(check_page(repo, page))
    for line in broken:
        print(line)
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
