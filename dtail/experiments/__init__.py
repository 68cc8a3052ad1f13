"""Experiment protocols beyond the chapter-5 pipeline (`dtail.pipeline`):
`data_efficiency` — success against the number of demonstrations, for BC, GAIL and
DTAIL-GAN (both presets)."""
