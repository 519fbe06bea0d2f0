#!/usr/bin/env python3
"""Import cycles of python/imuguard: the module graph of every import, top-level and
function-local (a package import counts as its __init__), and its strongly connected groups.

    python3 scripts/import_cycles.py      # from the repository root; exit 1 if any cycle
"""
import ast, pathlib, sys
root = pathlib.Path("python/imuguard")
mods = {}
for p in root.rglob("*.py"):
    rel = p.relative_to(root.parent).with_suffix("")
    name = ".".join(rel.parts)
    if name.endswith(".__init__"):
        name = name[: -len(".__init__")]
    mods[name] = p
def resolve(cur, node):
    pkg = cur if mods[cur].name == "__init__.py" else cur.rsplit(".", 1)[0]
    if isinstance(node, ast.ImportFrom):
        if node.level:
            base = pkg
            for _ in range(node.level - 1):
                base = base.rsplit(".", 1)[0]
            target = base + ("." + node.module if node.module else "")
        else:
            target = node.module or ""
        out = []
        for a in node.names:
            full = target + "." + a.name
            out.append(full if full in mods else target)
        return out
    return [a.name for a in node.names]
mods["imuguard._core"] = root / "_core.pyi"
graph = {m: set() for m in mods}
for m, p in list(mods.items()):
    if m == "imuguard._core": continue
    for node in ast.walk(ast.parse(p.read_text())):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            for t in resolve(m, node):
                while t and t not in mods:
                    t = t.rsplit(".", 1)[0] if "." in t else ""
                if t and t != m and t.startswith("imuguard"):
                    graph[m].add(t)
# Tarjan SCC
idx, low, st, on, sccs, i = {}, {}, [], set(), [], [0]
sys.setrecursionlimit(10000)
def sc(v):
    idx[v] = low[v] = i[0]; i[0] += 1; st.append(v); on.add(v)
    for w in graph[v]:
        if w not in idx:
            sc(w); low[v] = min(low[v], low[w])
        elif w in on:
            low[v] = min(low[v], idx[w])
    if low[v] == idx[v]:
        comp = []
        while True:
            w = st.pop(); on.discard(w); comp.append(w)
            if w == v: break
        if len(comp) > 1: sccs.append(sorted(comp))
for v in graph:
    if v not in idx: sc(v)
print(len(sccs), "cycles (strongly connected groups)")
for c in sccs: print("  ", c)
sys.exit(1 if sccs else 0)
