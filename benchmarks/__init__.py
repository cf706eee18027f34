"""The benchmark scripts that measure every figure of the README, one module each; run them
from the repository root as ``python -m benchmarks.<name>`` (``benchmarks.paper`` reproduces
the seed's figures)."""
