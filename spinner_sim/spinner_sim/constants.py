"""The bath's and the model's physical constants, in the model's units (g, mm, s); import-light.

Kept apart from :mod:`spinner_sim.wave_force` (which re-exports them) so that validating a
run description does not load scipy.special.
"""

RHO_G_MM3 = 0.0011495  # bath density, 1149.5 kg/m^3 (paper Appendix A; MODEL_NOTES table)
SIGMA_G_S2 = 67.0  # surface tension, 0.067 N/m (paper Appendix A; MODEL_NOTES table)
MU_G_MM_S = 0.01  # dynamic viscosity, 0.01 Pa s = 0.01 g/(mm s) (MODEL_NOTES table)
ALPHA = 0.15  # wave-amplitude prefactor, F_0 = alpha m gamma (paper, model section and Appendix B)
G_MM_S2 = 9810.0  # gravity as used by the authors' code (MODEL_NOTES table)
