"""Particle filters on one shared likelihood: the HPPF and the APF and SIR baselines."""
