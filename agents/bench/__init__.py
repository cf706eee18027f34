"""The benchmark behind ``cuf-gym bench``: agents x scenarios x ``cu_robot`` x seeds.

- :mod:`.config`: :class:`BenchConfig` (what a run covers, its presets, its fingerprint);
- :mod:`.registry`: :class:`AgentSpec`, :func:`agent_specs` (the agents by name),
  :func:`policy_specs` (a policy folder's entries, for ``run(..., agents=...)``);
- :mod:`.episode`: :func:`run_record` (one episode, one JSON record);
- :mod:`.runner`: :func:`run` (all episodes on all cores, resumable and checked JSON
  Lines file, one writer at a time; your own agents beside the shipped ones);
- :mod:`.report`: :func:`write_report` (``summary.md`` and the plots).
"""

from .config import BenchConfig
from .registry import AgentSpec, agent_specs, policy_specs
from .report import write_report
from .runner import read_results, run

__all__ = ["AgentSpec", "BenchConfig", "agent_specs", "policy_specs", "read_results", "run", "write_report"]
