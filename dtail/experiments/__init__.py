"""Experiment protocols beyond the chapter-5 pipeline (`dtail.pipeline`):
`protocols` — the method registry and the chapter-3 (domain adaptation, Table 3.3) and
chapter-4 (task adaptation, Table 4.3) protocols; `data_efficiency` — success against the
number of demonstrations, for BC, GAIL and DTAIL-GAN (both presets)."""
