"""ec-hrl-nav from Python: the simulator as Gymnasium environments, the EC features on numpy
arrays, and the shipped policies (with a numpy forward pass of their exported weights).

The heavy parts run in the native extension ``ec_hrl_nav._native`` (Rust, the GIL released);
this package adds the Gymnasium semantics and the numpy-only code.
"""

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
    "ec_features",
    "episode_seed",
]


def _register():
    import gymnasium

    if "EcHrlNav-v0" not in gymnasium.registry:
        gymnasium.register(
            id="EcHrlNav-v0",
            entry_point="ec_hrl_nav.env:NavEnv",
            vector_entry_point="ec_hrl_nav.vector:NavVectorEnv",
        )


_register()
