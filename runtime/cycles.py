"""Ending an episode where it has entered a cycle, with what playing it out would give.

A hard tree with no history features is a function of the observation, and a MiniGrid
environment's step is a function of its state: the grid, the agent's cell, heading and
what it carries, and the random generator (most grids' steps never draw from it; where
one does, as Dynamic-Obstacles' moving obstacles, its state never repeats, and neither
does the whole state).  The reward is a function of the state too, but at the goal, which
ends the episode.  So once an episode comes back to a state it was in, it repeats the
same steps, rewards and observations until the time limit: a tree that turns in place in a 100×100 room would
walk its 40,000 steps for a return of 0.  :class:`CycleWatch` spots the repetition and
plays out the rest without the simulator — the rewards of the cycle summed in order, step
by step, up to the limit, and the last step's observation and info those of the cycle's
step that the limit falls on — so the return, the length, the success and the reports
are those of the episode played out, bit for bit (tests compare both ways).

The watch is cheap while nothing repeats: it keeps the set of (cell, heading, carried
object) an episode has stood in.  Only where one repeats does it take the full state (the
grid's encoding and the generator's state) and follow the episode until that key comes
back; if the full state is the same, it is a cycle.  An environment whose state it cannot
take (anything but MiniGrid, and BabyAI's levels, whose instructions keep their progress
outside the grid) is never watched.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym


def _minigrid(env):
    """``env``'s MiniGrid environment, where the watch's state is all of its state: not a
    BabyAI level, whose instruction keeps its progress outside the grid."""
    try:
        from minigrid.minigrid_env import MiniGridEnv
    except ImportError:
        return None
    u = env.unwrapped
    return u if isinstance(u, MiniGridEnv) and not hasattr(u, "instrs") else None


def watchable(env) -> bool:
    """Whether :class:`CycleWatch` can take ``env``'s state (a MiniGrid environment, not BabyAI)."""
    return _minigrid(env) is not None


def _time_limit(env) -> int | None:
    """Steps left before a gymnasium TimeLimit in ``env``'s wrappers truncates, if one does."""
    left = None
    while isinstance(env, gym.Wrapper):
        if isinstance(env, gym.wrappers.TimeLimit):
            n = env._max_episode_steps - (env._elapsed_steps or 0)
            left = n if left is None else min(left, n)
        env = env.env
    return left


@dataclass
class _Probe:
    """The steps since the episode stood at ``key`` (at length ``start``), and the full
    states it has had at ``key`` since, with the length it had each at."""

    key: tuple
    start: int
    states: dict
    steps: list = field(default_factory=list)  # (reward, obs, info) of each step since ``start``


@dataclass
class Ending:
    """The played-out rest of an episode: its rewards in order, the last step's obs and info."""

    rewards: list
    obs: object
    info: dict

    @property
    def steps(self) -> int:
        return len(self.rewards)

    def returned(self, total: float) -> float:
        """``total`` with the rest's rewards added one by one, as stepping would add them."""
        for reward in self.rewards:
            total += float(reward)
        return total


class CycleWatch:
    """Watches one environment's episodes: ``reset()`` after each ``env.reset``;
    ``step(...)`` after each step that did not end the episode returns an :class:`Ending`
    once a cycle is certain."""

    def __init__(self, env):
        self.env = env
        self.u = _minigrid(env)
        assert self.u is not None, "only a MiniGrid environment can be watched"
        self.seen: set = set()
        self.probe: _Probe | None = None
        self.length = 0

    def reset(self) -> None:
        self.seen = {self._key()}
        self.probe = None
        self.length = 0

    def _key(self) -> tuple:
        u = self.u
        carrying = u.carrying.encode() if u.carrying is not None else None
        return int(u.agent_pos[0]), int(u.agent_pos[1]), int(u.agent_dir), carrying

    def _state(self) -> tuple:
        return self.u.grid.encode().tobytes(), repr(self.u.np_random.bit_generator.state)

    def step(self, reward: float, obs, info: dict) -> Ending | None:
        self.length += 1
        key = self._key()
        probe = self.probe
        if probe is not None:
            probe.steps.append((reward, obs, info))
            if key == probe.key:
                state = self._state()
                if state in probe.states:  # the same whole state again: a cycle from there
                    return self._ending(probe.steps[probe.states[state] - probe.start :])
                probe.states[state] = self.length  # the grid changed (a door, an object): watch on
                return None
            if self.length - probe.start <= 4 * len(self.seen):
                self.seen.add(key)
                return None
            # the probe's key has not come back for long: a cycle, once entered, repeats
            # every key in it, so the watch starts again at the next repeated key
            self.probe = None
        if key in self.seen:  # a (cell, heading) again: is the whole state the same next time?
            self.probe = _Probe(key, self.length, {self._state(): self.length})
        self.seen.add(key)
        return None

    def _ending(self, cycle: list) -> Ending | None:
        """The rest of the episode, which repeats ``cycle`` until the time limit."""
        u = self.u
        left = u.max_steps - u.step_count
        wrapped = _time_limit(self.env)
        if wrapped is not None:
            left = min(left, wrapped)
        if left <= 0:
            return None
        rewards = [cycle[i % len(cycle)][0] for i in range(left)]
        _, obs, info = cycle[(left - 1) % len(cycle)]
        return Ending(rewards, obs, info)
