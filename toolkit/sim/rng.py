"""Per-env random streams inside kernels: SplitMix64, one uint64 state per env.

Each env's state is seeded from ``numpy.random.SeedSequence(seed, spawn_key=(i,))``, so
env i draws the same numbers whatever the batch size or thread count.
"""

import numpy as np
from numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True, inline="always")
def next_u64(state, i):
    """Advance env ``i``'s state (uint64 array) and return 64 random bits."""
    z = state[i] + _GOLDEN
    state[i] = z
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def uniform(state, i):
    """A float64 in [0, 1) from the top 53 bits."""
    return (next_u64(state, i) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def env_states(seed: int, num_envs: int, env_offset: int = 0) -> np.ndarray:
    """uint64 (num_envs,) initial states for envs env_offset .. env_offset + num_envs - 1."""
    return np.array(
        [np.random.SeedSequence(seed, spawn_key=(env_offset + i,)).generate_state(1, np.uint64)[0] for i in range(num_envs)],
        dtype=np.uint64,
    )


#: Purposes of an episode's streams: the simulator's (random start) and the policy's
#: (alpha, random actions), so one never shifts the other's draws.
SIM_STREAM = 0
POLICY_STREAM = 1


def episode_states(seed: int, episodes, purpose: int) -> np.ndarray:
    """uint64 initial states of the ``purpose`` stream of each episode index: episode j
    of a run of ``seed`` draws the same numbers in any batch, slot, shard or thread."""
    return np.array(
        [np.random.SeedSequence(seed, spawn_key=(int(j), purpose)).generate_state(1, np.uint64)[0] for j in episodes],
        dtype=np.uint64,
    )


@njit(cache=True)
def fill_uniform(state, rows, out):
    """``out[i, k]`` = uniform [0, 1) draws of stream ``state[i]`` for each i in ``rows``
    (int64), k in order; the states advance."""
    for i in rows:
        for k in range(out.shape[1]):
            out[i, k] = uniform(state, i)
