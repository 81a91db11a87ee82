"""Bad input anywhere gives one line naming the problem and exit 2, and writes nothing."""

import os
import stat
import subprocess

import pytest

from decoupled.cli import main
from decoupled.models.bundled import bundled_path


def _one_line(capsys, message):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert message in err, err


# ------------------------------------------------------------------ URDF files ---

def test_a_fifo_a_device_a_link_loop_and_a_folder_are_not_urdfs(tmp_path, capsys):
    fifo = tmp_path / "arm.urdf"
    os.mkfifo(fifo)
    loop_a, loop_b = tmp_path / "a.urdf", tmp_path / "b.urdf"
    loop_a.symlink_to(loop_b)
    loop_b.symlink_to(loop_a)
    for path, message in ((fifo, "is a FIFO, not a URDF file"),
                          ("/dev/null", "is a device, not a URDF file"),
                          (loop_a, "a loop of symbolic links"),
                          (tmp_path, "is a directory, not a URDF file"),
                          (tmp_path / "missing.urdf", "no such file")):
        assert main(["check", str(path)]) == 2
        _one_line(capsys, message)


def _variant(tmp_path, old, new, name="variant.urdf"):
    text = bundled_path("2r_decoupled").read_text()
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


def test_inverted_joint_limits_name_the_joint(tmp_path, capsys):
    path = _variant(tmp_path, 'lower="-2.96705972839" upper="2.96705972839"',
                    'lower="2" upper="-2"')
    assert main(["check", str(path)]) == 2
    _one_line(capsys, "joint 'joint_1': lower limit 2 is above upper limit -2")


@pytest.mark.parametrize("old, new, message", [
    ('velocity="6.28318530718"', 'velocity="-1"', "velocity limit -1 is negative"),
    ('effort="10"', 'effort="ten"', 'limit effort="ten" is not a number'),
])
def test_other_bad_limits(tmp_path, capsys, old, new, message):
    assert main(["check", str(_variant(tmp_path, old, new))]) == 2
    _one_line(capsys, message)


def test_entities_are_refused_rather_than_read_two_ways(tmp_path, capsys):
    text = bundled_path("2r_decoupled").read_text()
    text = text.replace('<robot name="2r_decoupled">',
                        '<!DOCTYPE robot [<!ENTITY nm "arm">]>\n<robot name="&nm;">')
    path = tmp_path / "entity.urdf"
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    _one_line(capsys, "declares a DOCTYPE or entities")


def test_a_massless_link_makes_the_mass_matrix_singular(tmp_path, capsys):
    import re

    text = bundled_path("2r_decoupled").read_text()
    start = text.rfind("<inertial>")
    end = text.find("</inertial>", start)
    block = re.sub(r'mass value="[^"]+"', 'mass value="0"', text[start:end])
    block = re.sub(r'(i[xyz]{2})="[^"]+"', r'\1="0"', block)
    path = tmp_path / "massless.urdf"
    path.write_text(text[:start] + block + text[end:])
    assert main(["check", str(path)]) == 2
    _one_line(capsys, "the mass matrix is singular at q = (0.00, 0.00) deg")


def test_too_many_samples_are_refused_before_any_work(capsys):
    assert main(["check", "2r_decoupled", "--samples", "10000000"]) == 2
    _one_line(capsys, "samples must be at most 100000")


# --------------------------------------------------------------- output files ---

@pytest.mark.parametrize("target, message", [
    ("/proc/x.png", "folder /proc is not writable"),
    ("/dev/full", "it is not a regular file"),
])
def test_unwritable_outputs_are_refused_before_the_run(capsys, target, message):
    assert main(["simulate", "--controller", "lqr", "--plot", target]) == 2
    _one_line(capsys, message)


