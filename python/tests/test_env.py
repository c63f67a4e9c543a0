"""The Gymnasium environment."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import skidlab  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402


@pytest.mark.parametrize("plant", ["planar", "rapier"])
def test_check_env(plant):
    env = gym.make("skidlab/PaperCircle-v0", plant=plant, duration_s=0.2)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_episode_reward_and_truncation():
    env = gym.make("skidlab/PaperCircle-v0", plant="reduced", duration_s=0.05)
    obs, info = env.reset(seed=1)
    assert obs.shape == (len(skidlab.OBS_FIELDS),) and obs.dtype == np.float64
    assert env.observation_space.contains(obs)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(np.array([1.0, 1.0]))
        total += reward
        steps += 1
        assert reward == -info["error_m"]
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 50
    assert total < 0.0
    env.close()
