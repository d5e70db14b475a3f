"""The Slurm engine of the experiment graph (scripts/slurm-submit.py)."""
