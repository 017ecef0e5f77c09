"""The basestation command: evolve gaits with robot agents over Zenoh, resume a run, report on one, watch
runs in a browser."""

from __future__ import annotations

import json
import re
import signal
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from types import FrameType

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from basestation import dashboard as web
from basestation import link, replay
from basestation.display import make_display
from basestation.evaluators import AgentsLost, EventPublisher, ZenohEvaluator
from basestation.evolution import Evolution, RunFailed, check_checkpoint, resume_point
from basestation.hooks import DisplayHooks, RunLog
from basestation.local_agents import LocalAgents, typed_command
from basestation.outcomes import Outcome, cut_reasons
from basestation.robots import WAIT_S, NoRobotSpec, robot_name, wait_for_spec
from basestation.run_config import (
    MAX_AGENTS,
    MAX_POPULATION,
    check_choices,
    check_config,
    new_config,
    run_conditions,
    run_space,
)
from basestation.run_dir import (
    BEST_GAIT,
    CHECKPOINT,
    CONFIG,
    FITNESS_PNG,
    GENERATIONS_CSV,
    RESULTS,
    SUMMARY,
    RunDir,
    RunExists,
    RunLocked,
    generations_table,
)
from basestation.strategies import (
    BUDGET_ADVICE,
    OPTION_DOCS,
    STRATEGIES,
    SUMMARIES,
    parse_options,
    strategy_from_state,
)
from protocol import DEFAULT_ROBOT, GAIT_SPACES, GaitFile, RobotSpec
from protocol.cli import App, check_trial_options, condition_option, field_conditions
from protocol.transport import (
    DEFAULT_ENDPOINT,
    ZenohSettings,
    agent_settings,
    basestation_settings,
    local_connect_endpoint,
)

app = App(__doc__)
AS_STARTED = "as the run was started"
# No markup: messages name TOML tables ("[motor]") and user values, printed as they are; styles are Text's.
out = Console(soft_wrap=True, markup=False)
err = Console(stderr=True, soft_wrap=True, markup=False)


def _tagged(tag: str, style: str, message: object) -> Text:
    """``tag: message`` with the tag styled and the message verbatim."""
    return Text.assemble((f"{tag}:", style), f" {message}")


LISTEN_HELP = "Zenoh endpoint to listen on (repeatable)."
CONFIG_HELP = (
    "Zenoh JSON5 configuration file, used as is (TLS, authentication, ...); --listen adds endpoints."
)
AGENTS_HELP = f"Local robot-agent processes to start, at most {MAX_AGENTS} (0: wait for remote agents)."
LEASE_HELP = "Seconds an agent may hold a candidate before it is handed to another agent."
STRATEGY_HELP = f"Search strategy: {', '.join(STRATEGIES)} (see: basestation strategies)."
OPTION_HELP = (
    "A strategy option (repeatable), VALUE as JSON or a plain word, e.g. sigma0=0.2, selection=rank; "
    "basestation strategies lists them."
)
EVALUATIONS_HELP = (
    "Stop once this many evaluations are recorded; the generation that reaches it is truncated (only its "
    "first candidates are walked, the strategy is not told)."
)
REEVALUATE_HELP = (
    "Each generation re-measures the K best survivors and averages their fitness (noise handling; "
    "strategies that keep survivors, i.e. ga); 0: off. Hopeless cuts are off while it is on."
)
ROBOT_HELP = (
    "The robot: a name the agents know (ers7, biped, a profile on their search path) or a profile path "
    "(the robot is its file's stem; local agents are pointed at its directory). Its gait spaces and trial "
    "defaults come from the agents that walk it. See docs/robot_profiles.md."
)
ROBOT_WAIT_HELP = (
    "Seconds to wait for an agent that walks the robot (local agents starting, or remote ones) to "
    "describe it, before giving up."
)
INSECURE_HELP = (
    "Allow listening on a non-loopback address without TLS (anyone who reaches the port can join the "
    "run; PROTOCOL.md, Trust). Without it such a --listen is refused."
)
EXPOSED = (
    "anyone who can reach {where} can read every candidate and result, ask for work and walk it (its "
    "results count), give up the leases of agents whose ids it sees, and answer agents' work requests as a "
    "fake run; use TLS for other networks (deploy/zenoh/README.md)"
)
DASHBOARD_HELP = (
    "Serve the live dashboard of the run's directory (basestation dashboard) on 127.0.0.1, in a process of "
    "its own, while the run lasts."
)
REPLAY_BEST_HELP = (
    "At the end, walk the run's K best gaits again on fresh trial seeds (as ordinary candidates, outside "
    "the evaluation budget); best_gait.json is the best by their mean. 0: off."
)
REPLAY_TRIALS_HELP = "Fresh trial seeds each of the --replay-best gaits walks."
FROM_HELP = (
    "Start from an earlier run's best gait (its best_gait.json) instead of the default gait: re-learning "
    "after the field changed. Same robot and gait kind."
)
CARRY_STATE_HELP = (
    "With --from and the earlier run's own strategy, carry its state over where the strategy allows: "
    "cmaes and uh_cmaes start from its search distribution's mean with its step size (at least 0.05; a "
    "--strategy-option sigma0 replaces it), the ga from its last population. Off: the best gait alone "
    "re-learnt faster (README, In-field re-learning)."
)
HOPELESS_HELP = (
    "Pass the fitness a candidate must beat to survive (the GA's worst survivor) to the agents, which stop "
    "a trial that can no longer beat it (cut hopeless); selection is unchanged, walking time is saved."
)


