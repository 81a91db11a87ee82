"""Where the paper and the physics disagree, each finding computed here.

Every number in a finding comes from this toolkit's own computation (a
simulation, a design function or the redesign), next to what the paper prints.
"""

from __future__ import annotations

import dataclasses
import math

from decoupled import paper
from decoupled.comparison import percent, relative_difference
from decoupled.integration import default_integration
from decoupled.scenarios import PAPER_PHASE_LEADS, PAPER_PROFILE, arm
from decoupled.systems.lead import loop_margins
from decoupled.systems.lqr import lqr_gain


def lead_margins(robot: str) -> list[tuple[float, float, float]]:
    """(φm, real crossover rad/s, real phase margin deg) of the paper's designs."""
    a = arm(robot)
    out = []
    for phi in PAPER_PHASE_LEADS:
        design = dataclasses.replace(a.lead, phase_lead_deg=float(phi)).design(a.design_inertia)
        crossover, margin = loop_margins(design, a.design_inertia)
        out.append((float(phi), crossover, margin))
    return out


def ise_convention(row_results: dict) -> str:
    lines = []
    for key in ("table2_lead_2r/70", "table4_uncertainty/2R/mrac"):
        r = row_results[key]
        printed = r["printed"]["ise"]
        lines.append(f"`{key}`: ∫e²dt = {r['ise']:.5g} rad²·s, the paper prints {printed:.5g}; "
                     f"ratio {printed / r['ise']:.4g} ≈ 1/h with h = {r['paper_step']:g} s")
    return ("**The ISE column is not ∫e²dt.** It is ∫e²dt divided by a sampling step h "
            "(Σe² over samples h apart): h = 1e-5 s for lead, LQR and twisting rows, "
            "1e-4 s for MRAC rows. " + "; ".join(lines) + ". We report both: `ise` in "
            "rad²·s and `ise_paper` = ise / h.")


def lead_rule(margins) -> str:
    """``margins``: :func:`lead_margins` of the 2R designs."""
    a = arm("2r")
    design = a.lead.design(a.design_inertia)
    textbook_k0 = a.design_inertia * design.crossover**2
    (_phi6, w6, pm6), *_ = margins
    w70, pm70 = loop_margins(design, a.design_inertia)
    return (f"**The lead design solves the magnitude condition on the misprinted plant.** "
            f"Eq. (21) prints G(s) = I/s², while the plant is 1/(I s²). The paper's gain "
            f"K0 = {design.gain:g} N·m/rad is ωc²/I (ωc = {design.crossover:g} rad/s, "
            f"I = {a.design_inertia:g} kg·m²); the true plant needs K0 = I ωc² = {textbook_k0:.4g} "
            f"for a crossover at ωc. So φm is the compensator's maximum lead, placed at "
            f"{design.crossover:g} rad/s, not the loop's phase margin: at φm = 70° the loop "
            f"really crosses over at {w70:.4g} rad/s with {pm70:.3g}° of margin, at φm = 6° at "
            f"{w6:.4g} rad/s with {pm6:.3g}° (see the margins table). "
            f"`decoupled simulate --controller lead --lead-rule textbook` designs the textbook "
            f"way.")


def friction_sign(row_results: dict, as_printed: dict) -> str:
    r = row_results["table5_friction/2R/mrac"]
    p = r["printed"]
    ours = (r["ise_paper"], r["max_torque"])
    wrong = (as_printed["ise_paper"], as_printed["max_torque"])
    return (f"**Friction must oppose motion.** Eq. (29) prints I θ̈ = u + τf, which with τf of "
            f"eq. (30) pushes the joint along its motion. Table V's MRAC 2R row with −τf: ISE "
            f"{ours[0]:.5g} ({percent(relative_difference(ours[0], p['ise']))}), "
            f"MT {ours[1]:.5g} N·m ({percent(relative_difference(ours[1], p['max_torque']))}); "
            f"with the printed +τf: ISE {wrong[0]:.5g} "
            f"({percent(relative_difference(wrong[0], p['ise']))}), MT {wrong[1]:.5g} N·m "
            f"({percent(relative_difference(wrong[1], p['max_torque']))}).")


