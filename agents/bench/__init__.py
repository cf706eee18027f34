"""The benchmark behind ``cuf-gym bench``: agents x scenarios x ``cu_robot`` x seeds.

- :mod:`.config`: :class:`BenchConfig` (what a run covers, its presets, its fingerprint);
- :mod:`.registry`: :class:`AgentSpec`, :func:`agent_specs` (the agents by name);
- :mod:`.episode`: :func:`run_record` (one episode, one JSON record);
- :mod:`.runner`: :func:`run` (all episodes on all cores, resumable JSON Lines file);
- :mod:`.report`: :func:`write_report` (``summary.md`` and the plots).
"""
