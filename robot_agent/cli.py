"""The robot-agent command: run a trial locally, or serve a base station's trials over Zenoh."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

from protocol import DEFAULT_ROBOT, VISION_CAMERA_HZ, GaitFile, ProtocolError
from protocol.cli import App, check_trial_options, condition_option, field_conditions

app = App(__doc__)
err = Console(stderr=True, soft_wrap=True)  # error lines stay whole, for people and scripts


@app.callback()
def main() -> None:
    """Simulated robot agents for gaitevo."""


ROBOT_HELP = (
    "Robot: biped (built in), or a profile name (built-in profiles such as ers7, $GAITEVO_ROBOTS, "
    "--robots-dir) or a profile path."
)
ROBOTS_DIR_HELP = "Directory of robot profiles to look names up in (repeatable), after $GAITEVO_ROBOTS."
FITNESS_HELP = (
    "What the robot measures its speed by: vision (its own head camera) or true (ground truth); --measure "
    "is the old spelling."
)
FROM_FILE = "the gait file's, else the robot's"
FIELD_FROM_FILE = "the gait file's, else the nominal field's"


def _fail(message: object) -> typer.Exit:
    err.print(f"[red]error:[/red] {escape(str(message))}", highlight=False)
    return typer.Exit(2)


def _needs_simulator() -> None:
    """Exit 2 saying how to install it if the simulator (mujoco, the `sim` extra) is missing."""
    if importlib.util.find_spec("mujoco") is None:
        raise _fail(
            "this command needs the simulator, which is not installed: pip install 'gaitevo[sim]' "
            "(a robot of your own needs none: robot-agent run --evaluator MODULE:CALLABLE)"
        )


def trial_plan(
    gait: Path | None,
    kind: str | None,
    robot_name: str | None,
    search: tuple[Path, ...] = (),
    **settings: object,
):
    """(robot, gait kind, parameters, TrialSettings) of a trial: the gait file's gait (of kind ``kind`` if
    given, which must agree with the file's), else the robot's defaults of ``kind`` (its first if None);
    the robot and the settings from ``robot_name`` and ``settings`` (fitness, course_m, time_limit_s,
    seed; None: not given), else the gait file's trial, else the robot's defaults. ProtocolError or
    WorldError saying what is wrong."""
    from robot_agent.robots import robot

    given = {k: v for k, v in settings.items() if v is not None}
    file = GaitFile.read(gait, kind) if gait is not None else None
    measured = file.trial if file is not None else None
    walker = robot(robot_name or (measured.robot if measured is not None else DEFAULT_ROBOT), search)
    if file is None:
        space = walker.gait_space(kind)
        return walker, space.kind, space.defaults, walker.settings(**given)
    if kind is not None and file.gait_kind != kind:
        raise ProtocolError(
            f"gait file {str(gait)!r} has gait_kind {file.gait_kind!r}, but --kind is {kind!r}"
        )
    gait_kind = file.gait_kind or walker.default_kind
    params = walker.gait_space(gait_kind).validate(file.params)
    if measured is None or measured.robot != walker.name:
        return walker, gait_kind, params, walker.settings(**given)
    base = measured
    if "fitness" in given and given["fitness"] != base.fitness:  # a new fitness: its camera and course
        base = walker.settings(given["fitness"], time_limit_s=base.time_limit_s)
    overrides = {k: v for k, v in given.items() if k != "fitness"}
    return walker, gait_kind, params, base.replace(**overrides)


@app.command()
def trial(
    gait: Path | None = typer.Option(
        None,
        metavar="FILE",
        help="Gait JSON file (best_gait.json, which also names the trial it was measured on, or flat "
        "parameters).",
        show_default="the robot's default gait",
    ),
    kind: str | None = typer.Option(
        None,
        metavar="KIND",
        help="Gait kind: locus or cpg for a quadruped, biped for the biped.",
        show_default="the gait file's, else the robot's first kind",
    ),
    robot: str | None = typer.Option(
        None, metavar="NAME|PATH", help=ROBOT_HELP, show_default=f"the gait file's, else {DEFAULT_ROBOT}"
    ),
    robots_dir: list[Path] | None = typer.Option(
        None, metavar="DIR", help=ROBOTS_DIR_HELP, show_default=False
    ),
    seed: int | None = typer.Option(
        None,
        metavar="N",
        help="Seed of the placement and sensor noise.",
        show_default="the gait file's trial's, else 0",
    ),
    as_json: bool = typer.Option(
        False, "--json", help="Print the result and its trial settings as one JSON object, not a sentence."
    ),
    video: Path | None = typer.Option(
        None, metavar="FILE", help="Write a video of the walk (.mp4 or .gif).", show_default="none"
    ),
    camera_video: Path | None = typer.Option(
        None,
        metavar="FILE",
        help="Write the head camera's view with the recognised landmarks and a map of the estimated "
        "and the true path (.mp4 or .gif).",
        show_default="none",
    ),
    fitness: str | None = typer.Option(
        None,
        "--fitness",
        "--measure",
        metavar="vision|true",
        help=FITNESS_HELP,
        show_default="the gait file's, else vision if the robot can see",
    ),
    course_m: float | None = typer.Option(
        None, metavar="M", help="Length of the measured course, m.", show_default=FROM_FILE
    ),
    time_limit_s: float | None = typer.Option(
        None,
        metavar="S",
        help="Longest walk before the trial is cut, s; the biped's fixed walk, ramp included.",
        show_default=f"{FROM_FILE}: ers7 12, biped 31",
    ),
    carpet_friction: float | None = condition_option("carpet_friction", FIELD_FROM_FILE),
    carpet_softness: float | None = condition_option("carpet_softness", FIELD_FROM_FILE),
    slope_deg: float | None = condition_option("slope_deg", FIELD_FROM_FILE),
    payload_kg: float | None = condition_option("payload_kg", FIELD_FROM_FILE),
    randomise: bool | None = condition_option("randomise", FIELD_FROM_FILE),
    sensor_latency_steps: int | None = typer.Option(
        None,
        metavar="STEPS",
        help="Delay the IMU readings and camera frames the gait's controller and the perception act on by "
        "this many control steps (8 ms each on the ERS-7); --randomise draws 0-3.",
        show_default="drawn with --randomise, else 0",
    ),
    debug: bool = typer.Option(False, "--debug", help="Show the traceback of a trial that fails."),
) -> None:
    """Run one speed trial of a gait (the robot's default of a kind without --gait) and print the result;
    a run's best_gait.json is walked on the course, time limit, fitness and field the run measured it on."""
    _needs_simulator()

    try:
        check_trial_options(
            {"--fitness": fitness, "--course-m": course_m, "--time-limit-s": time_limit_s, "--seed": seed}
        )
        if sensor_latency_steps is not None:
            from robot_agent.latency import check_steps

            check_steps(sensor_latency_steps, "--sensor-latency-steps")
        walker, kind, params, settings = trial_plan(
            gait,
            kind,
            robot,
            tuple(robots_dir or ()),
            fitness=fitness,
            course_m=course_m,
            time_limit_s=time_limit_s,
            seed=seed,
        )
        conditions = {
            "carpet_friction": carpet_friction,
            "carpet_softness": carpet_softness,
            "slope_deg": slope_deg,
            "payload_kg": payload_kg,
            "randomise": randomise,
        }
        settings = settings.replace(conditions=field_conditions(conditions, settings.conditions))
        if camera_video is not None:
            if not walker.camera:
                raise ValueError(f"robot {walker.name!r} has no camera on a pan-tilt head for --camera-video")
            settings = settings.replace(camera_hz=settings.camera_hz or VISION_CAMERA_HZ)
        for option, path in (("--video", video), ("--camera-video", camera_video)):
            if path is not None and path.suffix.lower() not in (".mp4", ".gif"):
                raise ValueError(f"{option} must end in .mp4 or .gif, got {path.name!r}")
    except (ProtocolError, ValueError) as exc:  # WorldError included
        raise _fail(exc) from None
    try:
        result = _walk(walker, kind, params, settings, video, camera_video, sensor_latency_steps)
    except (ProtocolError, ValueError) as exc:  # WorldError included
        raise _fail(exc) from None
    except Exception as exc:  # a renderer or simulator failure: its one useful line, unless --debug
        if debug:
            raise
        err.print(
            f"[red]error:[/red] {escape(f'{type(exc).__name__}: {exc}')} (--debug shows where)",
            highlight=False,
        )
        raise typer.Exit(1) from None
    if as_json:
        print(json.dumps({**result.to_dict(), "trial": settings.to_map()}))
        return
    console = Console(soft_wrap=True)
    status = "fell" if result.fell else (result.cut_reason or walker.completed)
    if walker.defaults.course == "fixed_time":
        course = f"a fixed walk of {settings.time_limit_s - settings.ramp_s:g} s"
    else:
        course = f"a {settings.course_m:g} m course within {settings.time_limit_s:g} s"
    field = "" if settings.conditions.nominal else f" on a changed field ({settings.conditions.describe()})"
    console.print(
        f"{walker.name}, {kind} gait, fitness {settings.fitness}, {course}{field}: "
        f"speed [bold]{result.speed_m_s * 100:.1f} cm/s[/bold] "
        f"(true {result.true_speed_m_s * 100:.1f} cm/s), "
        f"{status}, {result.duration_s:.2f} s walked in {result.wall_s:.2f} s",
        highlight=False,
    )
    for path in (video, camera_video):
        if path is not None:
            console.print(f"video written to {path}")


def _walk(
    walker,
    kind: str,
    params,
    settings,
    video: Path | None,
    camera_video: Path | None,
    sensor_latency_steps: int | None,
):
    """One trial of the gait with the videos asked for, written, at a sensor latency (control steps;
    None: the trial's draw); its TrialResult."""
    from robot_agent.trial import Trial
    from robot_agent.video import CameraVideo, VideoRecorder

    runner = Trial(walker)
    engine = walker.engine(kind, params)

    hooks = []
    if video is not None:
        hooks.append(VideoRecorder(runner.world, scale=getattr(walker, "scale", 1.0)))  # a quadruped's size
    if camera_video is not None:
        hooks.append(CameraVideo())

    def every_hook(world, walk_time_s):
        for hook in hooks:
            hook(world, walk_time_s)

    try:
        result = runner.run(
            engine,
            settings,
            on_control_step=every_hook if hooks else None,  # no hook: the engine rolls, compiled
            keep_frames=camera_video is not None,
            sensor_latency_steps=sensor_latency_steps,
        )
    finally:
        runner.close()
    for hook in hooks:
        if isinstance(hook, VideoRecorder):
            hook.save(video)
        else:
            hook.save(camera_video, runner.perception.sightings, settings.camera_hz)
    return result


@app.command()
def run(
    connect: list[str] | None = typer.Option(
        None,
        metavar="ENDPOINT",
        help="Base station endpoint to connect to (repeatable).",
        show_default="tcp/127.0.0.1:7447",
    ),
    agent_id: str | None = typer.Option(
        None, "--id", metavar="ID", help="Agent id, unique on the network.", show_default="HOST-PID"
    ),
    zenoh_config: Path | None = typer.Option(
        None, metavar="FILE", help="Zenoh JSON5 configuration file, used as is.", show_default="none"
    ),
    pace: float = typer.Option(
        0.0, metavar="X", help="Walk at most this many times faster than real time (0: as fast as possible)."
    ),
    robots_dir: list[Path] | None = typer.Option(
        None, metavar="DIR", help=ROBOTS_DIR_HELP, show_default=False
    ),
    evaluator: str | None = typer.Option(
        None,
        metavar="MODULE:CALLABLE",
        show_default="the simulator",
        help="Serve trials with your own evaluator instead of the simulator: CALLABLE() returns a "
        "robot_agent.evaluation.Evaluator (e.g. a driver for a physical robot; see examples/evaluators/).",
    ),
    parent_pid: int | None = typer.Option(
        None, hidden=True, help="Started by this base station process: exit when it dies; poll it often."
    ),
) -> None:
    """Serve a base station's trials over Zenoh until stopped (SIGTERM or Ctrl-C exits cleanly)."""
    import logging
    import signal
    import threading

    from protocol import check_id
    from protocol.transport import agent_settings
    from robot_agent.agent import (
        BACKOFF_S,
        LOCAL_BACKOFF_S,
        AgentError,
        default_agent_id,
        run_agent,
        watch_parent,
    )
    from robot_agent.evaluation import load_evaluator

    try:
        if pace < 0:
            raise ValueError(f"--pace must be at least 0, got {pace:g}")
        settings = agent_settings(connect, zenoh_config)
        agent_id = check_id("--id", agent_id if agent_id is not None else default_agent_id())
        if evaluator is not None:
            if robots_dir:
                raise ValueError("--robots-dir is the simulator's; a user's --evaluator finds its own robots")
            chosen = load_evaluator(evaluator)
            make_evaluator = lambda: chosen  # noqa: E731
        else:
            _needs_simulator()
            search = tuple(robots_dir or ())

            def make_evaluator():
                from robot_agent.simulation import SimEvaluator

                return SimEvaluator(search)
    except (ProtocolError, ValueError) as exc:
        raise _fail(exc) from None
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    if parent_pid is not None:  # started by its base station, on this machine
        watch_parent(parent_pid, stop)
    backoff_s = BACKOFF_S if parent_pid is None else LOCAL_BACKOFF_S
    try:
        run_agent(settings, agent_id, stop, make_evaluator, pace=pace, backoff_s=backoff_s)
    except AgentError as exc:
        err.print(f"[red]error:[/red] {escape(str(exc))}", soft_wrap=True, highlight=False)
        raise typer.Exit(1) from None
    if evaluator is None:
        _exit_without_teardown()


def _exit_without_teardown() -> None:
    """End a simulated agent once it has closed its session and its evaluator, without Python's
    teardown of the simulator's modules (MuJoCo, numba, the GL libraries): that took 0.6-0.8 s after a
    paper's run, which a base station stopping its local agents waits for at the end of every run. A
    user's evaluator (--evaluator) gets the interpreter's normal exit (its atexit handlers run)."""
    import logging
    import os
    import sys

    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


@app.command()
def describe(
    robot: str = typer.Option(DEFAULT_ROBOT, metavar="NAME|PATH", help=ROBOT_HELP),
    robots_dir: list[Path] | None = typer.Option(
        None, metavar="DIR", help=ROBOTS_DIR_HELP, show_default=False
    ),
) -> None:
    """Print a robot's spec as JSON, what agents tell a base station of it (PROTOCOL.md's RobotSpec: gait
    spaces, the default first, scaled to the robot; fitnesses; course; trial defaults), with "profile":
    the profile file it was read from (null for the built-in biped)."""
    _needs_simulator()
    from robot_agent.robots import robot as resolve

    try:
        walker = resolve(robot, robots_dir or ())
    except (ProtocolError, ValueError) as exc:  # WorldError included
        raise _fail(exc) from None
    profile = None if walker.profile_file is None else str(walker.profile_file)
    print(json.dumps({**walker.spec.to_map(), "profile": profile}))


@app.command("gait-space", hidden=True)
def gait_space_command(
    robot: str = typer.Option(DEFAULT_ROBOT, help=ROBOT_HELP),
    robots_dir: list[Path] | None = typer.Option(None, help=ROBOTS_DIR_HELP),
    gait: str | None = typer.Option(None, help="Gait kind (default: the robot's first kind)."),
) -> None:
    """The old spelling of `describe`, kept for one version: {"robot", "profile", "fitnesses",
    "gait_space"} of one gait kind."""
    _needs_simulator()
    from robot_agent.robots import robot as resolve

    try:
        walker = resolve(robot, robots_dir or ())
        space = walker.gait_space(gait)
    except (ProtocolError, ValueError) as exc:  # WorldError included
        raise _fail(exc) from None
    profile = None if walker.profile_file is None else str(walker.profile_file)
    answer = {"robot": walker.name, "profile": profile, "fitnesses": list(walker.fitnesses)}
    print(json.dumps({**answer, "gait_space": space.to_dict()}))


@app.command("cpg-figures")
def cpg_figures(
    outdir: Path = typer.Argument(
        ..., metavar="OUTDIR", help="Directory to write the PNGs into (created if missing)."
    ),
) -> None:
    """Draw the CPG figures of seed 001 (the CPG paper: Figs 2, 4, 5, 7, 8, 10, 11) as PNGs in OUTDIR."""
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
    outdir: Path = typer.Argument(
        ..., metavar="OUTDIR", help="Directory to write the PNG into (created if missing)."
    ),
    gait: Path | None = typer.Option(
        None,
        metavar="FILE",
        help="Biped gait file (e.g. an evolved best_gait.json) for the walk with feedback.",
        show_default="a hand-found walking gain, roll_hip_y 2.5",
    ),
) -> None:
    """Draw Fig 18 of seed 001 (the CPG paper) for the biped: hip x, foot x and foot z without and with
    feedback, in OUTDIR."""
    _needs_simulator()
    from robot_agent.biped.figures import gains_file, write_figures

    try:
        paths = write_figures(outdir, None if gait is None else gains_file(gait))
    except ProtocolError as exc:
        raise _fail(exc) from None
    except OSError as exc:
        err.print(f"[red]error:[/red] cannot write figures into {str(outdir)!r}: {exc.strerror}")
        raise typer.Exit(2) from None
    for path in paths:
        print(path)
