"""The adversarial agents, thin files over one core (`dtail.agents.core`): DTAIL-GAN and
GAIL (DAIL-GAN and TAIL-GAN to come)."""

from dtail.agents.core import AdversarialAgent, AdversarialConfig
from dtail.agents.dtail_gan import DTAILGAN, DTAILGANConfig

__all__ = ["DTAILGAN", "AdversarialAgent", "AdversarialConfig", "DTAILGANConfig"]
