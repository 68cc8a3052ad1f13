"""dtail's Hydra launcher on Ray: ``dtail -m ... hydra/launcher=ray`` (docs/cluster.md).

Hydra finds launchers in the ``hydra_plugins`` namespace package; this one ships inside the
dtail wheel, so every Ray worker that has dtail installed can run the jobs it is sent.
Importing this package does not import Ray (Hydra scans every plugin at start-up).
"""
