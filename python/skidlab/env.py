"""The Gymnasium environment ``skidlab/PaperCircle-v0`` (needs ``gymnasium``).

``gymnasium.make("skidlab/PaperCircle-v0", plant="rapier")``, with the keyword overrides of
:func:`skidlab.run` (``duration_s``, ``mu``, ...) and ``scenario=`` for another scenario file.

- observation: ``Box(11,)`` float64 of :data:`skidlab.OBS_FIELDS`: the **measured** pose
  (X, Y [m], θ [rad] unwrapped, with the scenario's sensor noise and delay) and the reference
  of D at t_k with its first three derivatives;
- action: ``Box(2,)`` float64, (τ_L, τ_R) [N m], bounded by the scenario's
  ``sim.torque_limit_nm`` or, where it has none, by ``DEFAULT_TORQUE_LIMIT_NM`` (the
  environment then clips to that bound, so the plant never sees more);
- reward: −|ζ − ζ*| [m], the true tracking error of D after the step;
- terminated: the plant diverged (non-finite state, speed above the scenario's limit, the
  rapier plant left its envelope); truncated: the scenario's duration is reached;
- info: the truth (``x_m``, ``y_m``, ``theta_rad``, ``vx_m_s``, ``vy_m_s``, ``omega_rad_s``,
  ``t_s``, ``error_m``, ``reason``) for evaluation, never part of the observation.
"""

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native

#: The action bound where the scenario has no torque limit [N m] (each side's total torque;
#: the paper scenario's controllers stay below 10 N m).
DEFAULT_TORQUE_LIMIT_NM = 20.0

ENV_ID = "skidlab/PaperCircle-v0"


class SkidlabEnv(gym.Env):
    """A skidlab scenario as a Gymnasium environment (see the module's doc)."""

    metadata = {"render_modes": []}

    def __init__(self, scenario="paper-circle", plant="rapier", render_mode=None, **overrides):
        super().__init__()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            # Was accepted, and render() then failed in gymnasium's checker (probe D13).
            raise ValueError(
                f"render_mode={render_mode!r} is not supported: the skidlab environment does "
                f"not render (metadata['render_modes'] is {self.metadata['render_modes']}); "
                "leave render_mode=None, and record a run with `skidlab run --save` (or plot "
                "skidlab.run's RunResult.timeseries) to see it")
        self._sim = _native.Sim(scenario, plant, **overrides)
        limit = self._sim.torque_limit_nm
        self.torque_limit_nm = DEFAULT_TORQUE_LIMIT_NM if limit is None else float(limit)
        self.render_mode = render_mode
        n = len(_native.OBS_FIELDS)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)
        self.action_space = spaces.Box(-self.torque_limit_nm, self.torque_limit_nm, shape=(2,),
                                       dtype=np.float64)

    def __reduce_ex__(self, protocol):
        # Pickling or copying reached the Sim's pyo3 refusal with no word of the environment
        # (probe D13).
        raise TypeError(
            "a skidlab environment cannot be pickled or copied (copy.deepcopy included): its "
            "skidlab.Sim holds a live plant; create another with gymnasium.make(...) where you "
            "need one (gymnasium's vector environments pickle the factory, so they work)")

    @property
    def sim(self):
        """The underlying :class:`skidlab.Sim`."""
        return self._sim

    def _info(self):
        d = self._sim.info()
        return {k: d[k] for k in ("k", "t_s", "x_m", "y_m", "theta_rad", "vx_m_s", "vy_m_s",
                                  "omega_rad_s", "error_m", "reason")}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        # The sensor's noise stream: from `seed` when given, else drawn from the
        # environment's generator (so that unseeded episodes differ, seeded ones repeat).
        s = seed if seed is not None else int(self.np_random.integers(0, 2**63 - 1))
        obs = np.array(self._sim.reset_array(s), dtype=np.float64)
        return obs, self._info()

    def step(self, action):
        # Read as skidlab.run reads a reply: two real numbers (a tuple, a list, an array of
        # exactly two elements of any shape); bools and complex numbers are a TypeError.
        a = np.array(_native.torque_pair(action), dtype=np.float64)
        a = np.clip(a, -self.torque_limit_nm, self.torque_limit_nm)
        obs, err, terminated, truncated, _reason = self._sim.step_array(float(a[0]), float(a[1]))
        return (np.array(obs, dtype=np.float64), -float(err), bool(terminated), bool(truncated),
                self._info())

    def render(self):
        """No rendering (record with ``skidlab run --save`` instead)."""
        return None


def register():
    """Registers ``skidlab/PaperCircle-v0`` (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="skidlab.env:SkidlabEnv",
                     kwargs={"scenario": "paper-circle"})
