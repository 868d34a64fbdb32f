#!/usr/bin/env python3
"""Checks the workspace layout that docs/ARCHITECTURE.md describes.

1. Crate rules: `navchain-ledger` depends on neither `navchain-consensus` nor `navchain-simnet`,
   `navchain-consensus` does not depend on `navchain-simnet`, and `navchain-node` does not
   depend on `navchain-simnet` (normal dependencies, from `cargo metadata`).
2. No crate has an import cycle between its own top-level modules: an edge `a -> b` is a
   `crate::b` path anywhere in module `a` (its file or directory), outside `#[cfg(test)]`
   blocks and comments (a doc link is not an import); a cycle among those edges is reported
   with its modules.

Run from anywhere: `python3 scripts/check_layout.py`. Exit 0 when the layout holds, 1 with one
line per breach otherwise.
"""

import json
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

FORBIDDEN = {
    "navchain-ledger": {"navchain-consensus", "navchain-simnet"},
    "navchain-consensus": {"navchain-simnet"},
    "navchain-node": {"navchain-simnet"},
}


def crate_rules(packages):
    breaches = []
    for package in packages:
        deps = {d["name"] for d in package["dependencies"] if d.get("kind") is None}
        for bad in FORBIDDEN.get(package["name"], set()) & deps:
            breaches.append(f"crate {package['name']} depends on {bad}")
    return breaches


def strip_tests(text):
    """Drops `#[cfg(test)] mod ... { ... }` blocks (tests may import anything)."""
    out, i = [], 0
    while True:
        j = text.find("#[cfg(test)]", i)
        if j < 0:
            out.append(text[i:])
            return "".join(out)
        out.append(text[i:j])
        k = text.find("{", j)
        if k < 0:
            return "".join(out)
        depth, m = 0, k
        while m < len(text):
            if text[m] == "{":
                depth += 1
            elif text[m] == "}":
                depth -= 1
                if depth == 0:
                    break
            m += 1
        i = m + 1


def strip_comments(text):
    """Drops `//` comments (doc links name modules without importing them)."""
    return "\n".join(line.split("//", 1)[0] for line in text.splitlines())


def module_graph(src):
    """Top-level module name -> set of top-level modules it names through `crate::`."""
    modules = {}
    for entry in sorted(os.listdir(src)):
        path = os.path.join(src, entry)
        if entry.endswith(".rs") and entry not in ("lib.rs", "main.rs"):
            modules[entry[:-3]] = [path]
        elif os.path.isdir(path):
            files = []
            for root, _, names in os.walk(path):
                files += [os.path.join(root, n) for n in names if n.endswith(".rs")]
            if os.path.exists(path + ".rs"):
                files.append(path + ".rs")
            modules[entry] = files
    graph = {}
    for name, files in modules.items():
        edges = set()
        for file in files:
            with open(file, encoding="utf-8") as f:
                text = strip_comments(strip_tests(f.read()))
            for match in re.finditer(r"\bcrate::([a-z_][a-z0-9_]*)", text):
                target = match.group(1)
                if target in modules and target != name:
                    edges.add(target)
            # `use crate::{a, b::c}` groups name several modules at once.
            for group in re.finditer(r"\bcrate::\{([^}]*)\}", text):
                for part in group.group(1).split(","):
                    target = part.strip().split("::")[0]
                    if target in modules and target != name:
                        edges.add(target)
        graph[name] = edges
    return graph


def cycles(graph):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def main():
    metadata = json.loads(
        subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
            cwd=ROOT,
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    )
    packages = metadata["packages"]
    breaches = crate_rules(packages)
    for package in packages:
        src = os.path.join(os.path.dirname(package["manifest_path"]), "src")
        for component in cycles(module_graph(src)):
            breaches.append(
                f"crate {package['name']}: import cycle between modules {', '.join(component)}"
            )
    for line in breaches:
        print(f"check_layout: {line}")
    if breaches:
        return 1
    print(f"check_layout: ok ({len(packages)} crates, crate rules hold, no module import cycles)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
