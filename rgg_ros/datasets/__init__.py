"""Datasets from outside the project, read into the layout our own ``.npz`` datasets have.

``--dataset KIND:LOCATION`` names one (``rgg_ros.datasets.source``): ``npz:data/hopper-medium.npz``
(ours), ``minari:D4RL/pointmaze/large-v2`` (a Minari dataset id under ``$MINARI_DATASETS_PATH``,
read offline) or ``d4rl:path/hopper-medium-v2.hdf5`` (a D4RL-layout hdf5 file). A foreign dataset is
converted once into an ``.npz`` with its sidecar (``rgg_ros.datasets.imported``), so every stage that
reads a dataset reads it as it reads ours. minari and h5py are imported only by the reader that
needs them.
"""
