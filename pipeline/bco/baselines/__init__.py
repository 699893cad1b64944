"""Baselines the paper compares BCO with: BC (true actions), and GAIL, GAIfO and FEM (a learned
reward optimised by TRPO)."""
