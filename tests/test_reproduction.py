"""decoupled reproduce: rows, the deviation definition, the report, and the command."""

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from decoupled import paper
from decoupled.cli import main
from decoupled.reproduction import experiment, rows
from decoupled.reproduction.deviation import torque_deviation
from decoupled.reproduction.report import outside_tolerance
from decoupled.simulation import Trace
from decoupled.systems.bang_bang import BangBangProfile

ROOT = Path(__file__).resolve().parents[1]


def test_rows_follow_the_papers_tables():
    printed = paper.tables()
    for table, our_rows in rows.table_rows().items():
        assert [r.printed for r in our_rows] == [
            {m: p[m] for m in rows.METRICS} for p in printed[table]["rows"]]
        for r, p in zip(our_rows, printed[table]["rows"]):
            assert all(p[k] == v for k, v in r.fields.items())
    assert len(rows.all_rows()) == 29


def test_section4_rows_use_the_true_and_design_inertias():
    table5 = rows.table_rows()["table5_friction"]
    by = {(r.robot, r.controller): r for r in table5}
    assert by[("2r", "mrac")].plant_inertia == 0.5 and by[("2r", "mrac")].design_inertia == 0.4
    assert by[("3r", "lqr")].plant_inertia == 72.0 and by[("3r", "lqr")].friction_scale == 30.0
    assert by[("3r", "twisting")].tolerance == rows.TWISTING_TOLERANCE


def _trace(t, control, profile):
    theta, theta_dot, _ = profile.sample(t)
    return Trace(time=t, theta=theta, theta_dot=theta_dot, theta_desired=theta,
                 theta_dot_desired=theta_dot, control=control)


def test_torque_deviation_on_a_known_signal():
    # Ideal ±I·a; the torque rises linearly over 2 ms after each switch, overshoots by
    # 0.05 N·m and settles to ideal + 0.02 N·m. After the rise: max deviation 0.05.
    profile, inertia = BangBangProfile(0.0, 1.0, 1.0), 0.5
    ideal_level = inertia * profile.acceleration
    t = np.linspace(0.0, 1.0, 20001)
    ideal = inertia * profile.sample(t)[2]
    control = np.empty_like(t)
    for start, sign in ((0.0, 1.0), (0.5, -1.0)):
        local = t - start
        inside = (t >= start) & (t < start + 0.5)
        before = ideal_level if start else 0.0   # the settled torque before the switch
        target = sign * ideal_level
        rise = np.clip(local / 2e-3, 0, 1)
        bump = 0.05 * np.exp(-np.maximum(local - 2e-3, 0) / 5e-3) * (local >= 2e-3)
        control[inside] = (before + (target - before) * rise
                           + np.sign(target) * (bump + 0.02 * (local >= 2e-3)))[inside]
    control[-1] = control[-2]
    d = torque_deviation(_trace(t, control, profile), profile, inertia)
    assert d.value == pytest.approx(0.07, rel=1e-3)
    assert d.at_time == pytest.approx(2e-3, abs=1e-4)
    assert [r for r in d.rise_times] == pytest.approx([2e-3, 2e-3], abs=1e-4)
    np.testing.assert_allclose(d.difference, control - ideal)


def test_torque_deviation_with_friction_starts_the_rise_after_rest():
    # The same rising torque against an ideal that includes friction: at rest
    # (t = 0) the ideal is friction's limit in the motion's direction, so the
    # rise still ends at the end of the 2 ms ramp, not at the first sample
    # (sign(0) = 0 would make the ideal jump by the static friction there).
    from decoupled.systems.friction import StribeckParameters

    profile, inertia = BangBangProfile(0.0, 1.0, 1.0), 0.5
    t = np.linspace(0.0, 1.0, 20001)
    level = inertia * profile.acceleration
    control = level * np.clip(t / 2e-3, 0, 1)
    friction = StribeckParameters()
    d = torque_deviation(_trace(t, control, profile), profile, inertia, friction=friction)
    assert d.rise_times[0] == pytest.approx(2e-3, abs=1e-4)
    at_rest = friction.torque(np.array([1e-12]))[0]
    assert d.difference[0] == pytest.approx(-level - at_rest)


