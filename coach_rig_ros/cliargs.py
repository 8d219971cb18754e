"""Command-line options that several verbs share, declared once (``coach-rig`` and its
``synthesize`` verb)."""

from __future__ import annotations

import argparse


def positive_int(text: str) -> int:
    """An argument that must be an integer >= 1 (argparse prints the usage error)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def model_args(s: argparse.ArgumentParser, *, cb_modes: bool = True, damping: bool = False,
               cache: bool = False) -> None:
    """The coach model's options (:class:`~coach_rig_ros.simulation.ModelSpec` fields), declared
    once: ``--element-length``, ``--cb-modes`` (the nominal model's fixed-interface mode count,
    one default), and where the verb uses them ``--damping`` and ``--cache-dir``."""
    from coach_rig_ros.simulation import ModelSpec

    s.add_argument("--element-length", type=float, default=None,
                   help="body mesh size [m] (default: the body YAML's)")
    if cb_modes:
        s.add_argument("--cb-modes", type=int, default=ModelSpec().cb_modes,
                       help="fixed-interface Craig-Bampton modes of the body (default: "
                            f"{ModelSpec().cb_modes})")
    if damping:
        s.add_argument("--damping", default="adams_default",
                       help="body damping: adams_default | thesis_step | thesis_nested_if | "
                            "a constant ratio")
    if cache:
        s.add_argument("--cache-dir", default=None, help="reduction cache (default: user cache)")


def effect_args(s: argparse.ArgumentParser, what: str) -> None:
    """``--effect FAMILY[:PARAM=VALUE,...]`` (repeatable, into ``effect``): effects of the
    families (``synthesize --list-effects``); ``what`` says what they are to this verb."""
    s.add_argument("--effect", action="append", default=[],
                   metavar="FAMILY[:PARAM=VALUE,...]",
                   help=f"{what} (repeatable); see synthesize --list-effects")
