"""Metrics of runs, from results only: below the reports, the sweeps and the tuning that
use them (numbers, no files, no figures).

- :mod:`.drive`: a closed-loop run's flux and speed metrics in its windows
  (:func:`~.drive.drive_metrics`), and their labels;
- :mod:`.extra_states`: an estimator's extra states against their truth;
- :mod:`.failure`: why a run failed its reference (what was observed, the likely
  causes from its settings);
- :mod:`.estimate`: the speed error of an estimate against a measured speed;
- :mod:`.compare`: a comparison cell's metrics, convergence time and verdict.
"""