def test_an_empty_output_folder_is_refused(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--out", ""]) == 2
    _one_line(capsys, "--out needs a folder name")
    assert not list(tmp_path.iterdir())


def test_a_read_only_folder_is_refused_before_the_run(capsys, tmp_path):
    folder = tmp_path / "locked"
    folder.mkdir()
    immutable = subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode == 0
    if not immutable:
        folder.chmod(stat.S_IRUSR | stat.S_IXUSR)
        if os.access(folder, os.W_OK):  # root ignores the mode bits
            pytest.skip("cannot make a folder unwritable here (no chattr, running as root)")
    try:
        assert main(["reproduce", "--out", str(folder)]) == 2
        _one_line(capsys, "is not writable")
        assert not list(folder.iterdir())
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        folder.chmod(stat.S_IRWXU)


# ---------------------------------------------------------- controller designs ---

@pytest.mark.parametrize("argv, message", [
    (["--r", "1e-308"], "LQR design failed for Q = diag(600000, 20000), R = 1e-308"),
    (["--inertia", "1e-308"], "LQR design failed"),
    (["--q", "1e-300", "0", "--r", "1e10"], "LQR design failed"),
])
def test_an_lqr_that_cannot_be_designed_gives_no_result(capsys, argv, message):
    assert main(["simulate", "--controller", "lqr", "--json", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and message in captured.err


def test_an_actuator_map_that_double_precision_cannot_invert_is_named(tmp_path, capsys):
    text = bundled_path("kr16_decoupled").read_text()
    old = '<decoupled:joint name="joint_3" coefficient="1"/>'
    assert text.count(old) == 1
    path = tmp_path / "huge_gear.urdf"
    path.write_text(text.replace(old, old.replace('"1"', '"1e308"')))
    assert main(["check", str(path)]) == 2
    _one_line(capsys, "coefficients range from 1 to 1e+308 (actuator 'motor_3', joint "
                      "'joint_3': 1e+308)")


@pytest.mark.parametrize("argv, message", [
    (["--controller", "lqr", "--theta-f", "1e-300"], None),
    (["--controller", "lqr", "--theta-f", "1e300"], "(--theta-0, --theta-f, --tf, --inertia)"),
    (["--controller", "lqr", "--q", "inf", "1"], "LQR Q must be non-negative and finite (--q)"),
    (["--controller", "mrac", "--gamma", "0"], "MRAC gamma must be positive and finite (--gamma)"),
    (["--controller", "twisting", "--nu", "1"], "(--nu, --mu)"),
    (["--controller", "lead", "--crossover", "-1"], "(--crossover)"),
    (["--controller", "lqr", "--inertia", "0"],
     "plant inertia must be positive and finite (--inertia)"),
    (["--controller", "lqr", "--design-inertia", "nan"],
     "design inertia must be positive and finite (--design-inertia)"),
    (["--controller", "lqr", "--tf", "inf"], "t_f must be finite (--tf)"),
])
def test_messages_name_the_flag(capsys, argv, message):
    status = main(["simulate", *argv])
    if message is None:   # a motion of 1e-300 rad is simulated, not refused
        assert status == 0
        return
    assert status == 2
    _one_line(capsys, message)


# ------------------------------------------------------------- found by fuzzing ---

def test_a_file_name_too_long_for_the_file_system_is_named(capsys, tmp_path):
    name = "a" * 300
    for out in (f"{name}.png", f"{tmp_path}/{name}/arm.png"):
        assert main(["simulate", "--controller", "lqr", "--plot", out]) == 2
        _one_line(capsys, "File name too long")


@pytest.mark.parametrize("view, message", [
    (["nan", "inf"], "the view (--view) must be finite"),
    (["100", "0"], "elevation (--view) must be within [-90, 90] deg, got 100"),
])
def test_a_view_that_is_not_a_direction_is_refused(capsys, tmp_path, view, message):
    out = tmp_path / "arm.png"
    assert main(["draw", "--robot", "2r", "--out", str(out), "--view", *view]) == 2
    _one_line(capsys, message)
    assert not out.exists()


@pytest.mark.parametrize("old, new", [
    ('radius="0.028" length="0.06"', 'radius="1e308" length="0.06"'),
    ('xyz="0 0 -0.066"', 'xyz="0 0 -1e5"'),
])
def test_a_visual_larger_than_any_arm_is_named_before_any_run(tmp_path, capsys, old, new):
    text = bundled_path("2r_coupled").read_text()
    assert old in text
    path = tmp_path / "huge.urdf"
    path.write_text(text.replace(old, new, 1))
    assert main(["draw", str(path), "--out", str(tmp_path / "arm.png")]) == 2
    _one_line(capsys, "m from its link's origin (more than 1000 m)")
    assert main(["animate", str(path), "--allow-coupled", "--controller", "lqr",
                 "--out", str(tmp_path / "arm.html")]) == 2
    err = capsys.readouterr()
    assert "simulated in" not in err.out and "more than 1000 m" in err.err
    assert list(tmp_path.iterdir()) == [path]


def test_a_name_with_a_newline_is_echoed_on_one_line(capsys, tmp_path):
    assert main(["redesign", "2r_coupled", "--radius", "0.5", "--out",
                 str(tmp_path / "new.urdf"), "--links", "\n"]) == 2
    _one_line(capsys, r"unknown link '\n' (moving links: link_1, link_2)")


def test_validate_reports_a_text_flag_it_was_given(capsys):
    assert main(["validate", "--no-computed-torque", "--controller", "lead",
                 "--lead-rule", "paper", "--json"]) == 0
    import json

    report = json.loads(capsys.readouterr().out)
    assert report["options"]["controller_flags"] == {"lead_rule": "paper"}
