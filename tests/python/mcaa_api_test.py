"""PettingZoo's own `parallel_api_test` on every preset and every stage of a staged one.

Prints `SCENARIO STAGE passed` per environment, and checks besides what the API test leaves
open: the spaces' sizes and bounds, and that an episode lasts the scenario's steps.
"""

import numpy as np
from pettingzoo.test import parallel_api_test

import mcaa
import mcaa.env

for name in mcaa.presets():
    for stage in range(1, mcaa.stage_count(name) + 1):
        env = mcaa.env.parallel_env(name, stage=stage)
        parallel_api_test(env, num_cycles=1000)
        batch = env.batch
        for agent in env.possible_agents:
            species = agent.rsplit("_", 1)[0]
            assert env.observation_space(agent).shape == (batch.obs_dim(species),)
            low, high = batch.action_bounds(species)
            assert np.array_equal(env.action_space(agent).low, np.array(low, np.float32))
            assert np.array_equal(env.action_space(agent).high, np.array(high, np.float32))
        # Sampled actions to the end: every observation in its space (float32, non-negative,
        # its size), the episode T steps at most, then no agent left.
        obs, _ = env.reset(seed=3)
        steps = 0
        while env.agents:
            for a, o in obs.items():
                assert env.observation_space(a).contains(o), (name, a, o.dtype, o.shape)
            obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
            steps += 1
        assert steps <= env.num_steps, (name, steps)
        print(f"{name} {stage} passed")
