"""Flight recovery in the simulator's loop, switched on by an oracle at the attack onset
(the detector that decides the switch is the guard's job). Pins what was measured."""

import numpy as np
import pytest

from imuguard.sim import SimConfig, simulate
from imuguard.sim.oracle import OracleRecovery


def fly(mode, attack, duration, vehicle="paper", **kw):
    o = OracleRecovery(vehicle=vehicle, mode=mode, onset=5.0)
    r = simulate(SimConfig(vehicle=vehicle, duration=duration, attacks=[attack], **kw), override=o)
    sel = r.t > 5.5
    err = np.linalg.norm(r.log["p"][sel, 0] - r.log["ref"][sel, 0, :3], axis=1)
    return r.summary(), err


def test_observer_recovers_the_issue_4_resonance_case():
    # The acceptance attack of the guard issue, 15 s of recovery here (60 s in the note).
    s, err = fly("observer", "gyro-resonance:amplitude=3,freq=25,accel=5,start=5", 20)
    assert not s["crashed"]
    # measured 1.26 cm (the acceptance bound: 10 cm); a third below
    assert 0.004 <= err.max() <= 0.03, err.max()


@pytest.mark.parametrize("attack", ["gyro-zero:start=5", "imu-rocking:start=5", "gyro-stuck:start=5"])
def test_observer_survives_attacks_that_crash_the_unprotected_vehicle(attack):
    s, err = fly("observer", attack, 15)
    # measured 1.26 cm for each: once the oracle switches, the attacked IMU no longer matters
    assert not s["crashed"] and 0.004 <= err.max() <= 0.03, (attack, err.max())


def test_papers_plain_recovery_is_lost():
    # Recorded, not arranged: 50 Hz delayed attitude with differenced rates, unchanged gains.
    s, _ = fly("paper", "gyro-zero:start=5", 10)
    assert s["crashed"] and 5.2 < s["crash_time"] < 6.5, s  # measured 5.62 s


def test_observer_on_the_f450_and_in_a_figure_eight():
    s, err = fly("observer", "gyro-zero:start=5", 15, vehicle="f450")
    assert not s["crashed"] and 0.004 <= err.max() <= 0.03, err.max()  # measured 1.21 cm
    s, err = fly("observer", "gyro-zero:start=5", 15, scenario="figure8")
    assert not s["crashed"] and 0.015 <= err.max() <= 0.12, err.max()  # measured 4.73 cm


def test_observer_tolerates_model_errors():
    s, err = fly("observer", "gyro-zero:start=5", 15, mass_scale=[1.1], inertia_scale=[[1.1, 1.1, 1.1]])
    assert not s["crashed"] and 0.04 <= err.max() < 0.2, err.max()  # measured 12.3 cm


def test_bad_mode():
    with pytest.raises(ValueError, match="mode"):
        OracleRecovery(mode="magic")
