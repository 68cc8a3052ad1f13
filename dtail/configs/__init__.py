"""dtail's Hydra configs (a package so that Hydra finds them inside an installed wheel)."""
