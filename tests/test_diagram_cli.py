"""`decoupled diagram`: the Graphviz source of each loop, rendered when dot exists."""

import shutil

import pytest

from decoupled.cli import main
from decoupled.diagrams import loop_graphviz, paper_loop

SUBSYSTEMS = ("reference", "controller", "plant", "metrics")


@pytest.mark.parametrize("controller", ["lead", "lqr", "mrac", "twisting"])
def test_dot_source_names_every_subsystem(capsys, controller):
    assert main(["diagram", "--controller", controller, "--friction-scale", "1"]) == 0
    dot = capsys.readouterr().out
    assert dot.startswith("digraph")
    for name in (*SUBSYSTEMS, "friction", f"{controller}_loop"):
        assert f"name={name}" in dot


def test_friction_is_off_by_default_as_in_simulate(capsys):
    # --friction-scale means what it means in simulate and validate, default 0 included.
    assert main(["diagram", "--controller", "lqr"]) == 0
    dot = capsys.readouterr().out
    assert "name=friction" not in dot and "name=plant" in dot


def test_help_explains_every_option(capsys):
    with pytest.raises(SystemExit):
        main(["diagram", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "the controller whose closed loop to draw" in out
    assert "0 = none (default" in out


def test_friction_scale_zero_has_no_friction_block():
    dot = loop_graphviz(paper_loop("lqr", friction_scale=0.0))
    assert "StribeckFriction" not in dot


def test_out_writes_dot_and_renders_when_dot_is_installed(tmp_path, capsys):
    target = tmp_path / "lqr_loop.dot"
    assert main(["diagram", "--controller", "lqr", "--out", str(target)]) == 0
    assert target.read_text().startswith("digraph")
    rendered = [tmp_path / "lqr_loop.svg", tmp_path / "lqr_loop.png"]
    if shutil.which("dot"):
        assert all(p.stat().st_size > 1000 for p in rendered)
    else:
        assert not any(p.exists() for p in rendered)
        assert "dot` not found" in capsys.readouterr().out


def test_committed_diagrams_match_the_code():
    """diagrams/*.dot are the current loops (regenerate with `decoupled diagram`)."""
    from pathlib import Path

    folder = Path(__file__).resolve().parents[1] / "diagrams"
    for controller in ("lead", "lqr", "mrac", "twisting"):
        committed = (folder / f"{controller}_loop.dot").read_text()
        assert committed == loop_graphviz(paper_loop(controller)), controller


def test_renumbering_keeps_the_graph():
    """Renumbered ids are a bijection: same number of distinct node names."""
    import re

    loop = paper_loop("mrac")
    raw, clean = loop.GetGraphvizString(), loop_graphviz(loop)
    assert len(raw.splitlines()) == len(clean.splitlines())
    names = lambda text: set(re.findall(r"\bs\d+(?:in|out)?\b", text))  # noqa: E731
    assert len(names(raw)) == len(names(clean))
    assert clean.startswith("digraph _1 {")


def test_out_into_a_missing_folder_is_exit_2(tmp_path, capsys):
    assert main(["diagram", "--controller", "lqr", "--out", str(tmp_path / "no" / "x.dot")]) == 2
    assert "does not exist" in capsys.readouterr().err


needs_dot = pytest.mark.skipif(shutil.which("dot") is None,
                               reason="Graphviz's dot is not installed (apt install graphviz)")


@needs_dot
@pytest.mark.parametrize("suffix, magic", [(".svg", b"<?xml"), (".png", b"\x89PNG"),
                                           (".pdf", b"%PDF")])
def test_out_with_a_picture_suffix_renders_that_file_only(tmp_path, capsys, suffix, magic):
    target = tmp_path / f"loop{suffix}"
    assert main(["diagram", "--controller", "lead", "--out", str(target)]) == 0
    assert target.read_bytes().startswith(magic)
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]
    assert f"wrote {target}" in capsys.readouterr().out


def test_out_svg_without_dot_is_exit_2_and_writes_nothing(tmp_path, capsys, monkeypatch):
    import decoupled.diagrams

    monkeypatch.setattr(decoupled.diagrams, "dot_available", lambda: False)
    target = tmp_path / "x.svg"
    assert main(["diagram", "--controller", "lqr", "--out", str(target)]) == 2
    err = capsys.readouterr().err
    assert "rendering needs Graphviz's `dot`, which is not installed" in err
    assert f"--out {tmp_path / 'x.dot'} writes the DOT source" in err
    assert list(tmp_path.iterdir()) == []


def test_out_with_another_suffix_is_exit_2(tmp_path, capsys):
    assert main(["diagram", "--controller", "lqr", "--out", str(tmp_path / "x.txt")]) == 2
    assert "must end in .dot, .svg, .png, .pdf" in capsys.readouterr().err
