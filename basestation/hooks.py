"""What attaches to a run without being part of its loop: hooks, named for when they run.

The evolution loop (basestation.evolution) calls every hook it was given at these moments; a hook overrides
the methods it needs (each does nothing by default) and must return quickly (the loop waits for it):

- ``on_log(line)``: a line for the run's log (session start and end, a lost agent, an expired lease, ...);
- ``after_dispatch(candidate, agent_id)``: a candidate was handed to an evaluator (the agent of that id;
  None: a pool worker);
- ``after_result(result)``: a Result was recorded durably;
- ``after_error(report)``: an ErrorReport was recorded durably as a candidate's outcome;
- ``while_waiting(status)``: every tick (about 20 a second) while a generation is being evaluated;
- ``after_generation(status)``: every outcome of a generation is recorded (and the strategy told).

The run directory's events.log (``RunLog``) and the operator's display (``DisplayHooks``) are hooks; so is
publishing on the run's Zenoh event keys (basestation.evaluators.EventPublisher).
"""

from __future__ import annotations

from basestation.display import PlainDisplay, Status
from basestation.run_dir import RunDir
from protocol import Candidate, ErrorReport, Result


class Hooks:
    """A hook that does nothing; subclass it and override the moments you need."""

    def on_log(self, line: str) -> None:
        """A line for the run's log."""

    def after_dispatch(self, candidate: Candidate, agent_id: str | None) -> None:
        """A candidate was handed out to agent_id, None for no agent (candidate.attempt > 1: again, after
        a lease ended)."""

    def after_result(self, result: Result) -> None:
        """A Result was recorded."""

    def after_error(self, report: ErrorReport) -> None:
        """An ErrorReport was recorded as a candidate's outcome."""

    def while_waiting(self, status: Status) -> None:
        """A tick while a generation is being evaluated."""

    def after_generation(self, status: Status) -> None:
        """A generation is complete."""


class RunLog(Hooks):
    """Writes the log lines to the run directory's events.log."""

    def __init__(self, run: RunDir) -> None:
        self.run = run

    def on_log(self, line: str) -> None:
        self.run.log(line)


class DisplayHooks(Hooks):
    """Shows the run's progress on a display: live between generations, a line after each."""

    def __init__(self, display: PlainDisplay) -> None:
        self.display = display

    def while_waiting(self, status: Status) -> None:
        self.display.update(status)

    def after_generation(self, status: Status) -> None:
        self.display.generation_done(status)
