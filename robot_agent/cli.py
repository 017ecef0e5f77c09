"""The ``robot-agent`` command: run a trial locally, or serve a base station's trials over Zenoh."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import typer
from rich.console import Console

from protocol import LOCUS, GaitSpace, ProtocolError, gait_space
from robot_agent.trial import TrialConfig

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__)
err = Console(stderr=True, soft_wrap=True)  # error lines stay whole, for people and scripts


@app.callback()
def main() -> None:
    """Simulated robot agents for gaitevo."""


ROBOT_HELP = (
    "Robot: biped (built in), or a profile name (built-in profiles such as ers7, $GAITEVO_ROBOTS, "
    "--robots-dir) or a profile path."
)
ROBOTS_DIR_HELP = "Directory of robot profiles to look names up in (repeatable), after $GAITEVO_ROBOTS."


def load_gait_file(
    path: Path, kind: str = LOCUS.kind, spaces: Callable[[str], GaitSpace] = gait_space
) -> tuple[str, dict[str, float]]:
    """(gait kind, parameters) from a gait JSON file: either {"params": {...}} with an optional "gait_kind"
    (as in best_gait.json; default ``kind``) or a flat mapping of ``kind``'s parameters, validated against
    ``spaces(kind)`` (default protocol's, the ERS-7's; a robot's own: Robot.gait_space).

    Raises ProtocolError naming what is wrong (missing file, bad JSON, unknown kind, bad parameter).
    """
    try:
        text = path.read_text()
    except OSError as exc:
        raise ProtocolError(f"cannot read gait file {str(path)!r}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ProtocolError(
            f"gait file {str(path)!r} is not UTF-8 text: {exc.reason} at byte {exc.start}"
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ProtocolError(f"gait file {str(path)!r} is not valid JSON: {exc}") from None
    if isinstance(data, dict) and isinstance(data.get("params"), dict):
        kind = data.get("gait_kind", kind)
        if not isinstance(kind, str):
            raise ProtocolError(f"gait file {str(path)!r} has a gait_kind that is not a name: {kind!r}")
        data = data["params"]
    return kind, spaces(kind).validate(data)


def _gait(
    path: Path | None,
    kind: str | None,
    spaces: Callable[[str], GaitSpace] = gait_space,
    default: str = LOCUS.kind,
) -> tuple[str, dict[str, float]]:
    """The trial's gait: the file's (of kind ``kind`` if given, which must agree with the file's
    gait_kind), else the defaults of ``kind`` (``default`` if not given) in the robot's ``spaces``.
    ProtocolError if they disagree."""
    if path is None:
        space = spaces(kind or default)
        return space.kind, space.defaults
    file_kind, params = load_gait_file(path, kind or default, spaces)
    if kind is not None and file_kind != kind:
        raise ProtocolError(f"gait file {str(path)!r} has gait_kind {file_kind!r}, but --kind is {kind!r}")
    return file_kind, params


@app.command()
def trial(
    gait: Path | None = typer.Option(None, help="Gait JSON file (flat parameters or best_gait.json)."),
    kind: str | None = typer.Option(
        None,
        help="Gait kind: locus or cpg for a quadruped, biped for the biped (default: the gait file's "
        "gait_kind, else the robot's first kind).",
    ),
    robot: str = typer.Option("ers7", help=ROBOT_HELP),
    robots_dir: list[Path] | None = typer.Option(None, help=ROBOTS_DIR_HELP),
    seed: int = typer.Option(0, min=0, help="Seed of the placement and sensor noise."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of a table."),
    video: Path | None = typer.Option(None, help="Write a video of the walk (.mp4 or .gif)."),
    camera_video: Path | None = typer.Option(
        None,
        help="Write the head camera's view with the recognised landmarks and a map of the estimated "
        "and the true path (.mp4 or .gif).",
    ),
    measure: str | None = typer.Option(
        None, help="Where the robot's positions come from: vision or true (default: vision if it can)."
    ),
    course_m: float | None = typer.Option(
        None, help=f"Length of the measured course, m (default {TrialConfig.course_m} for a quadruped)."
    ),
    time_limit_s: float | None = typer.Option(
        None,
        help=f"Longest walk before the trial is cut, s (default {TrialConfig.time_limit_s} for a "
        "quadruped); the biped's fixed walk, ramp included (default 31).",
    ),
) -> None:
    """Run one speed trial of a gait (the robot's default of a kind without --gait) and print the result."""
    from robot_agent.robots import kit

    try:
        chosen = kit(robot, robots_dir or ())
        kind, params = _gait(gait, kind, chosen.gait_space, chosen.default_kind)
        measure = measure or chosen.fitnesses[0]
        if measure not in chosen.fitnesses or (camera_video and not chosen.camera):
            measures = ", ".join(chosen.fitnesses)
            raise ValueError(
                f"robot {chosen.name!r} has no camera on a pan-tilt head: it measures {measures}"
            )
        limits = {"course_m": course_m, "time_limit_s": time_limit_s}
        config = chosen.config(
            measure=measure,
            camera_hz=TrialConfig.camera_hz if measure == "vision" or camera_video else 0.0,
            **{k: v for k, v in limits.items() if v is not None},
        )
        for option, path in (("--video", video), ("--camera-video", camera_video)):
            if path is not None and path.suffix.lower() not in (".mp4", ".gif"):
                raise ValueError(f"{option} must end in .mp4 or .gif, got {path.name!r}")
        runner = chosen.trial(config)
    except (ProtocolError, ValueError) as exc:  # WorldError included
        err.print(f"[red]error:[/red] {exc}", highlight=False)
        raise typer.Exit(2) from None
    from robot_agent.video import CameraVideo, VideoRecorder

    hooks = []
    if video is not None:
        hooks.append(VideoRecorder(runner.world))
    if camera_video is not None:
        hooks.append(CameraVideo())

    def every_hook(world, walk_time_s):
        for hook in hooks:
            hook(world, walk_time_s)

    result = runner.run(
        params, seed=seed, on_control_step=every_hook, keep_frames=camera_video is not None, kind=kind
    )
    for hook in hooks:
        if isinstance(hook, VideoRecorder):
            hook.save(video)
        else:
            hook.save(camera_video, runner.perception.sightings, config.camera_hz)
    if as_json:
        print(json.dumps(result.to_dict()))
        return
    console = Console()
    status = "fell" if result.fell else (result.cut_reason or chosen.completed)
    console.print(
        f"speed [bold]{result.speed_m_s * 100:.1f} cm/s[/bold] "
        f"(true {result.true_speed_m_s * 100:.1f} cm/s), "
        f"{status}, {result.duration_s:.2f} s walked in {result.wall_s:.2f} s"
    )
    for path in (video, camera_video):
        if path is not None:
            console.print(f"video written to {path}")


@app.command()
def run(
    connect: list[str] | None = typer.Option(
        None, help="Base station endpoint to connect to (repeatable); default tcp/127.0.0.1:7447."
    ),
    agent_id: str | None = typer.Option(
        None, "--id", help="Agent id, unique on the network (default host-pid)."
    ),
    zenoh_config: Path | None = typer.Option(None, help="Zenoh JSON5 configuration file, used as is."),
    pace: float = typer.Option(
        0.0, min=0.0, help="Walk at most this many times faster than real time (0: as fast as possible)."
    ),
    robots_dir: list[Path] | None = typer.Option(None, help=ROBOTS_DIR_HELP),
    parent_pid: int | None = typer.Option(None, hidden=True, help="Exit when this parent process dies."),
) -> None:
    """Serve a base station's trials over Zenoh until stopped (SIGTERM or Ctrl-C exits cleanly)."""
    import logging
    import signal
    import threading

    from protocol import check_id
    from protocol.transport import agent_settings
    from robot_agent.agent import AgentError, default_agent_id, run_agent, watch_parent

    try:
        settings = agent_settings(connect, zenoh_config)
        agent_id = check_id("--id", agent_id if agent_id is not None else default_agent_id())
    except ProtocolError as exc:
        err.print(f"[red]error:[/red] {exc}", soft_wrap=True, highlight=False)
        raise typer.Exit(2) from None
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    if parent_pid is not None:
        watch_parent(parent_pid, stop)
    try:
        run_agent(settings, agent_id, stop, pace=pace, robots_dirs=tuple(robots_dir or ()))
    except AgentError as exc:
        err.print(f"[red]error:[/red] {exc}", soft_wrap=True, highlight=False)
        raise typer.Exit(1) from None


@app.command("gait-space")
def gait_space_command(
    robot: str = typer.Option("ers7", help=ROBOT_HELP),
    robots_dir: list[Path] | None = typer.Option(None, help=ROBOTS_DIR_HELP),
    gait: str | None = typer.Option(None, help="Gait kind (default: the robot's first kind)."),
) -> None:
    """Print a robot's gait space as JSON: {"robot": name, "profile": path (null for the built-in biped),
    "fitnesses": what it can measure its speed by (the default first), "gait_space": {...}} (what
    `basestation evolve --robot` searches; a profile's bounds are scaled to the robot, see
    docs/robot_profiles.md)."""
    from robot_agent.robots import kit
    from sim_field import WorldError

    try:
        chosen = kit(robot, robots_dir or ())
        space = chosen.gait_space(gait or chosen.default_kind)
    except (ProtocolError, WorldError) as exc:
        err.print(f"[red]error:[/red] {exc}", highlight=False)
        raise typer.Exit(2) from None
    profile = None if chosen.profile is None else str(chosen.profile)
    answer = {"robot": chosen.name, "profile": profile, "fitnesses": list(chosen.fitnesses)}
    print(json.dumps({**answer, "gait_space": space.to_dict()}))


@app.command("cpg-figures")
def cpg_figures(
    outdir: Path = typer.Argument(..., help="Directory to write the PNGs into (created if missing)."),
) -> None:
    """Reproduce seed 001's CPG figures (Figs. 2, 4, 5, 7, 8, 10, 11) as PNGs in OUTDIR."""
    from robot_agent.cpg.figures import write_figures

    try:
        paths = write_figures(outdir)
    except OSError as exc:
        err.print(f"[red]error:[/red] cannot write figures into {str(outdir)!r}: {exc.strerror}")
        raise typer.Exit(2) from None
    for path in paths:
        print(path)


@app.command("biped-figures")
def biped_figures(
    outdir: Path = typer.Argument(..., help="Directory to write the PNG into (created if missing)."),
    gait: Path | None = typer.Option(
        None, help="Biped gait file (e.g. an evolved best_gait.json) for the run with feedback."
    ),
) -> None:
    """Seed 001's Fig. 18 for the biped: Hip x, Foot x and Foot z without and with feedback, in OUTDIR."""
    from robot_agent.biped.figures import write_figures

    try:
        gains = None if gait is None else _gait(gait, "biped")[1]
        paths = write_figures(outdir, gains)
    except ProtocolError as exc:
        err.print(f"[red]error:[/red] {exc}")
        raise typer.Exit(2) from None
    except OSError as exc:
        err.print(f"[red]error:[/red] cannot write figures into {str(outdir)!r}: {exc.strerror}")
        raise typer.Exit(2) from None
    for path in paths:
        print(path)
