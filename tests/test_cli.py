"""The command line itself: --version names what a bug report needs."""
from __future__ import annotations

import pytest

from harness.cli import main


def test_version_names_the_package_and_the_fmi_toolchain(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("discbrake 0.") and "fmpy 0." in out and "pythonfmu 0." in out


def test_missing_verb_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    assert "VERB" in capsys.readouterr().err
