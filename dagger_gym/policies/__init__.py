"""Policies beyond SB3's: linear policies and mixtures (reference §4.1, §3.4)."""
