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
    "REGISTERED_KWARGS",
    "ec_features",
    "episode_seed",
    "register_envs",
]


#: The keyword arguments of the registered ``EcHrlNav-v0``: an episode ends at the first
#: crash, as Gymnasium's and Stable-Baselines3's users expect of a terminal state. The
#: simulator's own default (the paper's: the robot is put back and the episode goes on) is
#: ``gymnasium.make("EcHrlNav-v0", config={"crash": "restore_pose"})`` or ``NavEnv()``.
REGISTERED_KWARGS = {"config": {"crash": "end_episode"}}


def register_envs():
    """Registers ``EcHrlNav-v0`` with Gymnasium (once; importing ``ec_hrl_nav`` does it).
    Without an import, ``gymnasium.make("ec_hrl_nav:EcHrlNav-v0")`` imports the package
    itself (Gymnasium 1.x loads no plugins of its own at import)."""
    import gymnasium

    if "EcHrlNav-v0" not in gymnasium.registry:
        gymnasium.register(
            id="EcHrlNav-v0",
            entry_point="ec_hrl_nav.env:NavEnv",
            vector_entry_point="ec_hrl_nav.vector:NavVectorEnv",
            kwargs=dict(REGISTERED_KWARGS),
        )


register_envs()