@dataclass(frozen=True)
class Network:
    """How this session reaches agents: Zenoh settings, local agents (count, endpoint, pace), lease in s."""

    settings: ZenohSettings
    agents: int = 2
    connect: str = ""
    agent_pace: float = 0.0
    lease_s: float = 30.0


@app.callback()
def main() -> None:
    """The base station of gaitevo: runs the evolution and hands candidate gaits to robot agents."""


def _within(low: float, high: float | None = None) -> Callable[[float | None], float | None]:
    """An option callback: the value if in [low, high], else a usage error (click names the option) that
    says what is allowed and echoes the value."""

    def check(value: float | None) -> float | None:
        if value is not None and (value < low or (high is not None and value > high)):
            allowed = f"at least {low:g}" if high is None else f"in [{low:g}, {high:g}]"
            raise typer.BadParameter(f"must be {allowed}, got {value:g}")
        return value

    return check


def _plural(count: int, noun: str) -> str:
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


def _resumable(run: RunDir) -> str:
    return f"the run is resumable: {typed_command('basestation')} resume {run.path}"


def _fail(message: object, code: int = 2) -> typer.Exit:
    err.print(_tagged("error", "red", message), highlight=False)
    return typer.Exit(code)


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def _run_id(name: str) -> str:
    """A run id (key chunk) from a run directory's name: other characters become '-', at most 64."""
    return re.sub(r"[^A-Za-z0-9_.-]", "-", name)[:64] or "run"


def _network(
    listen: list[str] | None,
    zenoh_config: Path | None,
    agents: int,
    lease_s: float,
    pace: float,
    insecure: bool = False,
) -> Network:
    """The session's network options, validated before anything is created (ProtocolError or LinkError
    with the reason: a bad port, a host that does not resolve, a port in use, or a non-loopback plain
    endpoint without insecure, which otherwise is warned about)."""
    settings = basestation_settings(listen, zenoh_config)
    exposed = link.check_listen(link.listen_endpoints(settings))
    if exposed and not insecure:
        where = ", ".join(exposed)
        raise link.LinkError(
            f"listening on {where} without TLS: {EXPOSED.format(where=where)}; pass --insecure to do it "
            "anyway"
        )
    if exposed:
        warning = EXPOSED.format(where=", ".join(exposed))
        err.print(_tagged("warning", "yellow", f"no TLS (--insecure): {warning}"), highlight=False)
    connect = local_connect_endpoint((listen or [DEFAULT_ENDPOINT])[0]) if agents else ""
    return Network(settings, agents=agents, connect=connect, agent_pace=pace, lease_s=lease_s)


@contextmanager
def _session(
    network: Network, log_dir: Path, robots_dir: str | None
) -> Iterator[tuple[link.StationSession, LocalAgents]]:
    """The base station's Zenoh session and this session's local agents (logging to log_dir, looking robot
    names up in robots_dir first), started; stopped and closed at the end. SIGTERM becomes Ctrl-C.
    LinkError, or FileNotFoundError if there is no robot-agent to start."""
    signal.signal(signal.SIGTERM, _interrupt)
    station = link.StationSession(network.settings)
    agents = LocalAgents(
        network.agents, network.connect, log_dir, pace=network.agent_pace, robots_dir=robots_dir
    )
    try:
        agents.start()
        yield station, agents
    finally:
        try:
            agents.stop()
        finally:
            station.close()


@contextmanager
def _dashboard(run: RunDir, network: Network, port: int) -> Iterator[None]:
    """The dashboard of the run's parent directory in a process of its own, connected to this session's
    first endpoint, for the block's duration."""
    connect = local_connect_endpoint(_endpoints(network)[0])
    beside = web.Beside(run.path.parent, port, connect, run.path / "dashboard.log")
    beside.start()
    out.print(f"dashboard: {beside.url} (its log: {beside.log})", highlight=False)
    try:
        yield
    finally:
        beside.stop()