def test_outside_tolerance_names_rows_and_metrics():
    document = {"_about": "", "table4_uncertainty": {"rows": [
        {"robot": "2R", "controller": "lqr", "within_tolerance": True},
        {"robot": "3R", "controller": "mrac", "within_tolerance": False,
         "outside_tolerance": ["ise"], "relative_difference": {"ise": 0.05},
         "tolerance": {"ise": 0.01}}]}}
    assert outside_tolerance(document) == [
        "table4_uncertainty [robot 3R, controller mrac]: ise +5.00 % (tolerance 1 %)"]


def test_an_experiment_exits_1_when_a_row_is_outside_tolerance(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(rows, "MRAC_TOLERANCE", {"ise": 1e-12, "joule": 1e-12, "max_torque": 1})
    monkeypatch.setitem(rows.TOLERANCES, "mrac", rows.MRAC_TOLERANCE)
    status = experiment.main(name="t4", description="", tables=("table4_uncertainty",),
                             argv=["--out", str(tmp_path), "--jobs", "1"])
    assert status == 1
    assert "**no: ise, joule**" in capsys.readouterr().out


def test_experiment_script_runs_on_its_own(tmp_path):
    done = subprocess.run([sys.executable, str(ROOT / "experiments" / "table4_uncertainty.py"),
                           "--out", str(tmp_path), "--jobs", "2"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Table IV" in done.stdout and "| 3R | mrac |" in done.stdout
    assert len(list((tmp_path / "figures").glob("fig1[6-9]_*.png"))) == 4


def test_out_must_be_a_folder(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("")
    assert main(["reproduce", "--out", str(target)]) == 2
    assert "is not a folder" in capsys.readouterr().err


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    status = main(["reproduce", "--out", str(out), "--quiet"])
    return status, out


def test_reproduce_writes_everything_and_passes(reproduced):
    status, out = reproduced
    assert status == 0
    figures = sorted(p.name for p in (out / "figures").iterdir())
    numbers = sorted({int(name[3:5]) for name in figures if name.startswith("fig")})
    assert numbers == list(range(1, 26))
    assert "overview_kr16.png" in figures
    assert all((out / "figures" / f).stat().st_size > 10_000 for f in figures)
    for controller in ("lead", "lqr", "mrac", "twisting"):
        assert (out / "diagrams" / f"{controller}_loop.dot").read_text().startswith("digraph")
        if shutil.which("dot"):
            assert (out / "diagrams" / f"{controller}_loop.svg").exists()
    assert not [p for p in out.rglob(".*")], "temporary files left behind"


def test_tables_json_mirrors_the_papers_file(reproduced):
    _, out = reproduced
    ours = json.loads((out / "tables.json").read_text())
    printed = paper.tables()
    assert [k for k in ours if k != "_about"] == list(printed)
    for table, entry in printed.items():
        assert len(ours[table]["rows"]) == len(entry["rows"])
        for mine, theirs in zip(ours[table]["rows"], entry["rows"]):
            for key, value in theirs.items():
                if key in ("ise", "joule", "max_torque", "value"):
                    assert mine["paper"][key] == value
                else:
                    assert mine[key] == value
            if table != "twisting_torque_deviation":
                assert mine["ise_paper"] == pytest.approx(mine["ise"] / mine["paper_step"])
                diff = mine["relative_difference"]["joule"]
                assert diff == pytest.approx(mine["joule"] / theirs["joule"] - 1)
                assert mine["within_tolerance"] is True
    assert math.isclose(ours["table4_uncertainty"]["rows"][0]["paper_step"], 1e-4)


def test_report_has_every_table_the_findings_and_the_figures(reproduced):
    _, out = reproduced
    text = (out / "report.md").read_text()
    assert "**29 of 29 rows within tolerance**" in text
    for heading in ("Table II", "Table III", "Section 3.3", "Table IV", "Table V",
                    "Section 4.2", "Findings"):
        assert f"## {heading}" in text
    for figure in (out / "figures").iterdir():
        assert f"(figures/{figure.name})" in text
        # Each figure is followed by its caption.
        after = text.split(f"(figures/{figure.name})", 1)[1].lstrip("\n")
        assert after.startswith(("*Fig. ", "*The project in one picture"))
    assert "ISE 0.00034135" in text or "printed +τf" in text


def test_report_links_dot_sources_as_such_when_dot_is_missing():
    from decoupled.reproduction.report import diagram_section

    files = ["diagrams/lqr_loop.dot", "diagrams/lead_loop.dot"]
    text = "\n".join(diagram_section(files, rendered=False))
    assert "`dot` was not found, so the diagrams were not rendered" in text
    assert "- [diagrams/lqr_loop.dot](diagrams/lqr_loop.dot) (DOT source)" in text
    rendered = "\n".join(diagram_section(
        ["diagrams/lqr_loop.dot", "diagrams/lqr_loop.png", "diagrams/lqr_loop.svg"], True))
    assert ("- lqr loop: [SVG](diagrams/lqr_loop.svg) · [PNG](diagrams/lqr_loop.png) · "
            "[DOT source](diagrams/lqr_loop.dot)") in rendered


def test_diagram_task_without_dot_writes_the_source_and_says_so(tmp_path, monkeypatch):
    import decoupled.diagrams
    from decoupled.reproduction.runner import plan, run_task

    monkeypatch.setattr(decoupled.diagrams, "dot_available", lambda: False)
    task = next(t for t in plan() if t.key == "diagram_lqr")
    (tmp_path / "diagrams").mkdir()
    _, _, payload = run_task(task, tmp_path)
    assert payload == {"files": ["diagrams/lqr_loop.dot"], "rendered": False}


def test_a_figure_without_a_caption_is_refused():
    from decoupled.reproduction.report import build_report

    with pytest.raises(ValueError, match=r"figures without a caption: fig05_x\.png"):
        build_report({}, {}, {}, figures=["fig05_x.png"], diagrams=[], wall_time=1.0,
                     workers=1, captions={})


def test_every_figure_has_the_papers_caption():
    from decoupled.reproduction import arm_figures, figures

    assert sorted(figures.PAPER_CAPTIONS) == list(range(1, 26))
    assert arm_figures.arm_figure_caption(4).startswith(
        "Fig. 4. Paper: “With relocated actuators.” Ours: kr16_decoupled")
    for key, number in (("profile", 5), ("bode", 6), ("friction", 15)):
        assert figures.static_caption(key).startswith(f"Fig. {number}. Paper: ")
    assert "427.7 rad/s with 47.8°" in figures.static_caption("bode")


def test_clipped_peaks_are_found_per_excursion():
    from decoupled.reproduction.figures import _clipped_peaks

    t = np.arange(8.0)
    values = np.array([0.0, 5.0, 9.0, 1.0, 0.0, -7.0, -3.0, 0.5])
    assert _clipped_peaks(t, values, 2.5) == [(2.0, 9.0), (5.0, -7.0)]


@pytest.mark.parametrize("model, coupled", [("kr16_original", True),
                                            ("kr16_decoupled", False)])
def test_the_overviews_figure_accuracy_draws_the_tight_runs_curves(model, coupled):
    """The overview integrates at a figure's accuracy (RK3 at 1e-4); its
    tracking errors stay within 1e-3 of their range of a run 100× tighter."""
    from decoupled.integration import Integration
    from decoupled.reproduction.arm_figures import OVERVIEW_CONTROLLER, overview_trace
    from decoupled.validation import build_decoupled_loop, simulate_arm

    def loop():
        return build_decoupled_loop(model, OVERVIEW_CONTROLLER, gains="3r",
                                    allow_coupled=coupled)

    drawn = overview_trace(loop())
    tight = simulate_arm(loop=loop(), config=Integration("runge_kutta3", 1e-6).config()).trace
    error = drawn.phi - drawn.phi_desired
    tight_error = np.array([np.interp(drawn.time, tight.time, row)
                            for row in tight.phi - tight.phi_desired])
    assert np.abs(error - tight_error).max() < 1e-3 * np.abs(tight_error).max()


def test_the_readmes_summary_is_a_fresh_runs(reproduced):
    """README's rows-within-tolerance, largest differences and Tables IV/V are
    this run's (``python experiments/readme_tables.py`` rewrites them)."""
    from decoupled.reproduction.report import summary_markdown

    _, out = reproduced
    readme = (ROOT / "README.md").read_text()
    begin, end = "<!-- reproduce-summary: begin -->\n", "\n<!-- reproduce-summary: end -->"
    block = readme[readme.index(begin) + len(begin):readme.index(end)]
    assert block == summary_markdown(json.loads((out / "tables.json").read_text())), \
        "README's reproduction summary is stale: run python experiments/readme_tables.py"


def _legend_lies_below_every_axes(fig):
    """The figure's one legend, drawn, lies entirely below all of its axes."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    assert not any(ax.get_legend() for ax in fig.axes)  # none inside a panel
    (legend,) = fig.legends
    top = legend.get_window_extent(renderer).y1
    assert top < min(ax.get_tightbbox(renderer).y0 for ax in fig.axes)


@pytest.mark.parametrize("robot", ["2r", "3r"])
def test_the_deviation_figures_legend_covers_no_data(tmp_path, monkeypatch, robot):
    import decoupled.plotting
    from decoupled.reproduction.figures import draw_deviation_figure
    from decoupled.scenarios import PAPER_PROFILE, arm
    from decoupled.simulation import simulate

    a = arm(robot)
    run = simulate(controller=a.twisting, plant_inertia=a.uncertain_inertia,
                   design_inertia=a.design_inertia, friction=a.friction,
                   profile=PAPER_PROFILE, record=True)
    deviation = torque_deviation(run.trace, PAPER_PROFILE, a.uncertain_inertia)
    figures = []
    monkeypatch.setattr(decoupled.plotting, "save", lambda fig, path, **k: figures.append(fig))
    draw_deviation_figure(run.trace, deviation, robot=robot, plant_inertia=a.uncertain_inertia,
                          design_inertia=a.design_inertia, friction_scale=a.friction_scale,
                          controller=a.twisting, folder=tmp_path)
    _legend_lies_below_every_axes(figures[0])
    # The spikes' labels (Fig. 24: "-3.14 N·m at t = 0.000 s") are inside the top axes.
    top = figures[0].axes[0]
    labels = [t for t in top.texts if "N·m at t =" in t.get_text()]
    assert len(labels) == 2
    box = top.get_window_extent()
    for label in labels:
        extent = label.get_window_extent()
        assert box.x0 <= extent.x0 and extent.x1 <= box.x1, label.get_text()
    decoupled.plotting.plt.close(figures[0])


@pytest.mark.parametrize("script", ["table2_lead_2r", "table3_lead_3r", "table4_uncertainty",
                                    "table5_friction", "lqr_section3", "static_figures"])
def test_each_experiment_script_runs(tmp_path, script):
    """The scripts in experiments/ run as their README says (table5_friction
    named extra runs the plan no longer had and ended in a KeyError)."""
    done = subprocess.run([sys.executable, str(ROOT / "experiments" / f"{script}.py"),
                           "--out", str(tmp_path / script), "--jobs", "2"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Traceback" not in done.stderr
    assert "runs in" in done.stdout


def test_an_experiment_naming_an_unknown_task_says_so(tmp_path):
    with pytest.raises(ValueError, match="x: no such task: nope"):
        experiment.main(name="x", description="x", extras=("nope",),
                        argv=["--out", str(tmp_path)])


@pytest.mark.parametrize("printed, bound", [(0.0021, 0.5e-4 / 0.0021), (3.6289, 0.5e-4 / 3.6289),
                                            (0.118, 0.5e-3 / 0.118), (364.0, 0.5 / 364)])
def test_print_precision_is_half_the_last_printed_digit(printed, bound):
    from decoupled.reproduction.report import print_precision

    assert print_precision(printed) == pytest.approx(bound)
