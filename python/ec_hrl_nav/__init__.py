"""ec-hrl-nav from Python: the simulator as Gymnasium environments, the EC features on numpy
arrays, and the shipped policies (with a numpy forward pass of their exported weights).

The heavy parts run in the native extension ``ec_hrl_nav._native`` (Rust, the GIL released);
this package adds the Gymnasium semantics and the numpy-only code.
"""

from _ec_hrl_nav_gym import REGISTERED_KWARGS, register

from . import shipped
from ._native import episode_seed
from .env import NavEnv, WEIGHT_NAMES, TERM_NAMES
from .features import ec_features
from .numpy_policy import NumpyPolicy
from .policy import Navigator, Policy
from .vector import NavVectorEnv

__all__ = [
    "NavEnv",
    "NavVectorEnv",
    "Navigator",
    "NumpyPolicy",
    "Policy",
    "TERM_NAMES",
    "WEIGHT_NAMES",
    "REGISTERED_KWARGS",
    "ec_features",
    "episode_seed",
    "register_envs",
    "shipped",
]


def register_envs() -> None:
    """Registers ``EcHrlNav-v0`` with Gymnasium (once; importing Gymnasium does it already
    where the package is installed, through ``ec_hrl_nav_gymnasium.pth``)."""
    import gymnasium

    register(gymnasium)


register_envs()
