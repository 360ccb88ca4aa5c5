"""The application layer: what the commands do, on top of config, calibration and report.

``fitting`` (with ``fit_problem``, ``fit_intervals``, ``fit_outputs``, ``fit_result``) runs a
fit; ``commands`` simulate, modal and check; ``sweep`` (``sweep_names``, ``sweep_draws``);
``batch`` plans a batch, ``batch_worker`` calibrates one log, ``batch_executors`` run the
workers, ``batch_tables`` writes summary.csv and drift.csv; ``identify`` the measured modes;
``model_metrics`` the logs seen as a linear system (FRF and modal metrics). The public names
are exported by ``tbmcal`` itself.
"""