def _print_model_changes(spec: RobotSpec) -> None:
    """What the robot is simulated with that is not its model's own, once as the run starts (config.json
    keeps it in robot.model_changes)."""
    if spec.model_changes:
        out.print(f"{spec.name} is simulated with, where its model says otherwise:", highlight=False)
        for line in spec.model_changes:
            out.print(f"  {line}", highlight=False)


def _ask_robot(
    station: link.StationSession, agents: LocalAgents, name: str, wait_s: float, notes: list[str]
) -> RobotSpec:
    """The robot's spec from the agents that walk it (NoRobotSpec if none does within wait_s); what was
    wrong with other answers is shown and added to notes (for the run's events.log)."""

    def note(line: str) -> None:
        err.print(_tagged("warning", "yellow", line), highlight=False)
        notes.append(line)

    who = f"{_plural(len(agents.ids), 'local agent')} starting" if agents.ids else "remote agents"
    out.print(f"waiting for an agent that walks {name} ({who}; up to {wait_s:g} s)", highlight=False)

    def gone() -> str | None:
        if agents.all_exited():
            return f"every local agent exited; see their logs in {agents.log_dir}"
        announced = station.announced()
        local = [announced[i] for i in agents.ids if i in announced]
        if agents.ids and len(local) == len(agents.ids) and not any(name in a.robots for a in local):
            walks = sorted({robot for a in local for robot in a.robots})
            return f"the local agents do not walk it (they walk {', '.join(walks)})"
        return None

    try:
        return wait_for_spec(
            lambda timeout_s: station.robot_answers(name, timeout_s),
            name,
            wait_s,
            note,
            gone=gone,
        )
    except NoRobotSpec as exc:
        logs = f"; the local agents' logs are in {agents.log_dir}" if agents.ids else ""
        raise NoRobotSpec(f"{exc}{logs}") from None


def _drive(
    run: RunDir, evolution: Evolution, network: Network, station: link.StationSession, agents: LocalAgents
) -> None:
    """Run the evolution of a run directory with a display, over the session with its local agents; clean
    stop on Ctrl-C / SIGTERM; a one-line error and exit 1 when every trial of a generation failed or the
    disk refuses a write (the run resumes once that is fixed)."""
    for line in evolution.repairs:
        err.print(_tagged("repaired", "yellow", line), highlight=False)
    start = evolution.status(evolution.progress.generation, 0, 0)
    config = run.config
    budget = [_plural(config["generations"], "generation")] if config.get("generations") else []
    budget += [_plural(config["evaluations"], "evaluation")] if config.get("evaluations") else []
    try:
        with make_display(out, start) as display:
            display.message(
                f"run {config['run_id']} in {run.path}: {config['strategy']} on the {config['gait_kind']} "
                f"gait of {config['trial']['robot']}, fitness {config['trial']['fitness']}, "
                f"{run_conditions(config).describe()}, budget "
                f"{' or '.join(budget)}, from generation {start.generation}, "
                f"{_plural(network.agents, 'local agent')}, listening on {', '.join(_endpoints(network))}"
            )
            evaluator = ZenohEvaluator(station, agents, lease_s=network.lease_s)
            hooks = [RunLog(run), DisplayHooks(display), EventPublisher(evaluator)]
            summary = evolution.run(evaluator, hooks)
    except KeyboardInterrupt:  # said after the live view has gone, so that it is the last line on screen
        out.print(f"stopped; {_resumable(run)}", highlight=False)
        raise typer.Exit(130) from None
    except (link.LinkError, FileNotFoundError, AgentsLost, RunFailed) as exc:
        raise _fail(f"{exc}; {_resumable(run)}", 1) from None
    except OSError as exc:  # the disk is full or read-only: nothing acknowledged is lost
        what = exc.strerror or str(exc)
        where = f" ({exc.filename})" if exc.filename else ""
        resume = f"{typed_command('basestation')} resume {run.path}"
        raise _fail(f"cannot write the run directory{where}: {what}; once fixed: {resume}", 1) from None
    except ValueError as exc:  # a run directory whose checkpoint and results disagree
        raise _fail(f"cannot continue {run.path}: {exc}") from None
    _print_results(run, summary)


def _trial_share_line(run: RunDir) -> str | None:
    """How much of the agents' time went into trials, from summary.json (None before it has a figure)."""
    try:
        summary = run.load_summary() or {}
    except ValueError:
        return None
    figures = [summary.get(k) for k in ("trial_share", "trial_cpu_s", "agent_core_s", "agent_cores")]
    if not all(isinstance(v, int | float) for v in figures):
        return None
    share, cpu_s, core_s, cores = figures
    return (
        f"trials used {share:.0%} of the agents' time: {cpu_s:.1f} s of trial CPU in {core_s:.1f} "
        f"core-seconds ({cores:.1f} cores on average)"
    )


def _endpoints(network: Network) -> list[str]:
    return list(network.settings.inserts.get("listen/endpoints", ["(from the Zenoh configuration)"]))


