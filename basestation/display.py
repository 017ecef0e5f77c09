"""What the operator sees during a run: a live rich view on a terminal, one line per generation otherwise."""

from __future__ import annotations

from dataclasses import dataclass
from types import TracebackType

from rich.console import Console, Group
from rich.live import Live
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

# the ETA from the session's whole rate, not the last 30 s (rich's default): a generation's first results
# come in a burst as the agents start, and a short window made early ETAs jump (0:36 -> 2:37 -> 1:27)
SPEED_ESTIMATE_S = 24 * 3600.0


@dataclass(frozen=True)
class Status:
    """The state of a run at one moment. Speeds in m/s (None before there is one)."""

    generation: int  # the generation being evaluated (or just done), numbered from 0 as everywhere
    generations: int | None  # generations planned (None: no limit)
    budget: int | None  # evaluations planned (None: no limit)
    done: int  # outcomes recorded in this generation
    size: int  # candidates in this generation
    best_speed_m_s: float | None  # best walk of the run so far
    mean_speed_m_s: float | None  # population mean of the last completed generation
    agents_alive: int
    evaluations: int  # outcomes recorded in the whole run
    evaluations_per_s: float  # in this session
    redispatched: int
    rejected: int


def _cm_s(speed: float | None) -> str:
    return "-" if speed is None else f"{100 * speed:.1f} cm/s"


def _of(count: int, total: int | None) -> str:
    return f"{count}" if total is None else f"{count}/{total}"


def _generation(status: Status) -> str:
    """ "generation 2 (3 of 8)": its number (from 0, as in candidate ids, the report, CSV and plot) and
    which one of the planned it is."""
    if status.generations is None:
        return f"generation {status.generation}"
    number = min(status.generation, status.generations - 1)
    return f"generation {number} ({number + 1} of {status.generations})"


class PlainDisplay:
    """One line per completed generation and plain messages: for logs, pipes and CI."""

    def __init__(self, console: Console) -> None:
        self.console = console

    def __enter__(self) -> PlainDisplay:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def update(self, status: Status) -> None:
        """Nothing between generations."""

    def generation_done(self, status: Status) -> None:
        self.console.print(
            f"{_generation(status)} done: best {_cm_s(status.best_speed_m_s)}, "
            f"mean {_cm_s(status.mean_speed_m_s)}, {_of(status.evaluations, status.budget)} evaluations, "
            f"agents alive {status.agents_alive}, {status.evaluations_per_s:.1f} evaluations/s",
            highlight=False,
        )

    def message(self, text: str) -> None:
        self.console.print(text, highlight=False)


class LiveDisplay(PlainDisplay):
    """A progress bar (with ETA) over the evaluation budget if there is one, else over the generations, and
    a table of the run's figures, refreshed live."""

    def __init__(self, console: Console, start: Status) -> None:
        super().__init__(console)
        self._by_evaluations = start.budget is not None
        total = start.budget if self._by_evaluations else start.generations
        self._progress = Progress(
            TextColumn("[bold]evaluations" if self._by_evaluations else "[bold]generations"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
            speed_estimate_period=SPEED_ESTIMATE_S,
        )
        self._task = self._progress.add_task("evolve", total=total)
        self._show(start)
        self._live = Live(self._progress, console=console, refresh_per_second=4)

    def __enter__(self) -> LiveDisplay:
        self._live.__enter__()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._live.__exit__(exc_type, exc, tb)

    def _show(self, status: Status) -> None:
        if self._by_evaluations:
            completed = float(status.evaluations)
        else:
            completed = status.generation + (status.done / status.size if status.size else 0.0)
        self._progress.update(self._task, completed=completed)

    def update(self, status: Status) -> None:
        self._show(status)
        grid = Table.grid(padding=(0, 3))
        for _ in range(4):
            grid.add_column()
        grid.add_row(
            Text.from_markup(f"[bold]{_generation(status)}[/]"),
            f"candidates {status.done}/{status.size}",
            Text.from_markup(f"best [bold green]{_cm_s(status.best_speed_m_s)}[/]"),
            f"mean {_cm_s(status.mean_speed_m_s)}",
        )
        grid.add_row(
            Text.from_markup(f"agents alive [bold]{status.agents_alive}[/]"),
            f"{status.evaluations_per_s:.1f} evaluations/s",
            f"{_of(status.evaluations, status.budget)} evaluations",
            f"re-dispatched {status.redispatched}, rejected {status.rejected}",
        )
        self._live.update(Group(self._progress, grid))

    def generation_done(self, status: Status) -> None:
        self.update(status)


def make_display(console: Console, start: Status) -> PlainDisplay:
    """The live view (starting from the run's status) when the console is a terminal, else the plain one."""
    if console.is_terminal:
        return LiveDisplay(console, start)
    return PlainDisplay(console)
