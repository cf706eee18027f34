"""What a benchmark run covers: :class:`BenchConfig` and its two presets.

A run is the product agents x scenarios x ``cu_robot`` levels x seeds; every cell is one
episode (:mod:`.episode`). Scenarios are the shipped maps (by name) and held-out random
corridors (by seed, labelled ``corridor-<seed>`` as :func:`cuf_gym.scenarios.random_corridor`
names them).
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from cuf_gym import __version__
from cuf_gym import scenarios as cuf_scenarios
from cuf_gym.envs.fingerprint import env_fingerprint
from cuf_gym.lcu.templates import shipped_templates_hash

from .registry import AgentSpec, agent_specs

__all__ = [
    "CORRIDOR_PREFIX",
    "FIRST_HELD_OUT_SEED",
    "FULL_ONLY",
    "HELD_OUT_CORRIDOR_SEEDS",
    "BenchConfig",
]

#: Corridor seeds of the training env are drawn in ``[0, 2**31 - 1)``
#: (``RobotEnv.reset`` with ``scenario="random"``), so a corridor from a seed at or above
#: ``2**31`` is never seen in training: it is held out by construction, whatever the
#: training run's seeds were.
FIRST_HELD_OUT_SEED = 2**31

#: The held-out corridor seeds the presets draw from (the default takes the first two).
HELD_OUT_CORRIDOR_SEEDS: tuple[int, ...] = tuple(FIRST_HELD_OUT_SEED + k for k in range(10))

#: Agents of the full sweep left out of the default one, for its time: the CCUF plan refined
#: by LCUF and the replanning agent (each about 1.5 times a plan-then-follow's time).
FULL_ONLY: tuple[str, ...] = ("PlanThenFollow[ccuf+lcuf]", "ReplanningFollower[lcuf]")

#: Label prefix of a random-corridor scenario (``corridor-<seed>``).
CORRIDOR_PREFIX = "corridor-"


@dataclass(frozen=True)
class BenchConfig:
    """One benchmark sweep.

    :param agents: agent names of :func:`agents.bench.registry.agent_specs`.
    :param maps: shipped scenario names (``cuf_gym.scenarios.names()``).
    :param corridor_seeds: held-out corridor seeds, each ``>= 2**31`` (see
        :data:`FIRST_HELD_OUT_SEED`).
    :param cu_robots: wheel-speed noise levels ``cu_robot`` (fractions, ``>= 0``).
    :param seeds: episodes per cell; cell seeds are ``0 .. seeds - 1`` (each gives the
        env/agent seed and, with the scenario and ``cu_robot``, the start drawn for it,
        the same for every agent; its kind cycles with the seed through near the path,
        near a wall and backward, so 3 seeds hold every kind, and the 12 cells of 2
        seeds of the default too).
    :param env_kwargs: keyword arguments for every env (JSON values, e.g.
        ``{"time_limit": 20.0}``); an agent's own (a policy's ``obs_mode``) win.
    :param lcu_stride: the minimum exact LCU of a record is taken over every
        ``lcu_stride``-th true pose and the last (1: every pose). The exact LCU is about
        three quarters of an episode's cost (1.4 ms a pose against 0.45 ms for the rest
        of a step), so 2 nearly halves a run, at the price of missing minima between
        the sampled poses (0.5 unit apart at full speed and T = 0.5 s).
    """

    agents: tuple[str, ...]
    maps: tuple[str, ...] = ("general", "passage90")
    corridor_seeds: tuple[int, ...] = HELD_OUT_CORRIDOR_SEEDS[:2]
    cu_robots: tuple[float, ...] = (0.1, 0.2, 0.4)
    seeds: int = 2
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    lcu_stride: int = 1

    def __post_init__(self) -> None:
        for name in ("agents", "maps", "corridor_seeds", "cu_robots"):
            values = tuple(getattr(self, name))
            if len(set(values)) != len(values):
                raise ValueError(f"{name} has duplicates: {values}")
            object.__setattr__(self, name, values)
        if not self.agents:
            raise ValueError("no agents to run")
        if not (self.maps or self.corridor_seeds):
            raise ValueError("no scenarios to run")
        low = [s for s in self.corridor_seeds if int(s) < FIRST_HELD_OUT_SEED]
        if low:
            raise ValueError(
                f"corridor seeds {low} are below 2**31 = {FIRST_HELD_OUT_SEED}: the training env may "
                "draw them, so they are not held out"
            )
        object.__setattr__(self, "corridor_seeds", tuple(int(s) for s in self.corridor_seeds))
        cus = tuple(float(c) for c in self.cu_robots)
        if not cus or any(not (c >= 0.0) for c in cus):
            raise ValueError(f"cu_robots must be fractions >= 0, got {self.cu_robots}")
        object.__setattr__(self, "cu_robots", cus)
        for name in ("seeds", "lcu_stride"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        try:
            json.dumps(self.env_kwargs)
        except TypeError as exc:
            raise ValueError(f"env_kwargs must be JSON values: {exc}") from None
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))

    @classmethod
    def default(cls, agents: tuple[str, ...] | None = None) -> BenchConfig:
        """The quick sweep of ``cuf-gym bench``: both shipped maps and two held-out
        corridors x ``cu_robot`` in {0.1, 0.2, 0.4} x 2 seeds (24 episodes per agent,
        every start kind among them), the exact LCU at every 4th pose; ``agents`` default
        to every registered agent but the slowest planners, :data:`FULL_ONLY`."""
        default = tuple(a for a in _all_agents() if a not in FULL_ONLY)
        return cls(agents=default if agents is None else tuple(agents), lcu_stride=4)

    @classmethod
    def full(cls, agents: tuple[str, ...] | None = None) -> BenchConfig:
        """The whole sweep of ``cuf-gym bench --full``: both shipped maps and ten held-out
        corridors x ``cu_robot`` in {0.1, 0.2, 0.4} x 10 seeds (360 episodes per agent)."""
        return cls(
            agents=_all_agents() if agents is None else tuple(agents),
            corridor_seeds=HELD_OUT_CORRIDOR_SEEDS,
            seeds=10,
        )

    def select(
        self,
        agents: tuple[str, ...] | None = None,
        scenarios: tuple[str, ...] | None = None,
        seeds: int | None = None,
    ) -> BenchConfig:
        """A copy restricted to some agents and scenarios, or with another seed count
        (``None`` keeps the field). ``scenarios`` are shipped names and
        ``corridor-<seed>`` labels. Raises ``ValueError`` naming what is unknown."""
        changes: dict[str, Any] = {}
        if agents is not None:
            known = agent_specs()
            unknown = [a for a in agents if a not in known]
            if unknown:
                raise ValueError(f"unknown agents {unknown}; known: {', '.join(known)}")
            changes["agents"] = tuple(agents)
        if scenarios is not None:
            shipped = cuf_scenarios.names()
            maps, corridors = [], []
            for label in scenarios:
                if label.startswith(CORRIDOR_PREFIX) and label[len(CORRIDOR_PREFIX) :].isdigit():
                    corridors.append(int(label[len(CORRIDOR_PREFIX) :]))
                elif label in shipped:
                    maps.append(label)
                else:
                    raise ValueError(
                        f"unknown scenario {label!r}; use {', '.join(shipped)} or corridor-<seed> "
                        f"(seed >= 2**31, e.g. {CORRIDOR_PREFIX}{FIRST_HELD_OUT_SEED})"
                    )
            changes.update(maps=tuple(maps), corridor_seeds=tuple(corridors))
        if seeds is not None:
            changes["seeds"] = seeds
        return replace(self, **changes)

    @property
    def scenarios(self) -> tuple[str, ...]:
        """Scenario labels: the maps, then ``corridor-<seed>`` per held-out seed."""
        return self.maps + tuple(f"{CORRIDOR_PREFIX}{s}" for s in self.corridor_seeds)

    @property
    def n_episodes(self) -> int:
        """Episodes in the sweep."""
        return len(self.agents) * len(self.scenarios) * len(self.cu_robots) * self.seeds

    def to_dict(self) -> dict[str, Any]:
        """The configuration as JSON values (lists for tuples)."""
        return json.loads(json.dumps(asdict(self)))

    def fingerprint(self, specs: Mapping[str, AgentSpec] | None = None) -> str:
        """A stable 16-hex-digit hash of :meth:`to_dict`, the ``cuf_gym`` version, the
        agents' :attr:`~.registry.AgentSpec.identity` (a policy's training metadata), the
        content of every shipped or file scenario (so an edited map does not resume the
        old map's results), the LCU field (the shipped templates' values,
        :func:`cuf_gym.lcu.templates.shipped_templates_hash`) and the envs the agents run
        on (each env id and its :func:`cuf_gym.envs.fingerprint.env_fingerprint` with
        :attr:`env_kwargs`, computed once per process): a results file is only resumed by
        a run with the same fingerprint. Corridors are fixed by their seed and the version.

        :param specs: the agents by name (default :func:`~.registry.agent_specs`).
        """
        specs = agent_specs() if specs is None else specs
        mine = [specs[a] for a in self.agents if a in specs]
        kwargs = json.dumps(self.env_kwargs, sort_keys=True)
        maps = {
            label: cuf_scenarios.load(label).to_dict()
            for label in self.scenarios
            if not label.startswith(CORRIDOR_PREFIX)
        }
        blob = json.dumps(
            {
                "config": self.to_dict(),
                "cuf_gym": __version__,
                "agents": {s.name: s.identity for s in mine},
                "maps": maps,
                "field": shipped_templates_hash(),
                "envs": {env_id: _env_version(env_id, kwargs) for env_id in sorted({s.env_id for s in mine})},
            },
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _all_agents() -> tuple[str, ...]:
    return tuple(agent_specs())


@functools.cache
def _env_version(env_id: str, env_kwargs: str) -> str:
    """:func:`~cuf_gym.envs.fingerprint.env_fingerprint` of ``env_id`` with the JSON
    ``env_kwargs``, once per process (a scripted rollout of a fraction of a second)."""
    return env_fingerprint(env_id, json.loads(env_kwargs))
