#!/usr/bin/env python3
"""Checks the include direction of README's layout: a server folder includes the engine and the
folders listed before it (http, store, data, analysis, telemetry, jobs, api, then the service at
server/ and cli/ with main.cc), never one after it; the engine includes only its own headers; and
server/ itself holds only main.cc and the service, every other source being in a layer folder.

Usage: scripts/check-layers.py [ROOT]   (default: the repository); exits 1 naming each include
that runs the wrong way.
"""
import os
import re
import sys

ORDER = ["http", "store", "data", "analysis", "telemetry", "jobs", "api", "", "cli"]  # "": server/
RANK = {name: i for i, name in enumerate(ORDER)}
ROOT_FILES = {"main.cc", "service.h", "service.cc"}  # all that server/ itself holds
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def layer(rel):
    """The layer of a file under server/: its folder, "" for server/ itself (main.cc: cli)."""
    parts = rel.split("/")
    if len(parts) == 2:
        return "cli" if parts[1] == "main.cc" else ""
    return parts[1]


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
    wrong = []
    for top in ("engine", "server"):
        for folder, _, files in os.walk(os.path.join(root, top)):
            for name in sorted(files):
                if not name.endswith((".cc", ".h")):
                    continue
                path = os.path.join(folder, name)
                rel = os.path.relpath(path, root).replace(os.sep, "/")
                if top == "server" and layer(rel) == "" and name not in ROOT_FILES:
                    wrong.append(f"{rel}: belongs in one of the layer folders")
                with open(path, encoding="utf-8") as f:
                    targets = INCLUDE.findall(f.read())
                for target in targets:
                    if target.startswith("phri/"):
                        continue  # the engine's face, below every server layer
                    if top == "engine":
                        wrong.append(f"{rel}: the engine includes {target}")
                        continue
                    if rel.split("/")[1] not in RANK and len(rel.split("/")) > 2:
                        wrong.append(f"{rel}: {rel.split('/')[1]}/ is in no layer")
                        continue
                    to = target.split("/")[0] if "/" in target else ""
                    if to not in RANK:
                        wrong.append(f"{rel}: includes {target}, which is in no layer")
                    elif RANK[to] > RANK[layer(rel)]:
                        wrong.append(f"{rel}: includes {target}, a layer above its own")
    for line in wrong:
        print(line)
    return 1 if wrong else 0


if __name__ == "__main__":
    sys.exit(main())
