"""Process-pool workers of the batch runs (campaigns, stealthy sizing)."""

import os


def one_thread() -> None:
    """Worker processes fill the cores between them: no batch threading inside each (the core
    reads ``IMUGUARD_THREADS`` at its first batch call, which happens after this)."""
    os.environ["IMUGUARD_THREADS"] = "1"
