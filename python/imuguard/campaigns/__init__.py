"""Attack campaigns: suites of scenarios x seeds x vehicle perturbations, run for several
guard presets on all local cores, with detection, isolation and recovery metrics.

Suites are data files (``suites/<name>.toml``; a path to a TOML file of the same layout works
too). Each case is an attack spec (or none), a flight length, a scenario and the sensor that
should be isolated. Each run perturbs the truth vehicle (mass and inertia within +-spread)
and uses its own sensor-noise seed. Results are recorded as each batch finishes, so an
interrupted campaign resumes. Units: SI, s.
"""

from ..sim.suite import SUITES, Case, Suite, load_suite
from .runner import CampaignConfig, CampaignResult, run_campaign
from .stats import roc, summarize

__all__ = ["CampaignConfig", "CampaignResult", "Case", "Suite", "load_suite", "run_campaign",
           "summarize", "roc", "SUITES"]