def _print_results(run: RunDir, summary: dict) -> None:
    def cm(speed: float | None) -> str:
        return "-" if speed is None else f"{100 * speed:.1f} cm/s"

    rows = len((run.load_checkpoint() or {}).get("rows", []))
    truncated = " and one cut short by the evaluation budget" if rows > summary["generations"] else ""
    out.print(
        Text.assemble(
            f"done: {_plural(summary['generations'], 'generation')}{truncated}, "
            f"{_plural(summary['evaluations'], 'evaluation')} in "
            f"{summary['wall_time_s']:.1f} s; initial {cm(summary['initial_speed_m_s'])}, best ",
            (cm(summary["best_speed_m_s"]), "bold"),
        ),
        highlight=False,
    )
    if line := _trial_share_line(run):
        out.print(line, highlight=False)
    out.print(f"results in {run.path}/", highlight=False)
    for name, what in ((SUMMARY, "summary"), (BEST_GAIT, "best gait"), (FITNESS_PNG, "plot")):
        if (run.path / name).exists():
            out.print(f"  {what}: {run.path / name}", highlight=False)
    if (run.path / BEST_GAIT).exists():
        # the gait file names the robot and the trial it was measured on; a profile given as a path is
        # found by its path
        robot, where = run.config["trial"]["robot"], run.config.get("robots_dir")
        option = f" --robot {Path(where) / f'{robot}.toml'}" if where else ""
        command = f"{typed_command('robot-agent')} trial{option} --gait {run.path / BEST_GAIT}"
        out.print(f"replay the best gait: {command}", highlight=False)


