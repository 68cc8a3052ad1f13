"""The adversarial agents, thin files over one core (`dtail.agents.core`): DTAIL-GAN and
GAIL, DAIL-GAN and TAIL-GAN."""

from dtail.agents.core import AdversarialAgent, AdversarialConfig
from dtail.agents.dail_gan import DAILGAN, DAILGANConfig
from dtail.agents.dtail_gan import DTAILGAN, DTAILGANConfig
from dtail.agents.gail import GAIL, GAILConfig
from dtail.agents.tail_gan import TAILGAN, TAILGANConfig

__all__ = [
    "DAILGAN",
    "DTAILGAN",
    "GAIL",
    "TAILGAN",
    "AdversarialAgent",
    "AdversarialConfig",
    "DAILGANConfig",
    "DTAILGANConfig",
    "GAILConfig",
    "TAILGANConfig",
]
