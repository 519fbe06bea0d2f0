"""Real flight logs: readers into one normalised :class:`FlightRecord` (SI units, seconds,
NED/FRD, ZYX Euler in rad), the offline replay of the guard, and attack injection into real
sensor streams.

Readers: PX4 ULog (``.ulg``, pyulog), ArduPilot DataFlash (``.bin`` binary and ``.log``
text, pymavlink), and CSV
(:mod:`.csvlog`: imuguard's documented layout, and the DJI layouts of the ANSFL Phantom 4
dataset and of Airdata exports). :func:`read_log` picks the reader from the file name.
"""

from __future__ import annotations

from pathlib import Path

from .record import STREAMS, FlightRecord, Stream, from_simulation, stream

FORMATS = ("ulog", "dataflash", "csv")


def read_log(path, format: str | None = None) -> FlightRecord:
    """Read a flight log. ``format``: ``"ulog"``, ``"dataflash"`` or ``"csv"``; by default
    from the suffix (``.ulg``; ``.bin`` and ``.log``; ``.csv``). Raises ``FileNotFoundError`` for a
    missing file and ``ValueError`` naming the file and the problem otherwise."""
    p = Path(path)
    if format is None:
        suffix = p.suffix.lower()
        format = {".ulg": "ulog", ".bin": "dataflash", ".log": "dataflash", ".csv": "csv"}.get(suffix)
        if format is None:
            raise ValueError(f"{path}: unknown log type {suffix or '(no suffix)'!r} "
                             "(.ulg PX4 ULog, .bin or .log ArduPilot DataFlash, .csv)")
    if format not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {format!r}")
    if not p.exists():
        raise FileNotFoundError(f"{path}: no such file")
    if p.is_dir():
        raise ValueError(f"{path}: is a directory, not a log file")
    if format == "ulog":
        from .px4 import read_ulog

        return read_ulog(p)
    if format == "dataflash":
        from .ardupilot import read_dataflash

        return read_dataflash(p)
    from .csvlog import read_csv

    return read_csv(p)


__all__ = ["FlightRecord", "Stream", "STREAMS", "stream", "read_log", "FORMATS", "from_simulation"]
