"""The RL study: every variant trained with several seeds on today's env, selected on
validation corridors, tested once on held-out corridors, and reported with the statistics
of Agarwal et al. (NeurIPS 2021): interquartile means over runs x tasks with stratified
bootstrap intervals, performance profiles and probabilities of improvement.

``python -m benchmarks.rl_study train`` trains the runs that are missing (one folder per
run under ``benchmarks/rl_study/runs/<variant>/seed<k>/``, so an interrupted sweep resumes
from the runs already there), ``evaluate`` evaluates every run on the validation and test
tasks, ``report`` writes ``docs/rl_study.md`` and its figures, ``ship`` copies each
variant's run chosen on the validation set to ``agents/rl/policies/<variant>``.
"""