@app.command()
def evolve(
    generations: int | None = typer.Option(
        None,
        metavar="N",
        callback=_within(1),
        help="Generations to evolve.",
        show_default="24, or no limit with --evaluations",
    ),
    evaluations: int | None = typer.Option(
        None, metavar="N", callback=_within(1), help=EVALUATIONS_HELP, show_default="no limit"
    ),
    strategy: str = typer.Option("ga", metavar="NAME", help=STRATEGY_HELP),
    strategy_option: list[str] | None = typer.Option(
        None, "--strategy-option", metavar="KEY=VALUE", help=OPTION_HELP, show_default=False
    ),
    population: int | None = typer.Option(
        None,
        metavar="N",
        callback=_within(1, MAX_POPULATION),
        help="The strategy's population option (candidates per generation; the GA's N).",
        show_default="the strategy's",
    ),
    reevaluate: int = typer.Option(0, metavar="K", callback=_within(0), help=REEVALUATE_HELP),
    from_run: Path | None = typer.Option(
        None, "--from", metavar="RUN_DIR", help=FROM_HELP, show_default=False
    ),
    carry_state: bool = typer.Option(False, "--carry-state", help=CARRY_STATE_HELP),
    replay_best: int = typer.Option(
        replay.DEFAULT_BEST, metavar="K", callback=_within(0, replay.MAX_BEST), help=REPLAY_BEST_HELP
    ),
    replay_trials: int = typer.Option(
        replay.DEFAULT_TRIALS, metavar="N", callback=_within(1, replay.MAX_TRIALS), help=REPLAY_TRIALS_HELP
    ),
    robot: str = typer.Option(DEFAULT_ROBOT, metavar="NAME|PATH", help=ROBOT_HELP),
    gait: str | None = typer.Option(
        None,
        metavar="KIND",
        help=f"Gait kind to evolve: {', '.join(GAIT_SPACES)}.",
        show_default="the robot's first kind",
    ),
    fitness: str | None = typer.Option(
        None,
        metavar="vision|true",
        help="The fitness: vision (the robot's own measurement, 30 Hz head camera) or true (ground-truth "
        "speed, no camera).",
        show_default="vision for a robot with a camera, else true",
    ),
    course_m: float | None = typer.Option(
        None,
        metavar="M",
        help="Length of the measured course, m.",
        show_default="the robot's; ers7: 2 with vision, 1 true",
    ),
    time_limit_s: float | None = typer.Option(
        None, metavar="S", help="Walking time allowed, s.", show_default="the robot's; ers7 12, biped 31"
    ),
    carpet_friction: float | None = condition_option("carpet_friction"),
    carpet_softness: float | None = condition_option("carpet_softness"),
    slope_deg: float | None = condition_option("slope_deg"),
    payload_kg: float | None = condition_option("payload_kg"),
    randomise: bool | None = condition_option("randomise"),
    hopeless_cut: bool = typer.Option(True, "--hopeless-cut/--no-hopeless-cut", help=HOPELESS_HELP),
    seed: int = typer.Option(
        0,
        metavar="N",
        callback=_within(0),
        help="Seed of the run: the strategy's and every trial's randomness.",
    ),
    run_dir: Path | None = typer.Option(
        None, metavar="DIR", help="New run directory.", show_default="runs/<time>-seed<SEED>"
    ),
    agents: int = typer.Option(2, metavar="N", callback=_within(0, MAX_AGENTS), help=AGENTS_HELP),
    listen: list[str] | None = typer.Option(
        None, metavar="ENDPOINT", help=LISTEN_HELP, show_default=DEFAULT_ENDPOINT
    ),
    zenoh_config: Path | None = typer.Option(None, metavar="FILE", help=CONFIG_HELP, show_default="none"),
    lease_s: float = typer.Option(30.0, metavar="S", callback=_within(0.1, 86400.0), help=LEASE_HELP),
    agent_pace: float = typer.Option(
        0.0,
        metavar="X",
        callback=_within(0.0),
        help="Local agents walk at most this many times faster than real time (0: unpaced).",
    ),
    robot_wait_s: float = typer.Option(WAIT_S, metavar="S", callback=_within(0.1), help=ROBOT_WAIT_HELP),
    insecure: bool = typer.Option(False, "--insecure", help=INSECURE_HELP),
    dashboard: bool = typer.Option(False, "--dashboard", help=DASHBOARD_HELP),
    dashboard_port: int = typer.Option(
        web.DEFAULT_PORT,
        metavar="PORT",
        callback=_within(1, 65535),
        help="The --dashboard's port on 127.0.0.1.",
    ),
) -> None:
    """Evolve gaits from the default gait, with local agents unless --agents 0, into a new run directory."""
    path = run_dir or Path("runs") / f"{datetime.now():%Y%m%d-%H%M%S}-seed{seed}"
    budget = {"generations": generations if generations or evaluations else 24, "evaluations": evaluations}
    choices = {
        "reevaluate": reevaluate,
        "fitness": fitness,
        "course_m": course_m,
        "time_limit_s": time_limit_s,
        "replay_best": replay_best,
        "replay_trials": replay_trials,
    }
    try:
        options = parse_options(strategy_option or [])
        if carry_state and from_run is None:
            raise ValueError("--carry-state carries an earlier run's state: give that run as --from")
        if from_run is not None:
            gait, carried = _start_from(from_run, strategy, options, gait, carry_state)
        if population is not None:
            if "population" in options:
                raise ValueError("give the population as --population or as a strategy option, not both")
            options["population"] = population
        check_trial_options({"--fitness": fitness, "--course-m": course_m, "--time-limit-s": time_limit_s})
        conditions = field_conditions(
            {
                "carpet_friction": carpet_friction,
                "carpet_softness": carpet_softness,
                "slope_deg": slope_deg,
                "payload_kg": payload_kg,
                "randomise": randomise,
            }
        )
        check_choices(strategy, options, **choices, **budget)  # before agents are asked
        name = robot_name(robot)
        RunDir.check_new(path)
        if dashboard and zenoh_config is not None:
            raise ValueError(
                "--dashboard joins the run over plain TCP; with --zenoh-config, run `basestation dashboard "
                "--zenoh-config` with a monitor's configuration (deploy/zenoh/monitor-mtls.json5) instead"
            )
        network = _network(listen, zenoh_config, agents, lease_s, agent_pace, insecure)  # last: it binds
    except (ValueError, link.LinkError) as exc:  # ProtocolError included
        raise _fail(exc) from None
    run: RunDir | None = None
    try:
        with _session(network, path.with_name(f".{path.name}.agents"), name.profile_dir) as (station, local):
            notes: list[str] = []
            spec = _ask_robot(station, local, name.name, robot_wait_s, notes)
            try:
                make_config = lambda path: new_config(  # noqa: E731
                    _run_id(path.name),
                    seed,
                    strategy,
                    options,
                    robot=spec,
                    robots_dir=name.profile_dir,
                    gait_kind=gait,
                    hopeless_cut=hopeless_cut,
                    conditions=conditions,
                    **choices,
                    **budget,
                    lease_s=lease_s,
                    agents=agents,
                    agent_pace=agent_pace,
                    listen=listen or ([] if zenoh_config else [DEFAULT_ENDPOINT]),
                    zenoh_config=None if zenoh_config is None else str(zenoh_config),
                    insecure=insecure,
                    from_run=None if from_run is None else str(from_run),
                    from_carried=carried if from_run is not None else None,
                )
                run = _create(path, make_config, unique=run_dir is None)
                evolution = Evolution(run)
            except ValueError as exc:  # ProtocolError included
                raise _fail(exc) from None
            local.move_logs(run.path / "agents")
            for line in notes:
                run.log(line)
            _print_model_changes(spec)
            with _dashboard(run, network, dashboard_port) if dashboard else nullcontext():
                _drive(run, evolution, network, station, local)
    except KeyboardInterrupt:
        err.print("stopped before the run started", highlight=False)
        raise typer.Exit(130) from None
    except link.OpenError as exc:
        raise _fail(exc) from None
    except (link.LinkError, FileNotFoundError, NoRobotSpec) as exc:
        raise _fail(exc, 1) from None
    except OSError as exc:  # the run directory cannot be made (disk full, read-only)
        raise _fail(f"cannot create the run directory {path}: {exc.strerror or exc}", 1) from None
    finally:
        if run is not None:
            run.unlock()


