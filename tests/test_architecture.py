"""The shape of the code (docs/architecture.md): imports go down the layers without cycles,
and no source file grows past the size limit. Both checks are scripts a reader can run."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def script(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_imports_have_no_cycle_and_go_down_the_layers():
    m = script("check_imports")
    g = m.graph(m.modules())
    assert m.cycles(g) == []
    assert m.violations(g) == []
    # The check sees what it must: the simulator imports the guard, and an upward import
    # (the guard importing the simulator) would be reported.
    assert "imuguard.guard" in g["imuguard.sim.runner"]
    g["imuguard.guard"].add("imuguard.sim")
    assert m.violations(g) == ["imuguard.guard (guard) imports imuguard.sim (sim)"]
    g["imuguard.sim"].add("imuguard.guard")
    assert m.cycles(g)


def test_no_source_file_over_the_limit(monkeypatch):
    monkeypatch.chdir(ROOT)
    m = script("source_sizes")
    if not (ROOT / "crates").is_dir():
        pytest.skip("not a source checkout")
    sizes = m.sizes()
    assert sizes and all(n <= m.LIMIT for n, _ in sizes), [s for s in sizes if s[0] > m.LIMIT]
    assert m.rust_non_test("fn a() {}\n#[cfg(test)]\nmod tests {\n    fn b() {}\n}\nfn c() {}\n") == 2

