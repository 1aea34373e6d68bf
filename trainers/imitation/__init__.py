"""Imitation on SB3's ``BaseAlgorithm``: the base of DAgger, BC, SMILe, SEARN and the rest."""
