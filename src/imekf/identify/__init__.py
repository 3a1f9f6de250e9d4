"""Motor parameters from test logs: the identification runs of a drive at commissioning.

* :mod:`imekf.identify.runs`: the identification runs as a drive performs them
  (DC test, single-axis standstill test, no-load run, running log), each a
  function that drives imekf's own plant and returns its log;
* :mod:`imekf.identify.circuit`: the inverse-Gamma parameter set the terminals
  determine, estimates with confidence intervals, the leakage split to the
  T circuit of a motor file;
* :mod:`imekf.identify.designed`: the fits of the designed tests;
* :mod:`imekf.identify.running`: least squares on a running log with
  measured speed (state-variable filters);
* :mod:`imekf.identify.session`: logs in, motor out (kinds found from content).
"""
