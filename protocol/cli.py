"""What the two command lines (basestation, robot-agent) share: help that reads at 80 columns.

Typer's rich panels give an 18-character description column at 80 columns and cut long option names, so
both apps use click's plain layout (``rich_markup_mode=None``); its usage line would still show a required
argument as ``{RUN_DIR}`` and the Arguments section its Python type (``RUN_DIR <path>``). ``Command`` shows
both as the metavar alone, and every default one way, ``[default: ...]`` (``show_default="..."`` for one
that is not a plain value, shown as written rather than in parentheses). Only the CLIs import this module
(it needs typer).
"""

from __future__ import annotations

from collections.abc import Mapping

import typer
from typer.core import TyperArgument, TyperCommand, TyperOption

from protocol.messages import NOMINAL_FIELD, FieldConditions, TrialSettings


class Command(TyperCommand):
    """A command whose usage line and Arguments section show each argument by its metavar alone."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        for param in self.params:
            if isinstance(param, TyperArgument):
                param.display_type_rich = lambda ctx: None  # type: ignore[method-assign]
            if isinstance(param, TyperOption) and isinstance(param.show_default, str):
                shown = param.show_default
                param._get_default_string = lambda shown=shown, **_: shown  # type: ignore[method-assign]

    def collect_usage_pieces(self, ctx: typer.Context) -> list[str]:
        return [piece.strip("{}") for piece in super().collect_usage_pieces(ctx)]


class App(typer.Typer):
    """A Typer app with plain help whose commands are Commands; ``App(__doc__)``."""

    def __init__(self, doc: str | None) -> None:
        super().__init__(add_completion=False, no_args_is_help=True, help=doc, rich_markup_mode=None)

    def command(self, *args, cls: type[TyperCommand] = Command, **kwargs):
        return super().command(*args, cls=cls, **kwargs)


def check_trial_options(values: Mapping[str, object]) -> None:
    """Trial settings given as options (``{"--course-m": 2.0}``, None: not given) checked against their
    TrialSettings field's bounds, so that a ProtocolError names the option the user typed."""
    for option, value in values.items():
        if value is not None:
            TrialSettings.check_field(option.removeprefix("--").replace("-", "_"), value, option)


CONDITION_HELP = {  # FieldConditions' fields, as options of both command lines (protocol.FieldConditions)
    "carpet_friction": (
        "X",
        "Carpet friction: a factor on the feet's nominal sliding friction, in [0.25, 2].",
    ),
    "carpet_softness": (
        "X",
        "Carpet softness: a factor on the contacts' nominal time constant (10 ms on the ERS-7), in [1, 5]; "
        "the contact spring's stiffness falls with its square.",
    ),
    "slope_deg": (
        "DEG",
        "Slope of the field along the walking direction, degrees in [-10, 10]; positive is uphill.",
    ),
    "payload_kg": ("KG", "Payload fastened at the torso's centre of mass, kg in [0, 1]."),
    "randomise": (
        "",
        "Domain randomisation: each trial's friction (x0.7-1.3), softness (x1-2), body masses (x0.9-1.1), "
        "motor strengths (x0.85-1.15) and sensor latency (the IMU and camera 0-24 ms late: 0-3 control steps "
        "of 8 ms) drawn from its seed.",
    ),
}


def condition_option(name: str, shown: str = "the nominal field's"):
    """The command-line option of a FieldConditions field (``--carpet-friction`` for carpet_friction);
    None when not given."""
    metavar, help_text = CONDITION_HELP[name]
    if name == "randomise":  # the one flag
        return typer.Option(None, "--randomise/--no-randomise", help=help_text, show_default=shown)
    return typer.Option(
        None, f"--{name.replace('_', '-')}", metavar=metavar, help=help_text, show_default=shown
    )


def field_conditions(
    values: Mapping[str, float | None], base: FieldConditions = NOMINAL_FIELD
) -> FieldConditions:
    """``base`` with the conditions given as options (``{"carpet_friction": 0.5}``, None: not given), each
    checked against its bounds so that a ProtocolError names the option the user typed."""
    changes = {
        name: FieldConditions.check_field(name, value, f"--{name.replace('_', '-')}")
        for name, value in values.items()
        if value is not None
    }
    return base.replace(**changes) if changes else base
