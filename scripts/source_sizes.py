#!/usr/bin/env python3
"""Lines of non-test code per source file (Rust and Python), the largest first.

    python3 scripts/source_sizes.py            # files over the limit; exit 1 if any
    python3 scripts/source_sizes.py --all      # every file

Counted: every line of a .rs or .py file under crates/, python/, benches/, xtask/, fuzz/ and
firmware/, blank lines and comments included, except test code: files under a tests/
folder, a Rust file named tests.rs or *_tests.rs, and a Rust `#[cfg(test)]` item (an inline `mod tests { }`
block to its closing brace, or a `#[cfg(test)] #[path = ...] mod x;` line).
"""
import pathlib
import sys

LIMIT = 600
ROOT = pathlib.Path.cwd()  # run from the repository root
DIRS = ("crates", "python", "benches", "xtask", "fuzz", "firmware")


def rust_non_test(text: str) -> int:
    lines = text.splitlines()
    n, i = 0, 0
    while i < len(lines):
        if lines[i].strip() == "#[cfg(test)]":
            # Skip the attribute, further attributes, and the item.
            i += 1
            while i < len(lines) and lines[i].strip().startswith("#["):
                i += 1
            if i < len(lines) and "{" in lines[i]:
                depth = 0
                while i < len(lines):
                    depth += lines[i].count("{") - lines[i].count("}")
                    i += 1
                    if depth <= 0:
                        break
            else:
                i += 1
            continue
        n += 1
        i += 1
    return n


def sizes():
    out = []
    for d in DIRS:
        for p in sorted((ROOT / d).rglob("*")):
            rel = p.relative_to(ROOT)
            if p.suffix not in (".rs", ".py") or "tests" in rel.parts or "target" in rel.parts:
                continue
            if p.name == "tests.rs" or p.name.endswith("_tests.rs") or "corpus" in rel.parts:
                continue
            text = p.read_text()
            n = rust_non_test(text) if p.suffix == ".rs" else len(text.splitlines())
            out.append((n, str(rel)))
    return sorted(out, reverse=True)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    s = sizes()
    over = [(n, f) for n, f in s if n > LIMIT]
    for n, f in s if "--all" in argv else over:
        print(f"{n:6d}  {f}")
    print(f"{len(s)} files; largest {s[0][0]} lines ({s[0][1]}); {len(over)} over {LIMIT}")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
