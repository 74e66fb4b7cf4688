"""python3 scripts/module_graph.py crates/<crate>/src [-v]: a crate's module graph from its `crate::m` references; prints
the strongly connected components of more than one module (cycles); -v lists every edge."""
import re, sys, pathlib
root = pathlib.Path(sys.argv[1])
mods = {}
for f in root.rglob("*.rs"):
    rel = f.relative_to(root)
    top = rel.parts[0][:-3] if len(rel.parts) == 1 else rel.parts[0]
    if top in ("lib", "main"): continue
    text = re.sub(r"//[^\n]*", "", f.read_text())
    deps = set(re.findall(r"crate::([a-z_0-9]+)", text))
    # `use crate::{a, b::c}` groups
    for grp in re.findall(r"crate::\{([^}]*)\}", text):
        deps |= set(re.findall(r"(?:^|,)\s*([a-z_0-9]+)", grp))
    if len(rel.parts) > 1:
        deps |= set(re.findall(r"super::super::([a-z_0-9]+)", text))
    mods.setdefault(top, set()).update(d for d in deps if d != top)
names = set(mods)
g = {m: {d for d in ds if d in names} for m, ds in mods.items()}
idx, low, st, on, out, c = {}, {}, [], set(), [], [0]
def sc(v):
    idx[v] = low[v] = c[0]; c[0] += 1; st.append(v); on.add(v)
    for w in g[v]:
        if w not in idx: sc(w); low[v] = min(low[v], low[w])
        elif w in on: low[v] = min(low[v], idx[w])
    if low[v] == idx[v]:
        comp = []
        while True:
            w = st.pop(); on.discard(w); comp.append(w)
            if w == v: break
        if len(comp) > 1: out.append(sorted(comp))
sys.setrecursionlimit(10000)
for v in g:
    if v not in idx: sc(v)
print(sys.argv[1], "cycles:", out or "none")
if "-v" in sys.argv:
    for m in sorted(g): print(" ", m, "->", sorted(g[m]))