def _start_from(
    run_dir: Path, strategy: str, options: dict, gait: str | None, carry_state: bool
) -> tuple[str, list[str]]:
    """Make the earlier run's best gait the strategy's initial_gait, then with ``carry_state`` add what
    its strategy state carries over (Strategy.carry_over) when the run used this strategy; the gait kind
    to evolve (its own) and the names of the options carried from the state. ValueError if the run has no
    best gait, its state cannot be read, or the options already name an initial gait or another kind."""
    path = run_dir / BEST_GAIT
    if not path.is_file():
        raise ValueError(f"--from {run_dir}: no {BEST_GAIT} there (not a run directory, or nothing walked)")
    best = GaitFile.read(path)
    if "initial_gait" in options:
        raise ValueError("give the starting gait as --from or as the initial_gait option, not both")
    if gait is not None and gait != best.gait_kind:
        raise ValueError(f"--from {run_dir} holds a {best.gait_kind} gait, not --gait {gait}")
    options["initial_gait"] = dict(best.params)
    state = _carried_state(run_dir, strategy) if carry_state else {}
    carried = {k: v for k, v in state.items() if k == "initial_gait" or k not in options}
    options.update(carried)
    return str(best.gait_kind), sorted(carried)


def _carried_state(run_dir: Path, strategy: str) -> dict:
    """What the strategy state of an earlier run of this strategy carries over to a new run ({} for another
    strategy, or a directory without a config and checkpoint: a best gait alone); ValueError naming the run
    if its state cannot be read."""
    if not (run_dir / CONFIG).is_file():
        return {}
    try:
        config = json.loads((run_dir / CONFIG).read_text(encoding="utf-8"))
        if config.get("strategy") != strategy or not (run_dir / CHECKPOINT).is_file():
            return {}
        checkpoint = json.loads((run_dir / CHECKPOINT).read_text(encoding="utf-8"))
        check_checkpoint(checkpoint)
        earlier = strategy_from_state(run_space(config), checkpoint["strategy"])
    except (OSError, ValueError, KeyError, TypeError) as exc:  # JSONDecodeError and ProtocolError included
        raise ValueError(
            f"--from {run_dir}: cannot read its {strategy} state to carry it over: {exc}"
        ) from None
    return earlier.carry_over()


def _create(path: Path, make_config: Callable[[Path], dict], unique: bool) -> RunDir:
    """The new run directory at path with make_config(path), locked; with unique (a default name) the next
    free name path-2, path-3, ... if another run took it, even one started at the same moment."""
    for k in range(1, 1000):
        candidate = path if k == 1 else path.with_name(f"{path.name}-{k}")
        try:
            return RunDir.create(candidate, make_config(candidate))
        except RunExists:
            if not unique:
                raise
    raise RunExists(f"no free run directory name like {path}")


@app.command()
def strategies() -> None:
    """List the search strategies and their options with defaults (give them as --strategy-option K=V)."""
    for name, cls in STRATEGIES.items():
        out.print(Text.assemble((name, "bold"), f": {SUMMARIES[name]}"), highlight=False)
        for option, default in cls.default_options().items():
            shown = json.dumps(default) if default is None or isinstance(default, bool) else default
            out.print(f"  {option} = {shown}: {OPTION_DOCS[name][option]}", highlight=False)
    out.print(BUDGET_ADVICE[0].upper() + BUDGET_ADVICE[1:], highlight=False)


@app.command()
def resume(
    run_dir: Path = typer.Argument(..., metavar="RUN_DIR", help="The run directory to continue."),
    agents: int | None = typer.Option(
        None, metavar="N", callback=_within(0, MAX_AGENTS), help=AGENTS_HELP, show_default=AS_STARTED
    ),
    listen: list[str] | None = typer.Option(
        None, metavar="ENDPOINT", help=LISTEN_HELP, show_default=AS_STARTED
    ),
    zenoh_config: Path | None = typer.Option(None, metavar="FILE", help=CONFIG_HELP, show_default=AS_STARTED),
    lease_s: float | None = typer.Option(
        None, metavar="S", callback=_within(0.1, 86400.0), help=LEASE_HELP, show_default=AS_STARTED
    ),
    insecure: bool | None = typer.Option(
        None, "--insecure/--no-insecure", help=INSECURE_HELP, show_default=AS_STARTED
    ),
) -> None:
    """Continue a stopped or crashed run: same seed stream, same population, nothing acknowledged lost."""
    try:
        run = RunDir.open(run_dir)
        run.lock()
    except ValueError as exc:  # RunLocked included
        raise _fail(f"cannot resume {run_dir}: {exc}", 1 if isinstance(exc, RunLocked) else 2) from None
    except OSError as exc:  # a read-only run directory cannot be locked (nor written)
        raise _fail(f"cannot resume {run_dir}: {exc.strerror or exc} ({exc.filename})", 1) from None
    try:
        _resume(run, agents, listen, zenoh_config, lease_s, insecure)
    finally:
        run.unlock()


