"""The public import paths that existed before the module splits keep working.

``gbmpc.model``, ``gbmpc.transition``, ``gbmpc.simulate`` and ``gbmpc.baselines.nmpc`` became
packages (and ``gbmpc.kernels`` a re-export of ``gbmpc.model.kernels``); every
name listed here was importable from the old module and must stay importable from the same path
(other code, the README and users import them).
"""

from __future__ import annotations

import importlib

import pytest

OLD_PUBLIC = {
    "gbmpc.model": [
        "BipedParams",
        "Biped",
        "ImpactResult",
        "GroundReaction",
        "MIRROR",
        "MIRROR_U",
        "MODES",
        "IMPACTS",
        "mirror",
        "check_mode",
        "check_impact",
        "check_vector",
    ],
    "gbmpc.kernels": [
        "PARAM_NAMES",
        "param_vector",
        "mass_matrix_L",
        "bias_L",
        "mass_matrix_L_reference",
        "bias_L_reference",
    ],
    "gbmpc.transition": [
        "hermite_coefficients",
        "cubic",
        "midpoint_cost",
        "exact_cost",
        "ModeInvariance",
        "mode_invariance",
        "swing_height_derivatives",
        "realtime_input",
        "check_weight",
        "MEASURED",
    ],
    "gbmpc.simulate": [
        "FallCriteria",
        "Push",
        "ImpactEvent",
        "PushEvent",
        "Sample",
        "Trajectory",
        "simulate",
        "push_jacobian",
        "apply_push",
        "FAILURES",
        "FAIL_HIP",
        "FAIL_BODY",
        "FAIL_KNEE",
        "FAIL_SWING",
        "FAIL_NORMAL",
        "FAIL_COP",
        "FAIL_FRICTION",
        "FAIL_IMPACT",
        "FAIL_NOLIFT",
    ],
}


@pytest.mark.parametrize(
    ("module", "name"), [(m, n) for m, names in OLD_PUBLIC.items() for n in names]
)
def test_old_public_name_still_importable(module, name):
    mod = importlib.import_module(module)
    assert name in mod.__all__, f"{name} missing from {module}.__all__"
    obj = getattr(mod, name)
    # a function or class keeps a defining module inside the old package (gbmpc.kernels is a
    # re-export of gbmpc.model.kernels)
    home = "gbmpc.model" if module == "gbmpc.kernels" else module
    owner = getattr(obj, "__module__", home)
    assert owner == home or owner.startswith(home + "."), (name, owner)


NMPC_PUBLIC = [
    "NMPCOptions",
    "Motion",
    "SymbolicModel",
    "symbolic_model",
    "NMPCProblem",
    "SolveResult",
    "NMPCController",
    "load_motion",
    "stand_motion",
    "cache_dir",
]


@pytest.mark.parametrize("name", NMPC_PUBLIC)
def test_old_nmpc_name_still_importable(name):
    pytest.importorskip("casadi")
    mod = importlib.import_module("gbmpc.baselines.nmpc")
    assert name in mod.__all__
    assert getattr(mod, name).__module__.startswith("gbmpc.baselines.nmpc")


def test_function_names_are_not_shadowed_by_submodules():
    # the package attribute is the function, not a submodule of the same name
    import gbmpc.simulate
    import gbmpc.transition

    assert callable(gbmpc.transition.cubic) and gbmpc.transition.cubic.__name__ == "cubic"
    assert callable(gbmpc.simulate.simulate) and gbmpc.simulate.simulate.__name__ == "simulate"
    assert gbmpc.transition.realtime_input.__name__ == "realtime_input"


def test_failure_names_are_the_printed_strings():
    from gbmpc.simulate import FAILURES, Failure

    # the strings the summaries and JSON files have always carried (spelled out, not derived)
    expected = [
        "hip below threshold",
        "torso angle beyond limit",
        "knee through the ground",
        "swing foot through the ground",
        "normal force not positive",
        "CoP outside the foot",
        "friction cone exceeded",
        "non-physical impact",
        "trailing foot does not lift",
    ]
    assert list(FAILURES) == expected
    assert [f"{f}" for f in Failure] == expected
    assert [str(f) for f in Failure] == expected
    assert Failure("CoP outside the foot") is Failure.COP
