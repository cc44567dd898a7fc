"""Analysis above the controller and the plants: survival sweeps and the robustness benchmark.

* :mod:`gbmpc.analysis.survival` -- per-motion push / torso-mass survival by bisection
  (moved from :mod:`gbmpc.controller`);
* :mod:`gbmpc.analysis.perturb` -- controller wrappers that add sensor noise and actuation
  delay, and plant-side model errors (torso mass, friction);
* :mod:`gbmpc.analysis.robustness` -- the robustness benchmark of issue 10 (single-push grid,
  Poisson pushes, model errors), schema ``gbmpc.robustness/1``.
"""

from gbmpc.analysis.survival import Scenario, SurvivalResult, run_scenario, survival_sweep

__all__ = ["Scenario", "SurvivalResult", "run_scenario", "survival_sweep"]
