"""The adversarial agents, thin files over one core (`dtail.agents.core`): DTAIL-GAN and
GAIL, DAIL-GAN (TAIL-GAN to come)."""

from dtail.agents.core import AdversarialAgent, AdversarialConfig
from dtail.agents.dail_gan import DAILGAN, DAILGANConfig
from dtail.agents.dtail_gan import DTAILGAN, DTAILGANConfig
from dtail.agents.gail import GAIL, GAILConfig

__all__ = [
    "DAILGAN",
    "DTAILGAN",
    "GAIL",
    "AdversarialAgent",
    "AdversarialConfig",
    "DAILGANConfig",
    "DTAILGANConfig",
    "GAILConfig",
]
