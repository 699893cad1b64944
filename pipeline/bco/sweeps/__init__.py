"""Seed sweeps (`bco sweep`): the study's grid expanded into cells (`grid`), each run from the
stage cores (`cells`) as a Ray task (`driver`), aggregated over seeds by `bco.analysis.sweeps`."""
