"""Regenerate the ablation table of docs/controller.md, section 5 (paper scenario, 200 s).

Run from the repository root: ``.venv/bin/python docs/ablation.py`` (about 20 s). Each row is an
``auv-ftc sim`` run of the paper scenario with the variant and ``--set`` overrides shown.
"""

from __future__ import annotations

from collections.abc import Sequence

from auv_ftc_ros.builders.offline import configure, run_offline
from auv_ftc_ros.builders.scenario import Scenario

PAPER_STEPS = [
    ("paper (as printed)", "paper", []),
    ("paper + `integrator=implicit`", "paper", ["integrator=implicit"]),
    (
        "paper + implicit + `mu_max=[2000,1500]`",
        "paper",
        ["integrator=implicit", "mu_max=[2000.0,1500.0]"],
    ),
    (
        "... + `gain_scaling=output`",
        "paper",
        ["integrator=implicit", "mu_max=[2000.0,1500.0]", "gain_scaling=output"],
    ),
    (
        "... + `nn_input=ref_velocity`, `nn_width=0.7`",
        "paper",
        [
            "integrator=implicit",
            "mu_max=[2000.0,1500.0]",
            "gain_scaling=output",
            "nn_input=ref_velocity",
            "nn_width=0.7",
        ],
    ),
    ("... + `alpha_bound=3.9` = **practical**", "practical", []),
]
PRACTICAL_CHANGES = [
    ("practical, `integrator=euler`", ["integrator=euler"]),
    ("practical, `mu_max=[0,0]`", ["mu_max=[0.0,0.0]"]),
    ("practical, `gain_scaling=none`", ["gain_scaling=none"]),
    ("practical, `gain_scaling=estimate`", ["gain_scaling=estimate"]),
    ("practical, `nn_input=raw_velocity`", ["nn_input=raw_velocity"]),
    ("practical, `nn_width=0.5`", ["nn_width=0.5"]),
    ("practical, `yaw_damping=0` (section 8)", ["yaw_damping=0.0"]),
]
BASELINE_ROWS = [
    ("baseline (defaults, logarithmic quantizer)", []),
    ("baseline, `yaw_damping=0` (section 6)", ["controller.baseline.yaw_damping=0.0"]),
]
CHAIN_CHANGES = [
    ("practical, quantizer `logarithmic`", ["actuator_channel.quantizer.type=logarithmic"]),
    ("practical, quantizer `none`", ["actuator_channel.quantizer.type=none"]),
]


def row(
    label: str,
    variant: str | None,
    options: Sequence[str],
    raw: Sequence[str] = (),
    controller: str = "fxtnn",
) -> str:
    """One markdown row from one run."""
    sets = [f"controller.options.{o}" for o in options] + list(raw)
    m = run_offline(configure(Scenario.load("paper"), controller, variant, None, sets)).metrics
    if m["diverged"]:
        return f"| {label} | diverged at {m['diverged_at_s']:.3g} s | | | | | |"
    settle = "never" if m["settle_time_s"] is None else f"{m['settle_time_s']:.2f}"
    sw = m["quantizer_switches"]
    return (
        f"| {label} | {m['rms_error_m']:.3g} | {settle} | {m['max_error_post_fault_m']:.3g} | "
        f"{m['peak_surge_speed_m_s']:.2f} | {m['peak_yaw_rate_rad_s']:.2f} | {sw['u']}/{sw['r']} |"
    )


def main() -> None:
    """Print the table."""
    print(
        "| run | rms (m) | settle (s) | max post-fault (m) | peak u (m/s) | peak r (rad/s) "
        "| switches u/r |"
    )
    print("|---|---|---|---|---|---|---|")
    for label, variant, options in PAPER_STEPS:
        print(row(label, variant, options))
    for label, options in PRACTICAL_CHANGES:
        print(row(label, "practical", options))
    for label, raw in CHAIN_CHANGES:
        print(row(label, "practical", [], raw))
    for label, raw in BASELINE_ROWS:
        print(row(label, None, [], raw, controller="baseline"))


if __name__ == "__main__":
    main()
