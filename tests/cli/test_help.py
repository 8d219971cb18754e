"""Every CLI verb answers --help (meta-test that keeps the CLI documented)."""

from __future__ import annotations

import argparse

import pytest

from coach_rig_ros.cli import build_parser, main


def _verbs(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out.append((*prefix, name))
                out.extend(_verbs(sub, (*prefix, name)))
    return out


VERBS = _verbs(build_parser())


def test_expected_verbs_exist() -> None:
    names = {" ".join(v) for v in VERBS}
    assert {"channels", "bag info", "bag noise", "import", "export", "analyze", "up", "topics",
            "echo", "hz", "demo", "model info", "iterate", "simulate", "study modes",
            "synthesize", "diagnose"} <= names


@pytest.mark.parametrize("verb", VERBS, ids=lambda v: " ".join(v))
def test_every_verb_has_help(verb: tuple[str, ...], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*verb, "--help"])
    assert exc.value.code == 0
    assert "usage: coach-rig" in capsys.readouterr().out


def test_project_errors_are_one_line(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    assert main(["bag", "info", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("coach-rig: error:") and "bag not found" in err and "\n" not in err
