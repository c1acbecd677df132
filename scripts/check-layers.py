#!/usr/bin/env python3
"""Checks that the library's top-level modules form a DAG, and prints them by layer.

Usage: scripts/check-layers.py [--root DIR] [--edges A B] [--quiet]

Reads the Rust sources of the library (DIR/src, default: the repository of this script),
skipping `main.rs` and `cli/` (the binary, which may use everything). A module A depends
on a module B when code of A names `crate::B` (in a `use` tree, nested groups included, or
inline in an expression), or reaches it through `super::`. Comments, string literals and
code under `#[cfg(test)]` (test modules, test-only files and items) do not count: the
graph is that of the library itself. Test code is checked separately: its extra edges are
listed, and a cycle they would close fails the check too, so a test does not import a
higher module than the code it tests (fixtures belong low, see `metrics::gws::random`).

Prints the layers, a topological order: layer 0 imports no other module, layer n imports
only modules of lower layers, at least one of layer n - 1. Exits 1, naming every edge of
each cycle and the files that make it, when the modules do not form a DAG.

Also looks for cycles among the files of each folder, the binary's `cli/` included (a file
`a.rs` that names a sibling `b` through `super::b`, `crate::folder::b` or an item that
`mod.rs` re-exports from `b`; `mod.rs` itself, the folder's root, is not a node). Such a
cycle fails the check too, except in the folders of `KNOWN_FOLDER_CYCLES`, where it is a
warning: the cycles issue 30 left for later work.

`--edges A B` lists the files that make the edge A -> B (library code, then test code).
Python standard library only.
"""

import argparse
import os
import re
import sys
from collections import defaultdict

BINARY = {"main.rs", "cli"}

# Folders whose files still import each other (issue 30): log/{proto,proto_inputs} is left
# for the log's one `.proto` schema, scenario/{..., run} for the split of `run.rs`. A
# cycle there is a warning; a cycle in any other folder fails the check.
KNOWN_FOLDER_CYCLES = {"log", "scenario"}


# --- lexing -----------------------------------------------------------------------------

