"""What no model can beat: the DPMI/APM consistency limit of a target table.

Every model has DPMI = jw APM exactly, so its DPMI phase is its APM phase plus
90 degrees.  Measured tables synthesised from different studies need not obey
this: Table 1's DPMI phase minus 90 degrees differs from its APM phase by up to
28 degrees near 5 Hz.  With the model's phase errors e_A (APM) and e_D (DPMI)
at the N frequencies, e_A - e_D = d, the tables' discrepancy, so the triangle
inequality gives, for any model whatsoever,

    ||e_A|| + ||e_D|| >= ||d||.

With Eq. 13 (``||e|| = (1 - GOF) * S`` where S = sqrt(N - 2) * mean|target|)
this is a bound on the pair of phase GOFs:

    (1 - GOF_apm_phase) * S_apm + (1 - GOF_dpmi_phase) * S_dpmi >= ||d||.

:func:`phase_consistency` computes the terms; :meth:`PhaseConsistency.slack`
tells how much room a pair of required GOFs leaves (negative: impossible).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.fitting.targets import BiodynamicTargets

__all__ = ["PhaseConsistency", "phase_consistency"]


@dataclass(frozen=True)
class PhaseConsistency:
    """The terms of the bound for one target table."""

    discrepancy_deg: np.ndarray
    """d = (DPMI phase - 90) - APM phase of the targets, per frequency, degrees."""
    discrepancy_norm_deg: float
    """||d||, degrees."""
    apm_scale_deg: float
    """S_apm = sqrt(N - 2) * mean |APM phase|, degrees."""
    dpmi_scale_deg: float
    """S_dpmi = sqrt(N - 2) * mean |DPMI phase|, degrees."""

    def slack(self, gof_apm_phase, gof_dpmi_phase):
        """Room left by a pair of phase GOFs: negative means no model can reach both.

        Returns ``(1 - gA) S_apm + (1 - gD) S_dpmi - ||d||`` in degrees.
        """
        return ((1.0 - np.asarray(gof_apm_phase)) * self.apm_scale_deg
                + (1.0 - np.asarray(gof_dpmi_phase)) * self.dpmi_scale_deg - self.discrepancy_norm_deg)

    def best_phase_sum(self) -> float:
        """Largest ``GOF_apm_phase + GOF_dpmi_phase`` any model can reach.

        All the unavoidable error goes on the curve with the larger scale S:
        ``2 - ||d|| / max(S_apm, S_dpmi)``.
        """
        return 2.0 - self.discrepancy_norm_deg / max(self.apm_scale_deg, self.dpmi_scale_deg)

    def best_equal_margin(self, required_apm_phase: float, required_dpmi_phase: float) -> float:
        """Largest common margin m with GOFs ``required + m`` on both curves that the bound allows."""
        room = (1.0 - required_apm_phase) * self.apm_scale_deg + (1.0 - required_dpmi_phase) * self.dpmi_scale_deg
        return (room - self.discrepancy_norm_deg) / (self.apm_scale_deg + self.dpmi_scale_deg)


def phase_consistency(targets: BiodynamicTargets) -> PhaseConsistency:
    """The DPMI/APM phase consistency terms of ``targets``."""
    pa, pd = targets.phase_deg["apm"], targets.phase_deg["dpmi"]
    d = (pd - 90.0) - pa
    root = np.sqrt(pa.size - 2)
    return PhaseConsistency(d, float(np.linalg.norm(d)), float(root * np.mean(np.abs(pa))),
                            float(root * np.mean(np.abs(pd))))
