"""A crate's module graph from the code's own paths, and its cycles.

    python3 scripts/module_graph.py crates/<crate>/src [-v]
    python3 scripts/module_graph.py --check crates/*/src [--allow CRATE:a,b ...]

Each top-level module of the crate (a file `src/m.rs` or a folder `src/m/`) is a node; an edge
m -> n is any non-comment `crate::n` path in m's files (also inside `use crate::{...}` groups)
and any `super::` path that climbs out of m to the crate root and names n. Test code is left
out (files named `tests.rs`, and a file's text from `#[cfg(test)]` on: the tests sit at the end
of a file by the project's convention), because tests may use any layer. Prints the strongly
connected components of more than one module (the cycles); `-v` lists every edge.

`--check` exits 1 when a crate has a cycle, except one named by `--allow CRATE:a,b` (the crate's
folder name and the cycle's modules, sorted): the test command's lint step runs it, so a change
that makes a module point up fails there.
"""
import pathlib
import re
import sys


def module_path(rel):
    """The module path of a file relative to `src/` (lib.rs, main.rs and mod.rs name their folder)."""
    parts = list(rel.parts)
    last = parts.pop()[:-3]
    if last not in ("mod", "lib", "main") or parts:
        if last != "mod":
            parts.append(last)
    return parts


def strip_tests(text):
    text = re.sub(r"//[^\n]*", "", text)
    cut = text.find("#[cfg(test)]")
    return text if cut < 0 else text[:cut]


def graph(root):
    root = pathlib.Path(root)
    mods = {}
    for f in sorted(root.rglob("*.rs")):
        rel = f.relative_to(root)
        if rel.name == "tests.rs":
            continue
        path = module_path(rel)
        if not path:
            continue  # lib.rs / main.rs: the crate root, above every module
        top = path[0]
        text = strip_tests(f.read_text())
        deps = set(re.findall(r"\bcrate::([a-z_0-9]+)", text))
        for grp in re.findall(r"\bcrate::\{([^}]*)\}", text):
            deps |= set(re.findall(r"(?:^|,)\s*([a-z_0-9]+)", grp))
        # `super::` chains: from module `path`, k supers reach path[:-k]; at the root the next
        # name is a top-level module.
        for chain, name in re.findall(r"\b((?:super::)+)([a-z_0-9]+)", text):
            k = chain.count("super::")
            if k == len(path):
                deps.add(name)
        mods.setdefault(top, set()).update(d for d in deps if d != top)
    names = set(mods)
    return {m: {d for d in ds if d in names} for m, ds in mods.items()}


def cycles(g):
    idx, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        idx[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
            if w not in idx:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], idx[w])
        if low[v] == idx[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(g):
        if v not in idx:
            visit(v)
    return sorted(out)


def main(argv):
    check = "--check" in argv
    verbose = "-v" in argv
    allowed = {}
    roots = []
    it = iter(a for a in argv if a not in ("--check", "-v"))
    for a in it:
        if a == "--allow":
            crate, _, members = next(it).partition(":")
            allowed.setdefault(crate, []).append(sorted(members.split(",")))
        else:
            roots.append(a)
    if not roots:
        print(__doc__, file=sys.stderr)
        return 2
    failed = False
    for root in roots:
        g = graph(root)
        found = cycles(g)
        crate = pathlib.Path(root).resolve().parent.name
        print(root, "cycles:", found or "none")
        if verbose:
            for m in sorted(g):
                print(" ", m, "->", sorted(g[m]))
        bad = [c for c in found if c not in allowed.get(crate, [])]
        if check and bad:
            print(f"module_graph: {crate} has a module cycle {bad}: a lower module uses a higher one", file=sys.stderr)
            failed = True
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
