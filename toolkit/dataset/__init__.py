"""Rollout datasets: HDF5 files in the Minari 0.5 layout that collaborators can share.

- ``schema``: format name and version, spaces, dtypes, metadata keys;
- ``collect``: drive a ``BatchSim`` with a policy and write every finished episode;
- ``writer``: crash-safe, episode-by-episode writing; ``reader``: episodes and shuffled
  mini-batches (numpy, or a PyTorch ``TransitionDataset``);
- ``validate``, ``merge``, ``export`` (D4RL's flat layout), ``info``, ``bench``.
"""
