"""Calibration: a measured bias-extension (or picture-frame) curve turned into a shear law.

- :mod:`.data`: reading and checking the measured curves (CSV, force [N] against displacement
  [mm]);
- :mod:`.energy`: the benchmark's energy method (pin-jointed zones, Cao et al. 2008) — from a
  bias-extension force to the normalised shear force F_sh(γ) and back, for any specimen;
- :mod:`.fitting`: the fitted law's knots, the least squares and the digitising-noise
  uncertainty;
- :mod:`.inverse`: the FE inverse analysis (least squares over bias-extension runs);
- :mod:`.cli`: ``fabric-dolfinx fit``.
"""