def _resume(
    run: RunDir,
    agents: int | None,
    listen: list[str] | None,
    zenoh_config: Path | None,
    lease_s: float | None,
    insecure: bool | None,
) -> None:
    """resume's work on a locked run directory."""
    try:
        evolution = Evolution(run)
        config = run.config
        if evolution.complete:
            for line in evolution.repairs:
                err.print(_tagged("repaired", "yellow", line), highlight=False)
            report = f"{typed_command('basestation')} report {run.path}"
            out.print(f"run {run.path} is already complete; see {report}", highlight=False)
            return
        if zenoh_config is None and not listen and config.get("zenoh_config"):
            zenoh_config = Path(config["zenoh_config"])
        network = _network(
            listen or config.get("listen") or None,
            zenoh_config,
            config.get("agents", 2) if agents is None else agents,
            config.get("lease_s", 30.0) if lease_s is None else lease_s,
            float(config.get("agent_pace", 0.0)),
            bool(config.get("insecure", False)) if insecure is None else insecure,
        )
    except (ValueError, link.LinkError) as exc:
        raise _fail(f"cannot resume {run.path}: {exc}") from None
    except OSError as exc:  # a read-only run directory cannot even be repaired
        raise _fail(f"cannot resume {run.path}: {exc.strerror or exc}", 1) from None
    try:
        with _session(network, run.path / "agents", config.get("robots_dir")) as (station, local):
            _drive(run, evolution, network, station, local)
    except KeyboardInterrupt:
        err.print(f"stopped; {_resumable(run)}", highlight=False)
        raise typer.Exit(130) from None
    except link.OpenError as exc:
        raise _fail(exc) from None
    except (link.LinkError, FileNotFoundError) as exc:
        raise _fail(f"{exc}; {_resumable(run)}", 1) from None


ERRORS_SHOWN = 10  # error reports a report lists one by one


def _print_endings(records: list[Outcome]) -> None:
    """How the recorded trials ended (completed or their cut reason) and the error reports, the first
    ERRORS_SHOWN of them with their message."""
    endings = cut_reasons(records)
    if endings:
        completed = endings.pop("completed", 0)
        cuts = ", ".join(f"{count} {ending}" for ending, count in endings.items())
        out.print(
            f"how trials ended: {completed} completed" + (f"; cut: {cuts}" if cuts else ""), highlight=False
        )
    errors = [r for r in records if not r.is_result]
    if errors:
        codes = Counter(r.error_code for r in errors)
        by_code = ", ".join(f"{count} {code}" for code, count in sorted(codes.items()))
        out.print(f"{_plural(len(errors), 'error report')}: {by_code}", highlight=False)
        for record in errors[:ERRORS_SHOWN]:
            out.print(
                f"  {record.candidate_id} on {record.agent_id}: {record.error_code}: {record.error_message}",
                highlight=False,
            )
        if len(errors) > ERRORS_SHOWN:
            out.print(f"  ... and {len(errors) - ERRORS_SHOWN} more in {RESULTS}", highlight=False)


def _print_replay(replayed: object) -> None:
    """summary.json's replay of the best gaits as a table: mean and sd of measured and true speed."""
    if not isinstance(replayed, dict) or not replayed.get("gaits"):
        return

    def cm(mean: float | None, sd: float | None) -> str:
        return "-" if mean is None else f"{100 * mean:.1f}" + ("" if sd is None else f" ± {100 * sd:.1f}")

    table = Table(title=f"The best {replayed['best']} gaits again, on {replayed['trials']} fresh trial seeds")
    for name in ("rank", "first walked", "search cm/s", "measured cm/s", "true cm/s", "completed", "best"):
        table.add_column(name, justify="right")
    for row in replayed["gaits"]:
        search = row["search_mean_fitness"]
        table.add_row(
            f"#{row['rank']}",
            row["candidate_id"],
            f"{100 * search:.1f}" if -10 <= search <= 10 else "-",
            cm(row["speed_mean_m_s"], row["speed_sd_m_s"]),
            cm(row["true_speed_mean_m_s"], row["true_speed_sd_m_s"]),
            f"{row['completed']}/{row['trials']}",
            "best" if row["rank"] == replayed["best_rank"] else "",
        )
    out.print(table)