def lqr_3r(row_results: dict) -> str:
    a = arm("3r")
    K = lqr_gain(a.lqr, a.design_inertia)
    printed_K = paper.parameters()["lqr_3r"]["K"]
    r = row_results["section3_lqr_3r/lqr"]
    t_f = PAPER_PROFILE.t_f
    rms = math.sqrt(r["joule"] / t_f)
    return (f"**3R LQR: weights not printed, max torque misprinted.** "
            f"Q = diag({a.lqr.q_position:g}, {a.lqr.q_velocity:g}), R = {a.lqr.r:g} give "
            f"K = [{K[0]:.6g}, {K[1]:.6g}] with Drake's LQR at I = {a.design_inertia:g} kg·m², "
            f"against the printed [{printed_K[0]:g}, {printed_K[1]:g}]. The text prints the max "
            f"torque as 3.64×10⁵ N·m; we get {r['max_torque']:.4g} N·m, and the printed Joule "
            f"value {r['printed']['joule']:g} N²·m²·s itself implies an RMS torque of √(J/tf) ≈ "
            f"{math.sqrt(r['printed']['joule'] / t_f):.4g} N·m (ours {rms:.4g}), so 3.64×10² is "
            f"meant. The 3R lead gain K0 = "
            f"{a.lead.gain:g} N·m/rad is not printed either; it reproduces Table III.")


def redesign() -> str:
    from decoupled.models import kr16

    printed = kr16.paper_printed_redesign()[1]
    moments = sorted(printed.principal_moments(), reverse=True)
    formula = kr16.paper_formula_inertias()
    ours = kr16.redesign()
    inertias = ours.actuator_inertias
    return (f"**The 3R redesign as printed is not a rigid body.** "
            f"Condition (12) with Table I gives "
            f"link 2 the principal moments ({moments[0]:.4g}, {moments[1]:.4g}, {moments[2]:.4g}) "
            f"kg·m²: {moments[0]:.4g} > {moments[1]:.4g} + {moments[2]:.4g} violates the triangle "
            f"inequality, and Drake's parser would only warn and substitute another inertia (we "
            f"parse strictly and reject it). The paper's formulas (15)–(17) on Table I give "
            f"actuator inertias ({formula[0]:.4g}, {formula[1]:.4g}, {formula[2]:.4g}) kg·m²; the "
            f"simulated 57.6 is closest to the second, although the text calls it the first "
            f"link's. Our physically valid redesign (`urdf/kr16_decoupled.urdf`: counterweight "
            f"pairs, link masses with them {', '.join(f'{m:.4g}' for m in ours.masses)} kg) "
            f"has actuator "
            f"inertias ({inertias[0]:.4g}, {inertias[1]:.4g}, {inertias[2]:.4g}) kg·m². "
            f"Tables III–V are reproduced at the paper's 57.6 / 72 kg·m², as printed.")


def twisting_integrators(row_results: dict, extras: dict) -> list[str]:
    """Rows of the twisting integrator-sensitivity table (markdown)."""
    rows = ["| arm | integrator | ISE (paper conv.) | Δ vs paper | Joule | Δ | MT (N·m) | Δ |",
            "|---|---|---|---|---|---|---|---|"]
    for robot in ("2R", "3R"):
        key = robot.lower()
        printed = row_results[f"table5_friction/{robot}/twisting"]["printed"]
        default = default_integration("twisting")
        runs = [(float(k.split("_")[-1]), f"RK3, accuracy {k.split('_')[-1]}", extras[k])
                for k in extras if k.startswith(f"twisting_rk3_{key}_")]
        runs.append((default.accuracy, f"{default.scheme}, accuracy {default.accuracy:g} "
                     "(default)", row_results[f"table5_friction/{robot}/twisting"]))
        runs = [(label, r) for _, label, r in sorted(runs, key=lambda item: -item[0])]
        runs.append(("explicit Euler, fixed 1e-5 s", extras[f"twisting_euler_{key}"]))
        for label, r in runs:
            rows.append(f"| {robot} | {label} | {r['ise_paper']:.5g} | "
                        f"{percent(relative_difference(r['ise_paper'], printed['ise']))} | "
                        f"{r['joule']:.6g} | "
                        f"{percent(relative_difference(r['joule'], printed['joule']))} | "
                        f"{r['max_torque']:.6g} | "
                        f"{percent(relative_difference(r['max_torque'], printed['max_torque']))} |")
    return rows
