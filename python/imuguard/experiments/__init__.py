"""Applications built on the library: ``demo`` (``imuguard demo``: one attacked flight, what the
guard sees and how the recovery holds) and ``reproduce`` (``imuguard reproduce``: the paper's
simulated cases, figures and table). They use the simulator (:mod:`imuguard.sim`), the attack
library (:mod:`imuguard.attacks`) and the guard (:mod:`imuguard.guard`); nothing in the library
imports them."""