@app.command()
def report(
    run_dir: Path = typer.Argument(..., metavar="RUN_DIR", help="A finished or running run directory."),
) -> None:
    """Print the per-generation table of a run and write (or refresh) its fitness.png."""
    try:
        run = RunDir.open(run_dir)
        config = run.config
        check_config(config)
        checkpoint = run.load_checkpoint()
        if checkpoint is not None:
            check_checkpoint(checkpoint)
        every = run.results().records
        records = [r for r in every if not replay.is_replay(r)]  # the search's
        checkpoint, rolled_back = resume_point(checkpoint, records)
        checkpoint = checkpoint or {}
        rows = checkpoint.get("rows", [])
        summary = run.load_summary() or {}
        failure = summary.get("failure")
        if failure is not None and not isinstance(failure, str):
            raise ValueError(f"{run.path / SUMMARY} 'failure' must be null or text, got {failure!r:.80}")
    except ValueError as exc:
        raise _fail(f"cannot report on {run_dir}: {exc}") from None
    if rolled_back:
        err.print(_tagged("warning", "yellow", f"{rolled_back} (on resume)"), highlight=False)
    out.print(generations_table(rows, title=f"Run {config.get('run_id', run.path.name)}"))
    generation = checkpoint.get("generation", 0)
    ids = {c["candidate_id"] for c in checkpoint.get("candidates", [])}
    recorded = sum(1 for r in records if r.candidate_id in ids)
    generations, evaluations = config.get("generations"), config.get("evaluations")
    if (generations is not None and generation >= generations) or (
        evaluations is not None and len(records) >= evaluations
    ):
        state = "complete"
    elif failure:
        state = f"stopped: {failure}"
    else:
        of = f" ({generation + 1} of {generations})" if generations is not None else ""
        state = f"generation {generation}{of}: {recorded}/{len(ids)} candidates evaluated"
    replayed = len(every) - len(records)
    also = f" (and {_plural(replayed, 'replay trial')})" if replayed else ""
    out.print(f"{_plural(len(records), 'evaluation')}{also} recorded; {state}", highlight=False)
    out.print(f"field: {run_conditions(config).describe()}", highlight=False)
    _print_endings(every)
    _print_replay(summary.get("replay"))
    if line := _trial_share_line(run):
        out.print(line, highlight=False)
    if rows:
        run.write_generations_csv(rows)
        out.print(f"plot: {run.plot_fitness(rows)}", highlight=False)
        out.print(f"table: {run.path / GENERATIONS_CSV}", highlight=False)
    if (run.path / BEST_GAIT).exists():
        out.print(f"best gait: {run.path / BEST_GAIT}", highlight=False)


@app.command(name="dashboard")
def dashboard_command(
    runs_dir: Path = typer.Argument(
        Path("runs"), metavar="RUNS_DIR", help="The directory of the run directories to show."
    ),
    port: int = typer.Option(
        web.DEFAULT_PORT,
        metavar="PORT",
        callback=_within(0, 65535),
        help="Port to serve the page on (0: any).",
    ),
    host: str = typer.Option(
        "127.0.0.1",
        metavar="ADDRESS",
        help="Address to serve the page on: 127.0.0.1 for this machine only; another address makes the "
        "read-only page visible to everyone who can reach it (there is no login).",
    ),
    connect: list[str] | None = typer.Option(
        None,
        metavar="ENDPOINT",
        help="Zenoh endpoint of the base station (repeatable).",
        show_default=DEFAULT_ENDPOINT,
    ),
    zenoh_config: Path | None = typer.Option(
        None,
        metavar="FILE",
        help="Zenoh JSON5 configuration file, used as is: a monitor's credentials on a secured network "
        "(deploy/zenoh/monitor-mtls.json5); --connect replaces its endpoints.",
        show_default="none",
    ),
    exit_with_parent: bool = typer.Option(False, hidden=True),
) -> None:
    """Serve a live, read-only web page of the runs in RUNS_DIR: their curves, agents, best gaits, events."""
    try:
        settings = agent_settings(connect, zenoh_config)  # a monitor connects as an agent does
        link.zenoh_config(settings)
    except (ValueError, link.LinkError) as exc:
        raise _fail(exc) from None

    def ready(url: str) -> None:
        out.print(f"dashboard of {runs_dir} on {url} (Ctrl-C to stop)", highlight=False)

    def say(line: str) -> None:
        out.print(line, highlight=False)

    try:
        web.serve(runs_dir, settings, host, port, ready, exit_with_parent, say)
    except OSError as exc:
        raise _fail(f"cannot serve on {host}:{port}: {exc.strerror or exc}", 1) from None
