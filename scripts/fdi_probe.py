"""First look at the paper's FDI claim with the simulator (groundwork for the guard).

Flies the `paper` vehicle (hover, no FDI) under the attacks of the paper's
fig:isolation_sim_result, runs the paper-preset SVSF offline on the flight software's own
readings (delivered motion capture, onboard-fused roll/pitch at 400 Hz, compass heading, gyro)
and prints residuals (eq. 5) and |CH_q| (eq. 6) before (2-5 s) and just after (5-6 s) onset.

    python3 scripts/fdi_probe.py
"""
import numpy as np
from imuguard.sim import simulate, SimConfig
from imuguard.vehicles import load_preset
from imuguard import Svsf, SvsfConfig, MASK

preset = load_preset("paper")
params = preset.model_params()

def run(attack):
    r = simulate(SimConfig(duration=9, attacks=[attack] if attack else [], record_every=1))
    lg = r.log
    T = len(r.t)
    z = np.zeros((T, 12))
    fresh = np.zeros(T, dtype=np.uint16)
    z[:, 0:3] = lg["position"][:, 0]
    fresh[lg["position_fresh"][:, 0]] |= MASK["position"]
    z[:, 6:9] = lg["fused"][:, 0]
    k = np.arange(T)
    att = (np.floor((k + 1) * 1e-3 * 400 + 1e-9) != np.floor(k * 1e-3 * 400 + 1e-9))
    fresh[att] |= MASK["roll_pitch"]
    z[:, 8] = lg["heading"][:, 0]
    fresh[lg["heading_fresh"][:, 0]] |= MASK["yaw"]
    z[:, 9:12] = lg["gyro"][:, 0]
    fresh |= MASK["rates"]
    # u of the previous tick drives tick k
    u = np.vstack([lg["u"][:1, 0], lg["u"][:-1, 0]])
    out = Svsf(params, SvsfConfig.paper()).run(u, z, fresh)
    return r, out

for name, atk in [("nominal", None), ("position-bias x 0.5", "position-bias:axis=x,value=0.5,start=5"),
                  ("gyro-bias q -0.7", "gyro-bias:axis=y,value=-0.7,start=5"),
                  ("resonance 3@25 + accel 5", "gyro-resonance:amplitude=3,freq=25,accel=5,start=5")]:
    r, out = run(atk)
    t = r.t
    pre = (t > 2) & (t < 5); post = (t > 5) & (t < 6)
    res = out["residual"]; ch = out["ch"]
    print(f"{name:26s} r_x pre/post {res[pre,0].mean():.2e}/{res[post,0].mean():.2e}  r_theta {res[pre,7].mean():.2e}/{res[post,7].mean():.2e}  r_q {res[pre,10].mean():.2e}/{res[post,10].mean():.2e}  |CH_q| max pre/post {np.abs(ch[pre,2]).max():.2e}/{np.abs(ch[post,2]).max():.2e}  x_end {r.log['p'][-1,0,0]:.2f}")
