"""The adversarial agents: DTAIL-GAN (and, later, DAIL-GAN and TAIL-GAN)."""

from dtail.agents.dtail_gan import DTAILGAN, DTAILGANConfig

__all__ = ["DTAILGAN", "DTAILGANConfig"]