def strip_comments_and_strings(text):
    """The text with comments removed and string/char literals emptied (newlines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if text.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif text.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    if text[i] == "\n":
                        out.append("\n")
                    i += 1
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]) and not _ident_before(text, i):
            m = re.match(r'r(#*)"', text[i:])
            end = text.find('"' + m.group(1), i + len(m.group(0)))
            end = n if end < 0 else end + 1 + len(m.group(1))
            out.append('""' + "\n" * text.count("\n", i, end))
            i = end
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append('""' + "\n" * text.count("\n", i, j))
            i = j + 1
        elif c == "'":
            # A char literal ('a', '\n', '\u{..}') or a lifetime ('a).
            m = re.match(r"'(\\.[^']*|[^'\\])'", text[i:])
            if m:
                out.append("' '")
                i += len(m.group(0))
            else:
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def _ident_before(text, i):
    return i > 0 and (text[i - 1].isalnum() or text[i - 1] == "_")


def matching_brace(text, i):
    """Index just past the `}` that closes the `{` at `i`."""
    depth = 0
    for j in range(i, len(text)):
        if text[j] == "{":
            depth += 1
        elif text[j] == "}":
            depth -= 1
            if depth == 0:
                return j + 1
    return len(text)


CFG_TEST = re.compile(r"#\[cfg\((?:test|all\(test[^\]]*\))\)\]")


def split_test_code(code):
    """(library code, test code): items under `#[cfg(test)]` go to the second."""
    lib, test = [], []
    pos = 0
    for m in CFG_TEST.finditer(code):
        if m.start() < pos:
            continue
        lib.append(code[pos:m.start()])
        # The item: up to its `;` or through its braced body, whichever comes first.
        j = m.end()
        while j < len(code) and code[j] not in "{;":
            j += 1
        end = j + 1 if j < len(code) and code[j] == ";" else matching_brace(code, j)
        test.append(code[m.start():end])
        pos = end
    lib.append(code[pos:])
    return "".join(lib), "".join(test)


# --- paths ------------------------------------------------------------------------------

def expand_use_tree(tree):
    """Full paths of a `use` tree: `a::{b, c::{d, e as f}}` -> a::b, a::c::d, a::c::e."""
    tree = re.sub(r"\s+as\s+\w+", "", tree)
    tree = re.sub(r"\s+", "", tree)
    paths = []

    def walk(prefix, s):
        # s is a comma-separated list at one level.
        depth, start = 0, 0
        parts = []
        for k, ch in enumerate(s):
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            elif ch == "," and depth == 0:
                parts.append(s[start:k])
                start = k + 1
        parts.append(s[start:])
        for p in parts:
            if not p:
                continue
            b = p.find("{")
            if b >= 0:
                head = p[:b].rstrip(":")
                walk(prefix + [x for x in head.split("::") if x], p[b + 1:p.rfind("}")])
            else:
                paths.append(prefix + [x for x in p.split("::") if x])

    walk([], tree)
    return [p for p in paths if p]


USE = re.compile(r"\buse\s+([^;]*);")
INLINE = re.compile(r"(?<![\w:])((?:crate|super|self)(?:::\w+)+)")


def paths_of(code):
    """Every path that starts with crate, super or self: from `use` trees and inline."""
    out = []
    for m in USE.finditer(code):
        out += [p for p in expand_use_tree(m.group(1)) if p[0] in ("crate", "super", "self")]
    rest = USE.sub(";", code)
    for m in INLINE.finditer(rest):
        out.append(m.group(1).split("::"))
    return out


def resolve(module, path):
    """The absolute path (from the crate root) of `path` used in `module` (a list)."""
    if path[0] == "crate":
        return path[1:]
    cur = list(module)
    i = 0
    while i < len(path) and path[i] in ("super", "self"):
        if path[i] == "super":
            cur = cur[:-1]
        i += 1
    return cur + path[i:]


# --- the crate's files ------------------------------------------------------------------

def module_of(src, file):
    rel = os.path.relpath(file, src)[:-3].split(os.sep)
    if rel[-1] in ("mod", "lib", "main"):
        rel = rel[:-1]
    return rel


def test_only_files(src):
    """Files declared as `#[cfg(test)] mod x;`."""
    out = set()
    for root, _, files in os.walk(src):
        for f in files:
            if not f.endswith(".rs"):
                continue
            path = os.path.join(root, f)
            code = strip_comments_and_strings(open(path, encoding="utf-8").read())
            here = os.path.dirname(path) if f in ("mod.rs", "lib.rs") else path[:-3]
            for m in re.finditer(CFG_TEST.pattern + r"\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+(\w+)\s*;", code):
                name = m.group(1)
                for cand in (os.path.join(here, name + ".rs"), os.path.join(here, name, "mod.rs")):
                    if os.path.exists(cand):
                        out.add(os.path.normpath(cand))
    return out


def read_crate(src, binary=False):
    """{file: (module path, library code, test code)} for the library's files (and the
    binary's, `main.rs` and `cli/`, with `binary`)."""
    tests = test_only_files(src)
    out = {}
    for root, dirs, files in os.walk(src):
        dirs[:] = sorted(d for d in dirs if binary or not (root == src and d in BINARY))
        for f in sorted(files):
            if not f.endswith(".rs") or (not binary and root == src and f in BINARY):
                continue
            path = os.path.normpath(os.path.join(root, f))
            code = strip_comments_and_strings(open(path, encoding="utf-8").read())
            lib, test = split_test_code(code)
            if path in tests:
                lib, test = "", code
            out[path] = (module_of(src, path), lib, test)
    return out


# --- graphs -----------------------------------------------------------------------------

def sccs(nodes, edges):
    """Strongly connected components (Tarjan, iterative), each a sorted list."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]
    for root in sorted(nodes):
        if root in index:
            continue
        work = [(root, iter(sorted(edges.get(root, ()))))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                out.append(sorted(comp))
    return out


def layers(nodes, edges):
    """{node: layer} of a DAG: 0 without dependencies, else 1 + the highest dependency's."""
    layer = {}

    def of(v, seen=()):
        if v not in layer:
            deps = [w for w in edges.get(v, ()) if w != v]
            layer[v] = 1 + max((of(w) for w in deps), default=-1)
        return layer[v]

    for v in nodes:
        of(v)
    return layer


def module_graph(crate, top):
    """(library edges, test-only edges): {(a, b): set of files}."""
    lib_edges, test_edges = defaultdict(set), defaultdict(set)
    for file, (module, lib, test) in crate.items():
        if not module:
            continue
        a = module[0]
        for code, edges in ((lib, lib_edges), (test, test_edges)):
            for p in paths_of(code):
                full = resolve(module, p)
                if full and full[0] in top and full[0] != a:
                    edges[(a, full[0])].add(file)
    for e in list(test_edges):
        if e in lib_edges:
            del test_edges[e]
    return lib_edges, test_edges


