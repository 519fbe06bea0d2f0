#!/usr/bin/env python3
"""The import graph of python/imuguard: no cycle, and every import goes down the layers.

    python3 scripts/check_imports.py          # from the repository root; exit 1 on a violation
    python3 scripts/check_imports.py --graph  # also print each module's imports

Every import counts, top-level and function-local; importing ``a.b.c`` also runs the package
``a.b``'s ``__init__``, so it counts as importing that package too (the top package
``imuguard`` excepted: its ``__init__`` only re-exports the model layer). The layers, lowest
first (docs/architecture.md); a module may import its own layer and the layers below it:
"""
import ast
import pathlib
import sys

LAYERS = (
    ("core", ("imuguard._core", "imuguard.layout", "imuguard.constants", "imuguard._validate",
              "imuguard._workers", "imuguard.thresholds")),
    ("model", ("imuguard", "imuguard.vehicles", "imuguard.estimator", "imuguard.attitude")),
    ("guard", ("imuguard.guard", "imuguard.ins_filter", "imuguard.c_export")),
    ("sim", ("imuguard.attacks", "imuguard.sim", "imuguard.rotorpy")),
    ("logs", ("imuguard.logs",)),
    ("experiments", ("imuguard.campaigns", "imuguard.experiments")),
    ("cli", ("imuguard.cli",)),
)
ROOT = pathlib.Path(__file__).resolve().parent.parent / "python" / "imuguard"


def modules(root: pathlib.Path = ROOT) -> dict:
    """Module name -> source file."""
    mods = {}
    for p in root.rglob("*.py"):
        rel = p.relative_to(root.parent).with_suffix("")
        name = ".".join(rel.parts)
        mods[name[: -len(".__init__")] if name.endswith(".__init__") else name] = p
    mods["imuguard._core"] = root / "_core.pyi"
    return mods


def _targets(mods: dict, cur: str, node) -> list:
    pkg = cur if mods[cur].name == "__init__.py" else cur.rsplit(".", 1)[0]
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        base = pkg
        for _ in range(node.level - 1):
            base = base.rsplit(".", 1)[0]
        target = base + ("." + node.module if node.module else "")
    else:
        target = node.module or ""
    return [target + "." + a.name if target + "." + a.name in mods else target for a in node.names]


def graph(mods: dict) -> dict:
    """Module -> the package modules it imports (with the packages whose __init__ runs)."""
    g = {m: set() for m in mods}
    for m, p in mods.items():
        if m == "imuguard._core":
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for t in _targets(mods, m, node):
                while t and t not in mods:
                    t = t.rsplit(".", 1)[0] if "." in t else ""
                while t.startswith("imuguard."):
                    if t != m and not m.startswith(t + "."):
                        g[m].add(t)
                    t = t.rsplit(".", 1)[0]
    return g


def cycles(g: dict) -> list:
    """The strongly connected groups of more than one module (Tarjan)."""
    index, low, stack, on, out, n = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(10000)

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in g:
        if v not in index:
            visit(v)
    return out


def layer(module: str):
    """The layer index of a module (its longest listed prefix), None if unlisted."""
    best, at = -1, None
    for k, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, at = len(p), k
    return at


def violations(g: dict) -> list:
    """Imports that go up a layer, and modules in no layer."""
    out = [f"{m}: in no layer" for m in sorted(g) if layer(m) is None]
    for m in sorted(g):
        for t in sorted(g[m]):
            lm, lt = layer(m), layer(t)
            if lm is not None and lt is not None and lt > lm:
                out.append(f"{m} ({LAYERS[lm][0]}) imports {t} ({LAYERS[lt][0]})")
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    g = graph(modules())
    if "--graph" in argv:
        for m in sorted(g):
            print(m, "->", ", ".join(sorted(g[m])) or "-")
    cyc, bad = cycles(g), violations(g)
    print(f"{len(g)} modules, {sum(map(len, g.values()))} imports: {len(cyc)} cycles, {len(bad)} layer violations")
    for c in cyc:
        print("  cycle:", " -> ".join(c))
    for b in bad:
        print("  up:", b)
    return 1 if cyc or bad else 0


if __name__ == "__main__":
    sys.exit(main())
