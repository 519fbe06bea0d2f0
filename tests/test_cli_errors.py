"""Every bad usage of the command line exits 2 with one line on stderr naming the problem,
never a traceback; existing output files are not overwritten without --force
(docs/robustness.md keeps the same table)."""

import os
import subprocess
import sys

import pytest

from conftest import DATA


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    (d / "exists.png").write_bytes(b"x")
    (d / "exists.npz").write_bytes(b"x")
    (d / "empty.csv").write_bytes(b"")
    (d / "empty.ulg").write_bytes(b"")
    (d / "empty.bin").write_bytes(b"")
    (d / "wrong.csv").write_text("a,b\n1,2\n")
    (d / "header_only.csv").write_text("t,px,py,pz,yaw\n")
    (d / "random.ulg").write_bytes(os.urandom(4096))
    (d / "random.bin").write_bytes(os.urandom(4096))
    (d / "bad.toml").write_text("[[case]]\nname = 'x'\n")
    (d / "out").mkdir()
    (d / "out" / "results.md").write_text("x")
    small = DATA / "px4_ulog" / "sample_log_small.ulg"
    if small.is_file():  # a real ULog cut short, else a ULog header with nothing after it
        (d / "trunc.ulg").write_bytes(small.read_bytes()[:3000])
    else:
        (d / "trunc.ulg").write_bytes(b"ULog\x01\x12\x35\x01" + b"\x00" * 8)
    return d


CASES = [
    ("unknown attack kind", ["simulate", "--attack", "gyro-wobble:value=1"], "unknown attack kind"),
    ("unknown attack key", ["simulate", "--attack", "gyro-bias:valu=1"], "unknown key 'valu'"),
    ("attack value not a number", ["simulate", "--attack", "gyro-bias:value=abc"], "not a number"),
    ("attack key missing", ["simulate", "--attack", "gyro-bias"], "missing key 'value'"),
    ("negative duration", ["simulate", "--duration", "-1"], "positive number"),
    ("loop rate out of range", ["simulate", "--loop-rate", "100"], "must be 250 to 1000 Hz"),
    ("loop rate not a number", ["calibrate", "paper", "--loop-rate", "fast"], "not a number"),
    ("loop rate with RotorPy", ["simulate", "--engine", "rotorpy", "--vehicle", "hummingbird", "--loop-rate", "400"],
     "the RotorPy engine ticks at 1 kHz"),
    ("NaN duration", ["simulate", "--duration", "nan"], "positive number"),
    ("unknown vehicle", ["simulate", "--vehicle", "blimp"], "invalid choice"),
    ("plot not .png", ["simulate", "--plot", "x.jpg"], "must end in .png"),
    ("plot exists, no --force", ["simulate", "--plot", "{d}/exists.png"], "exists"),
    ("log exists, no --force", ["simulate", "--log", "{d}/exists.npz"], "exists"),
    ("demo plot exists", ["demo", "--plot", "{d}/exists.png"], "exists"),
    ("calibrate unknown vehicle", ["calibrate", "blimp"], "invalid choice: 'blimp'"),
    ("calibrate 0 vehicles", ["calibrate", "paper", "--vehicles", "0"], "at least 1"),
    ("campaign unknown suite", ["campaign", "--suite", "nope"], "unknown suite"),
    ("campaign bad suite file", ["campaign", "--suite", "{d}/bad.toml"], "needs name and duration"),
    ("campaign 0 runs", ["campaign", "--runs", "0"], "positive integer"),
    ("campaign unknown preset", ["campaign", "--presets", "magic"], "unknown presets"),
    ("campaign rotorpy, not its vehicle", ["campaign", "--engine", "rotorpy", "--vehicle", "paper"],
     "needs a RotorPy vehicle file"),
    ("campaign rotorpy with a spread", ["campaign", "--engine", "rotorpy", "--vehicle", "hummingbird",
                                        "--spread", "0.1"], "spread must be 0"),
    ("reproduce into existing files", ["reproduce", "--out", "{d}/out"], "exists"),
    ("replay missing file", ["replay", "{d}/none.ulg"], "no such file"),
    ("replay truncated ULog", ["replay", "{d}/trunc.ulg"], "ULog"),
    ("replay empty ULog", ["replay", "{d}/empty.ulg"], "not a readable ULog"),
    ("replay random bytes .ulg", ["replay", "{d}/random.ulg"], "not a readable ULog"),
    ("replay empty DataFlash", ["replay", "{d}/empty.bin"], "DataFlash"),
    ("replay random bytes .bin", ["replay", "{d}/random.bin"], "DataFlash"),
    ("replay empty CSV", ["replay", "{d}/empty.csv"], "empty file"),
    ("replay CSV header only", ["replay", "{d}/header_only.csv"], "no data rows"),
    ("replay wrong CSV columns", ["replay", "{d}/wrong.csv"], "missing required columns"),
    ("replay a directory", ["replay", "{d}/out"], "unknown log type"),
    ("replay unknown suffix", ["replay", "{d}/exists.png"], "unknown log type"),
    ("replay bad --inject", ["replay", "{d}/wrong.csv", "--inject", "gyro-bias"], "missing key"),
    ("replay bad --nominal", ["replay", "{d}/wrong.csv", "--nominal", "3:1"], "T0:T1"),
    ("replay plot exists", ["replay", "{d}/wrong.csv", "--plot", "{d}/exists.png"], "exists"),
    ("vehicle file that does not exist", ["simulate", "--vehicle", "{d}/none.toml"], "invalid choice"),
    ("vehicle without an action", ["vehicle"], "needs an action"),
    ("vehicle from an unknown RotorPy vehicle", ["vehicle", "from-rotorpy", "blimp", "--out", "{d}/v.toml"],
     "invalid choice"),
    ("vehicle file not .toml", ["vehicle", "from-rotorpy", "crazyflie", "--out", "{d}/v.txt"], ".toml"),
    ("vehicle file exists", ["vehicle", "from-rotorpy", "crazyflie", "--out", "{d}/bad.toml"], "exists"),
    ("unknown command", ["fly"], "invalid choice"),
    ("unknown option", ["simulate", "--colour", "red"], "unrecognized arguments"),
]


@pytest.mark.parametrize("name,args,words", CASES, ids=[c[0] for c in CASES])
def test_bad_usage_exits_2_with_one_line(files, name, args, words):
    argv = [a.format(d=files) for a in args]
    r = subprocess.run([sys.executable, "-m", "imuguard.cli", *argv], capture_output=True, text=True, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (name, r.returncode, r.stderr[-500:])
    assert len(lines) == 1 and "Traceback" not in r.stderr, (name, r.stderr[-500:])
    assert words in lines[0], (name, lines[0])
    # Nothing was overwritten.
    assert (files / "exists.png").read_bytes() == b"x" and (files / "out" / "results.md").read_text() == "x"
