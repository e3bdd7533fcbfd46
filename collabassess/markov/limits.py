"""Size limits of the chains, importable without numpy (the command line's defaults)."""

__all__ = [
    "DEFAULT_MAX_EPISODES",
    "DEFAULT_MAX_STATES",
    "LOCAL_VARIANT_LIMIT",
    "MAX_SIMULATED_EPISODES",
    "PER_VARIANT_CHAIN_LIMIT",
]

#: Above this many reachable states a concurrent chain is refused (Monte Carlo has no limit).
DEFAULT_MAX_STATES = 1_000_000

#: The most attempts one Monte Carlo run of a variant simulates.  Memory does not
#: limit it (attempts are drawn in chunks and only their sums are kept); time does,
#: as the chunks run one after another while the 95 % interval narrows only as
#: 1/sqrt(attempts).
MAX_SIMULATED_EPISODES = 1_000_000_000

#: The most attempts a Monte Carlo run to a precision simulates unless told otherwise.
DEFAULT_MAX_EPISODES = 100_000_000

#: Variants one machine sweeps (about 2 us each under the thesis semantics, so
#: 2^30 is half an hour); beyond this a cluster is asked for.
LOCAL_VARIANT_LIMIT = 1 << 30

#: Variants that each solve (or simulate) their own chain on one machine (the
#: concurrent semantics, or a Monte Carlo beside each answer).
PER_VARIANT_CHAIN_LIMIT = 1 << 16
