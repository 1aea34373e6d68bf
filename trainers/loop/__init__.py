"""The round loop every reduction shares: budget, rounds, best round, evaluation, logs, files."""
