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


def _subparser(verb: tuple[str, ...]) -> tuple[argparse.ArgumentParser, str | None]:
    """The parser of ``verb`` and the help its parent gives it."""
    parser: argparse.ArgumentParser = build_parser()
    help_text = None
    for name in verb:
        action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        help_text = next((c.help for c in action._choices_actions if c.dest == name), None)
        parser = action.choices[name]
    return parser, help_text


@pytest.mark.parametrize("verb", VERBS, ids=lambda v: " ".join(v))
def test_every_verb_documents_every_option(verb: tuple[str, ...],
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """The verb has a one-line help in its parent, every option of it a help text, and
    ``--help`` prints each option with its text."""
    parser, verb_help = _subparser(verb)
    assert verb_help, f"{' '.join(verb)}: no help line in the parent command"
    with pytest.raises(SystemExit) as exc:
        main([*verb, "--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    for action in parser._actions:
        if not action.option_strings or action.dest == "help":
            continue
        assert action.help and action.help != argparse.SUPPRESS, (verb, action.option_strings)
        assert action.option_strings[-1] in out
        assert " ".join(action.help.split()[:4]) in out, (verb, action.option_strings)


def test_project_errors_are_one_line(capsys: pytest.CaptureFixture[str], tmp_path) -> None:
    assert main(["bag", "info", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("coach-rig: error:") and "bag not found" in err and "\n" not in err

