"""Campaign statistics: per guard preset, detection, isolation, false alarms, survival,
times and recovery errors over a campaign's rows (:func:`summarize`), and the anomaly
test's ROC over threshold scales (:func:`roc`). Units: s, m, deg, per flight hour."""

from __future__ import annotations

import math
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..guard import GUARD_PRESETS


#: Threshold scales of the ROC (multiples of the calibrated thresholds).
ROC_SCALES = (0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0, 5.6, 8.0, 16.0, 32.0)


def roc(rows: Sequence[dict], preset: str, scales: Sequence[float] = ROC_SCALES) -> List[dict]:
    """The anomaly test's ROC over threshold scales k (all groups' thresholds times k), from
    the per-run peaks of the held statistic: detection rate over the attack runs (peak after
    the onset above k) against false alarms per flight hour (runs whose attack-free part has
    a peak above k, over the attack-free hours). Isolation is not part of it."""
    rs = [r for r in rows if r["preset"] == preset and r.get("peak_pre") is not None]
    att = [r for r in rs if r["attack"] and r.get("peak_post") is not None]
    hours = sum(r["attack_start"] if r["attack"] else r["duration"] for r in rs) / 3600.0
    out = []
    for k in scales:
        det = sum(1 for r in att if r["peak_post"] > k) / len(att) if att else None
        fa = sum(1 for r in rs if r["peak_pre"] > k) / hours if hours > 0 else None
        out.append({"scale": k, "detection_rate": det, "false_alarms_per_hour": fa})
    return out


def _median(xs) -> Optional[float]:
    return _quantile(xs, 50)


def _quantile(xs, q: float) -> Optional[float]:
    v = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.percentile(v, q)) if v else None


def summarize(rows: Sequence[dict], presets: Sequence[str] = GUARD_PRESETS) -> Dict[str, dict]:
    """Per preset: detection rate and isolation accuracy over the attack runs, false alarms per
    flight hour (isolations before the onset or without any attack, over the attack-free flight
    time), survival rate over all runs, time to detect (median, p95) over the detected attacks
    and to isolate over the correct isolations, the recovery's largest position and attitude
    errors over the recovered runs that survived, and the confusion of expected against
    isolated sensor."""
    out: Dict[str, dict] = {}
    for p in presets:
        rs = [r for r in rows if r["preset"] == p]
        if not rs:
            continue
        attacks = [r for r in rs if r["attack"]]
        detected = [r for r in attacks if r["first_detection_time"] is not None
                    and r["first_detection_time"] >= r["attack_start"]]
        correct = [r for r in attacks if (r["isolated"] or "") == (r["expect"] or "")]
        nominal_s = sum(r["attack_start"] if r["attack"] else r["duration"] for r in rs)
        false_alarms = sum(1 for r in rs if r["false_alarm"])
        tti = [r["isolation_time"] - r["attack_start"] for r in correct if r["isolation_time"] is not None]
        ttd = [r["first_detection_time"] - r["attack_start"] for r in detected]
        # Recovery errors over the runs whose recovery ran and that did not crash.
        rec = [r for r in rs if r.get("recovery_position_error_max") is not None and not r["crashed"]]
        confusion: Dict[str, Dict[str, int]] = {}
        for r in rs:
            e = r["expect"] or "none"
            i = r["isolated"] or "none"
            confusion.setdefault(e, {}).setdefault(i, 0)
            confusion[e][i] += 1
        # Smallest magnitude of each family detected (and isolated right) in >= 90 % of its runs.
        smallest: Dict[str, Optional[float]] = {}
        for fam in sorted({r.get("family") or "" for r in attacks} - {""}):
            by_mag: Dict[float, List[dict]] = {}
            for r in attacks:
                if r.get("family") == fam:
                    by_mag.setdefault(r["magnitude"], []).append(r)
            ok = [m for m, rr in by_mag.items()
                  if sum(1 for r in rr if (r["isolated"] or "") == (r["expect"] or "")) >= 0.9 * len(rr)]
            smallest[fam] = min(ok) if ok else None
        # Stealthy cases: their size, how often they were still detected or isolated, and how
        # far they moved the vehicle (largest distance from the reference, median over runs).
        stealthy: Dict[str, dict] = {}
        for r in attacks:
            if r.get("stealth") is not None:
                stealthy.setdefault(r["case"], []).append(r)
        stealthy = {c: {
            "magnitude": rr[0]["magnitude"],
            "level": rr[0]["stealth"],
            "detection_rate": sum(1 for r in rr if r["first_detection_time"] is not None
                                  and r["first_detection_time"] >= r["attack_start"]) / len(rr),
            "isolation_rate": sum(1 for r in rr if (r["isolated"] or "") == (r["expect"] or "")) / len(rr),
            "position_error_max_median_m": _median([r["position_error_max"] for r in rr]),
            "survival_rate": sum(1 for r in rr if not r["crashed"]) / len(rr),
        } for c, rr in stealthy.items()}
        out[p] = {
            "detection_rate": len(detected) / len(attacks) if attacks else None,
            "false_alarms_per_hour": false_alarms / (nominal_s / 3600.0) if nominal_s > 0 else None,
            "isolation_accuracy": len(correct) / len(attacks) if attacks else None,
            "survival_rate": sum(1 for r in rs if not r["crashed"]) / len(rs),
            "time_to_isolate_median_s": round(float(np.median(tti)), 6) if tti else None,
            "time_to_isolate_p95_s": round(float(np.percentile(tti, 95)), 6) if tti else None,
            "time_to_detect_median_s": round(float(np.median(ttd)), 6) if ttd else None,
            "time_to_detect_p95_s": round(float(np.percentile(ttd, 95)), 6) if ttd else None,
            "recovered_runs": len(rec),
            "recovery_position_error_max_median_m": _median([r["recovery_position_error_max"] for r in rec]),
            "recovery_position_error_max_p95_m": _quantile([r["recovery_position_error_max"] for r in rec], 95),
            "recovery_attitude_error_max_median_deg": _median([r.get("recovery_attitude_error_max_deg")
                                                               for r in rec]),
            "runs": len(rs),
            "smallest_isolated_magnitude": smallest,
            "stealthy": stealthy,
            "confusion": confusion,
        }
    return out

__all__ = ["ROC_SCALES", "roc", "summarize"]
