#!/usr/bin/env python3
"""Structure checks that `make test` runs over every crate's sources:

- no import cycle between modules: an edge a -> b is any `crate::`, `super::` or `self::` path in
  a's code (tests excluded) that names b; edges between a module and its own ancestors or
  descendants are the module tree, not imports, and are left out. Every edge is then lifted to
  the two sibling modules under the deepest common ancestor, so that `recipe::asc_cdl` ->
  `formats::clf` -> `formats::strip` -> `recipe` is the cycle `recipe` <-> `formats`;
- no function over MAX_LINES lines outside tests (a file's `#[cfg(test)]` module and `tests/`).

It parses text, not Rust: a path written inside a string or a comment counts too.
"""

import os
import re
import sys

MAX_LINES = 120
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SOURCES = ["lut-tools/src", "renderer/src", "server/src", "server/benches", "renderer/benches"]
FN = re.compile(r"^(\s*)(pub(\([a-z]+\))? )?(async )?(unsafe )?(const )?(extern \"C\" )?fn \w+")
PATH = re.compile(r"\b((?:crate|super|self)(?:::\w+)+)")
GROUP = re.compile(r"use\s+((?:crate|super|self)(?:::\w+)*)::\{([^}]*)\}", re.S)


def without_tests(text):
    """The code before the file's test module (kept last in a file, by convention here)."""
    return re.split(r"^\s*#\[cfg\(test\)\]\s*$", text, maxsplit=1, flags=re.M)[0]


def modules(src):
    """Module path (tuple) -> source text, for one crate's `src`; binaries are left out."""
    out = {}
    for root, _, files in os.walk(src):
        for name in files:
            if not name.endswith(".rs"):
                continue
            path = os.path.join(root, name)
            parts = os.path.relpath(path, src)[:-3].split(os.sep)
            if parts[-1] in ("mod", "lib", "main"):
                parts = parts[:-1]
            if parts and parts[0] == "bin":
                continue
            with open(path, encoding="utf-8") as f:
                out[tuple(parts)] = without_tests(f.read())
    return out


def resolve(mods, current, path):
    parts = path.split("::")
    if parts[0] == "crate":
        base, parts = [], parts[1:]
    elif parts[0] == "super":
        base = list(current)
        while parts and parts[0] == "super":
            base, parts = base[:-1], parts[1:]
    else:
        base, parts = list(current), parts[1:]
    full = base + parts
    for k in range(len(full), -1, -1):
        if tuple(full[:k]) in mods:
            return tuple(full[:k])
    return None


def related(a, b):
    return a == b[: len(a)] or b == a[: len(b)]


def cycles(src):
    mods = modules(src)
    graph = {}
    for module, text in mods.items():
        paths = PATH.findall(text)
        for prefix, items in GROUP.findall(text):
            for item in items.split(","):
                item = item.strip().split(" ")[0].split("::")[0]
                if item and item != "self":
                    paths.append(f"{prefix}::{item}")
        for path in paths:
            target = resolve(mods, module, path)
            if target is None or related(module, target):
                continue
            k = 0
            while module[k] == target[k]:
                k += 1
            a, b = module[: k + 1], target[: k + 1]
            graph.setdefault(a, set()).add(b)
            graph.setdefault(b, set())
    return strongly_connected(graph)


def strongly_connected(graph):
    index, low, stack, on, found = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append("::".join(w))
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(10_000)
    for v in graph:
        if v not in index:
            visit(v)
    return found


def long_functions(src):
    found = []
    for root, _, files in os.walk(src):
        for name in files:
            if not name.endswith(".rs"):
                continue
            path = os.path.join(root, name)
            with open(path, encoding="utf-8") as f:
                lines = without_tests(f.read()).split("\n")
            for i, line in enumerate(lines):
                m = FN.match(line)
                if not m or line.rstrip().endswith(";"):
                    continue
                close = m.group(1) + "}"
                end = next((j for j in range(i + 1, len(lines)) if lines[j] == close), None)
                if end is not None and end - i + 1 > MAX_LINES:
                    rel = os.path.relpath(path, ROOT)
                    found.append(f"{rel}:{i + 1}: {line.strip()[:70]} is {end - i + 1} lines")
    return found


def main():
    problems = []
    for src in SOURCES:
        path = os.path.join(ROOT, src)
        if not os.path.isdir(path):
            continue
        for component in cycles(path):
            problems.append(f"{src}: import cycle between {' <-> '.join(component)}")
        problems += long_functions(path)
    for p in problems:
        print(p, file=sys.stderr)
    if problems:
        print(f"structure: {len(problems)} problem(s); functions may have at most {MAX_LINES} lines", file=sys.stderr)
        return 1
    print(f"structure: no import cycles, no function over {MAX_LINES} lines in {', '.join(SOURCES)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
