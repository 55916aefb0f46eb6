"""Calibration: fit a simulated human to the real participants of an imported study.

`fit.calibrate` runs the fit (CMA-ES over `space.FIT_RANGES`, the loss of `loss` over the
per-session summaries of `behaviour`, a resumable `journal`); `report` writes its parameter file,
report, plots and per-session table. ``phri calibrate`` is the command.
"""
