"""Experiment tooling: scenario files, comparisons of methods, the ``qpik`` command and plots."""
