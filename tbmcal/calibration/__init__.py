"""Calibration: parameter space, objectives and metrics, optimizers, evaluation log, results."""
