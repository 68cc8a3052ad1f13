"""The public module of the Ray launcher (``hydra/launcher=ray``).

The code lives in `_launcher`: Hydra's plugin scan re-executes every public module under
``hydra_plugins`` at start-up, which would rebind the classes defined in it; a private module
is not scanned, so `RayLauncher` and `RayLauncherError` stay one class each. The scan finds
`RayLauncher` here and registers it under its own module's name, which is why the config's
``_target_`` is ``hydra_plugins.dtail_ray_launcher._launcher.RayLauncher``.
"""

from hydra_plugins.dtail_ray_launcher._launcher import (
    RayLauncher,
    RayLauncherError,
    check_reachable,
    resolve_address,
)

__all__ = ["RayLauncher", "RayLauncherError", "check_reachable", "resolve_address"]