def folder_graphs(crate, src):
    """{folder module path: {(a, b): files}} among the sibling files of each folder."""
    by_folder = defaultdict(dict)
    for file, (module, lib, _) in crate.items():
        if not module:
            continue
        folder = tuple(module[:-1]) if not file.endswith("mod.rs") else tuple(module)
        by_folder[folder][file] = (module, lib)
    out = {}
    for folder, files in by_folder.items():
        if not folder:
            continue
        children = {m[-1] for f, (m, _) in files.items() if not f.endswith("mod.rs")}
        # What mod.rs re-exports from which child: name -> child.
        reexport = {}
        for f, (m, lib) in files.items():
            if f.endswith("mod.rs"):
                for u in re.finditer(r"\bpub(?:\([^)]*\))?\s+use\s+([^;]*);", lib):
                    for p in expand_use_tree(u.group(1)):
                        p = [x for x in p if x != "self"]
                        if len(p) >= 2 and p[0] in children:
                            reexport[p[-1]] = p[0]
        edges = defaultdict(set)
        for f, (m, lib) in files.items():
            if f.endswith("mod.rs"):
                continue
            a = m[-1]
            for p in paths_of(lib):
                full = resolve(m, p)
                if len(full) <= len(folder) or tuple(full[:len(folder)]) != folder:
                    continue
                name = full[len(folder)]
                b = name if name in children else reexport.get(name)
                if b and b != a:
                    edges[(a, b)].add(f)
        if edges:
            out["/".join(folder)] = edges
    return out


def cycle_edges(comp, edges):
    members = set(comp)
    return sorted((a, b) for (a, b) in edges if a in members and b in members)


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=os.path.dirname(here), help="the repository (default: this script's)")
    ap.add_argument("--edges", nargs=2, metavar=("A", "B"), help="list the files of the edge A -> B")
    ap.add_argument("--quiet", action="store_true", help="print only problems")
    args = ap.parse_args()
    src = os.path.join(args.root, "src")
    crate = read_crate(src)
    top = {m[0] for m, _, _ in crate.values() if m}
    lib_edges, test_edges = module_graph(crate, top)

    if args.edges:
        a, b = args.edges
        for f in sorted(lib_edges.get((a, b), ())):
            print(os.path.relpath(f, args.root))
        for f in sorted(test_edges.get((a, b), ())):
            print(os.path.relpath(f, args.root), "(test code)")
        return 0

    graph = defaultdict(set)
    for a, b in lib_edges:
        graph[a].add(b)
    failed = False
    cycles = [c for c in sccs(top, graph) if len(c) > 1]
    if cycles:
        failed = True
        for c in cycles:
            print(f"error: import cycle among modules {', '.join(c)}:")
            for a, b in cycle_edges(c, lib_edges):
                files = ", ".join(os.path.relpath(f, args.root) for f in sorted(lib_edges[(a, b)]))
                print(f"  {a} -> {b}  ({files})")
    else:
        layer = layers(top, graph)
        if not args.quiet:
            print("Library modules by layer (each imports only modules of lower layers):")
            for n in range(max(layer.values()) + 1):
                mods = sorted(m for m in top if layer[m] == n)
                print(f"  {n:2}: {' '.join(mods)}")
            print("\nImports (module -> the modules it imports):")
            for m in sorted(top, key=lambda m: (layer[m], m)):
                print(f"  {m} -> {' '.join(sorted(graph[m], key=lambda d: (layer[d], d))) or '(none)'}")

    with_tests = defaultdict(set, {k: set(v) for k, v in graph.items()})
    for a, b in test_edges:
        with_tests[a].add(b)
    test_cycles = [c for c in sccs(top, with_tests) if len(c) > 1 and c not in cycles]
    if test_cycles:
        failed = True
        for c in test_cycles:
            print(f"error: test code closes an import cycle among modules {', '.join(c)}:")
            both = {**lib_edges, **test_edges}
            for a, b in cycle_edges(c, both):
                files = ", ".join(os.path.relpath(f, args.root) for f in sorted(both[(a, b)]))
                kind = "test code: " if (a, b) in test_edges else ""
                print(f"  {a} -> {b}  ({kind}{files})")
    elif test_edges and not args.quiet:
        print("\nTest code's further imports:")
        for a, b in sorted(test_edges):
            print(f"  {a} -> {b}")

    folder_cycles = []
    for folder, edges in sorted(folder_graphs(read_crate(src, binary=True), src).items()):
        g = defaultdict(set)
        for a, b in edges:
            g[a].add(b)
        for c in sccs({x for e in edges for x in e}, g):
            if len(c) > 1:
                folder_cycles.append((folder, c, {e: edges[e] for e in cycle_edges(c, edges)}))
    if folder_cycles:
        for folder, c, es in folder_cycles:
            known = folder in KNOWN_FOLDER_CYCLES
            failed = failed or not known
            kind = "warning (known, issue 30)" if known else "error"
            print(f"\n{kind}: import cycle among the files of src/{folder}: {', '.join(c)}:")
            for a, b in es:
                files = ", ".join(os.path.relpath(f, args.root) for f in sorted(es[(a, b)]))
                print(f"  {a} -> {b}  ({files})")
    elif not args.quiet:
        print("\nNo import cycle among the files of any folder.")

    if failed:
        print("\ncheck-layers: FAILED (a lower module must not import a higher one)")
        return 1
    if not args.quiet:
        print("\ncheck-layers: ok, the modules form a DAG")
    return 0


if __name__ == "__main__":
    sys.exit(main())
