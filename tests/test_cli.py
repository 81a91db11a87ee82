import subprocess
import sys

import pytest

from decoupled.cli import main


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    assert "COMMAND" in capsys.readouterr().out


def test_no_command_is_exit_2(capsys):
    assert main([]) == 2


def test_unknown_command_is_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["frobnicate"])
    assert e.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_python_dash_m_works():
    out = subprocess.run([sys.executable, "-m", "decoupled", "--version"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip()
