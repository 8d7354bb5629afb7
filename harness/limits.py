"""Limits of a run, in one light module (the command line's parser reads them at start-up
without importing fmpy or numpy; harness.simulation.fmu applies them)."""

#: largest number of recorded time points a run may have unless max_rows raises it:
#: 2e6 rows of ~20 columns are ~0.3 GB in fmpy's result array, and more again in CSV
#: writers and plots (a typo like --output-interval 1e-9 must not eat the machine)
DEFAULT_MAX_ROWS = 2_000_000
#: runs of more steps than this show a progress bar (about 2-5 s of FMU time here)
PROGRESS_STEPS = 50_000
#: largest memory [GiB] a Monte Carlo (uncertainty, countermeasure --probability) may hold
#: unless max_memory raises it (harness.analysis.uncertainty.memory_needed: ~100 B per sample
#: and 24 B per sample and speed; 2 GiB is ~8e6 samples on the paper's 8 speeds, the default
#: run is 2000): a typo like --samples 1000000000 must not eat the machine
DEFAULT_MAX_MEMORY_GIB = 2.0
