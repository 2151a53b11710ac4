#!/usr/bin/env python3
"""Checks the include direction of README's layout: a server folder includes the engine and the
folders listed before it (http, store, data, analysis, telemetry, jobs, api, then the service at
server/ and cli/ with main.cc), never one after it; the engine includes only its own headers; and
server/ itself holds only main.cc and the service, every other source being in a layer folder.

Inside the engine the folders of engine/src/ are layers too, in ENGINE_ORDER (core, reservoir,
model, data, sim, analysis, train): a source or public header includes phri/ headers of its own
folder or one before it, never after. A public header engine/include/phri/NAME.h is in the folder
of its NAME.cc (or in HEADER_FOLDERS when it has none).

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
ENGINE_ORDER = ["core", "reservoir", "model", "data", "sim", "analysis", "train"]
ENGINE_RANK = {name: i for i, name in enumerate(ENGINE_ORDER)}
HEADER_FOLDERS = {"tensor.h": "core"}  # header-only parts of the engine


def engine_folders(root):
    """phri/NAME.h -> the engine folder of NAME.cc (or HEADER_FOLDERS' entry)."""
    out = dict(HEADER_FOLDERS)
    src = os.path.join(root, "engine", "src")
    for folder, _, files in os.walk(src):
        for name in files:
            if name.endswith(".cc"):
                part = os.path.relpath(folder, src).replace(os.sep, "/").split("/")[0]
                out[name[: -len(".cc")] + ".h"] = part
    return {"phri/" + header: part for header, part in out.items()}


def engine_layer(rel, folders):
    """The engine folder of engine/src/PART/... or engine/include/phri/NAME.h; None if none."""
    parts = rel.split("/")
    if parts[1] == "src" and len(parts) > 3:
        return parts[2]
    if parts[1] == "include":
        return folders.get("/".join(parts[2:]))
    return None


def check_engine_include(rel, target, folders):
    """A complaint about rel including target (a phri/ header), or None (also when rel itself
    is in no layer: main() says so once)."""
    own = engine_layer(rel, folders)
    if own not in ENGINE_RANK:
        return None
    to = folders.get(target)
    if to not in ENGINE_RANK:
        return f"{rel}: includes {target}, which is in no engine layer"
    if ENGINE_RANK[to] > ENGINE_RANK[own]:
        return f"{rel}: includes {target} ({to}/), a layer above its own ({own}/)"
    return None


def layer(rel):
    """The layer of a file under server/: its folder, "" for server/ itself (main.cc: cli)."""
    parts = rel.split("/")
    if len(parts) == 2:
        return "cli" if parts[1] == "main.cc" else ""
    return parts[1]


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
    wrong = []
    folders = engine_folders(root)
    for top in ("engine", "server"):
        for folder, _, files in os.walk(os.path.join(root, top)):
            for name in sorted(files):
                if not name.endswith((".cc", ".h")):
                    continue
                path = os.path.join(folder, name)
                rel = os.path.relpath(path, root).replace(os.sep, "/")
                if top == "server" and layer(rel) == "" and name not in ROOT_FILES:
                    wrong.append(f"{rel}: belongs in one of the layer folders")
                if top == "engine" and engine_layer(rel, folders) not in ENGINE_RANK:
                    wrong.append(f"{rel}: in no engine layer (a folder of ENGINE_ORDER, or a "
                                 "header with its .cc or in HEADER_FOLDERS)")
                with open(path, encoding="utf-8") as f:
                    targets = INCLUDE.findall(f.read())
                for target in targets:
                    if target.startswith("phri/"):
                        if top == "engine":
                            complaint = check_engine_include(rel, target, folders)
                            if complaint:
                                wrong.append(complaint)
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
