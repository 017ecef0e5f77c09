"""The evolution loop (the only one): the strategy's ask/tell, an evaluator and the run directory, together.

Per generation: ask the strategy; save the checkpoint (strategy state right after ask, and the generation's
candidates); hand the candidates that have no recorded outcome yet to the evaluator (basestation.evaluators:
agents over Zenoh, or an in-process pool), which records each outcome durably; wait until every candidate
has one, telling the hooks (basestation.hooks: display, events.log, event publishing) what happens; tell the
strategy; write generations.csv, fitness.png, summary.json and best_gait.json. A run resumes from its
checkpoint and results.jsonl: the strategy state gives the same candidates again, and only those without
an outcome are dispatched.

Budget (run_config.budget): the run ends after ``generations`` told generations or once ``evaluations``
outcomes are recorded, whichever comes first. A generation that would overshoot the evaluation budget is
truncated: only its first candidates (in ask order) are dispatched, their outcomes are recorded and the
strategy is not told, so every run of a comparison spends exactly the same number of trials.

Hopeless cuts (run_config.hopeless_cut): each candidate's TrialSettings.must_beat_m_s is the strategy's
must_beat() when that is a completed walk's speed (outcomes.must_beat_m_s), else None.

Checkpoint (checkpoint.json): ``generation``, ``strategy`` (its state), ``candidates`` (candidate_id, params,
seed of each), ``rows`` (generations.csv so far), ``counters`` (redispatched, rejected_messages,
wall_time_s of the sessions before, as of that checkpoint) and ``previous`` (the checkpoint of the
generation before, without its own ``previous``; null in generation 0). Counts of a session after its
last checkpoint are lost if it is killed; recorded outcomes never are.

On resume the checkpoint and results.jsonl are cross-checked (``resume_point``): each told generation's
row counts its records. A record lost from the generation before the checkpoint's (a torn last line, cut)
rolls the run back to ``previous``, so that the candidate is walked again (the strategy then asks the same
candidates of the later generation); any other disagreement (a checkpoint ahead of its records, records
beyond it) is refused with what is wrong.

Loud failure: when every trial of a generation (two or more) comes back as the same error report (a
renderer missing on every agent, a model error), the run stops with RunFailed saying what failed, the
agents' text included; those error records are taken back out of results.jsonl (they are no outcome of
the candidates) and summary.json says why the run stopped, so a resume after the fix walks them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from basestation import outcomes as oc
from basestation import replay as rp
from basestation.display import Status
from basestation.evaluators import Evaluator
from basestation.flow_control import Pending, Stats
from basestation.hooks import Hooks
from basestation.outcomes import Outcome
from basestation.run_config import budget, check_config, hopeless_cut, run_space, trial_settings
from basestation.run_dir import GENERATION_COLUMNS, RunDir
from basestation.strategies import Strategy, make_strategy, strategy_from_state

TICK_S = 0.05
OUTPUTS_EVERY_S = 5.0  # summary, best gait and CSV while running; always at the end
PLOT_EVERY_S = 60.0  # fitness.png while running (drawing it holds the interpreter for ~0.1 s)
COUNTERS = ("redispatched", "rejected_messages", "wall_time_s")


class RunFailed(RuntimeError):
    """Every trial of a generation failed the same way: the run cannot go on until that is fixed."""


@dataclass
class _Progress:
    generation: int = 0
    rows: list[dict[str, Any]] = field(default_factory=list)
    counters: dict[str, float] = field(
        default_factory=lambda: {
            "redispatched": 0,
            "rejected_messages": 0,
            "wall_time_s": 0.0,
            "agent_core_s": 0.0,
        }
    )


class Evolution:
    """One run directory's evolution, new or resumed; run() drives it to the end of its budget."""

    def __init__(self, run: RunDir) -> None:
        """The run directory's evolution; ValueError naming the file, the field and the problem for a
        damaged config, checkpoint or results file (and for ones that disagree). Repairs the tail of
        results.jsonl (``repairs``: what was done, for the operator) and, if a record of the generation
        before the checkpoint's was lost, rolls back to that generation (said in ``repairs`` too)."""
        self.run_dir = run
        self.config = run.config
        check_config(self.config)
        self.space = run_space(self.config)
        self.generations, self.budget = budget(self.config)
        recorded = run.results().records
        self.records = [r for r in recorded if not rp.is_replay(r)]  # the search's
        self.replay_records = [r for r in recorded if rp.is_replay(r)]
        self.replay_plan = rp.Plan.of(self.config)
        checkpoint = run.load_checkpoint()
        if checkpoint is not None:
            check_checkpoint(checkpoint)
        self.repairs = run.repair_results()
        checkpoint, rolled_back = resume_point(checkpoint, self.records)
        if rolled_back:
            self.repairs.append(rolled_back)
            run.log(rolled_back)
        self._best = oc.best_walk(self.records)
        self._outputs_at = -math.inf  # when outputs, and the plot, were last written (monotonic s)
        self._plotted_at = time.monotonic()
        self._by_params = {}
        for record in self.records:
            self._by_params.setdefault(self._params_key(record.params), record)
        if checkpoint is None:
            self.strategy: Strategy = make_strategy(
                self.config["strategy"],
                self.space,
                self.config["seed"],
                reevaluate=self.config.get("reevaluate", 0),
                **self.config["strategy_options"],
            )
            self.progress = _Progress()
        else:
            try:
                self.strategy = strategy_from_state(self.space, checkpoint["strategy"])
            except (ValueError, TypeError, KeyError, AttributeError, IndexError) as exc:
                raise ValueError(f"checkpoint.json 'strategy' is not a valid strategy state: {exc}") from None
            self.progress = _Progress(checkpoint["generation"], checkpoint["rows"], checkpoint["counters"])
        self._checkpointed = checkpoint["candidates"] if checkpoint else None
        self._leases = run.leases()  # the sessions' before: their agents may still submit under them
        self._previous = checkpoint.get("previous") if checkpoint else None  # for the next checkpoint
        self._saved: dict[str, Any] | None = None
        self._evaluator: Evaluator | None = None
        self._hooks: tuple[Hooks, ...] = ()
        self._session_start = time.monotonic()
        self._core_s, self._cores, self._cores_since = 0.0, 0, self._session_start

    @property
    def finished(self) -> bool:
        """The budget is spent, or the strategy has nothing more to try."""
        return (
            (self.generations is not None and self.progress.generation >= self.generations)
            or (self.budget is not None and len(self.records) >= self.budget)
            or self.strategy.stop()
        )

    @property
    def complete(self) -> bool:
        """The search is finished and its best gaits have been walked again (basestation.replay)."""
        return self.finished and len(self.replay_records) >= len(self._replay_items())

    # ----- the loop

    def run(self, evaluator: Evaluator, hooks: Sequence[Hooks] = ()) -> dict[str, Any]:
        """Evolve until the budget is spent, with the evaluator walking the candidates and the hooks told
        what happens; the summary.

        KeyboardInterrupt (Ctrl-C, or SIGTERM turned into it by the CLI) stops it, leaving a resumable run;
        what the evaluator raises (LinkError, FileNotFoundError: no robot-agent, AgentsLost) ends it.
        """
        self._session_start = time.monotonic()
        self._core_s, self._cores, self._cores_since = 0.0, 0, self._session_start
        self._evaluator, self._hooks = evaluator, tuple(hooks)
        try:
            run_id, keep_leases = self.config["run_id"], self.run_dir.append_leases
            self._emit("log", evaluator.start(run_id, self.run_dir.append_results, self._emit, keep_leases))
            self._agent_core_s()
            while True:
                vectors = self.strategy.ask()
                items = self._items(vectors)
                known = {r.candidate_id: r for r in self.records if r.generation == self.progress.generation}
                self._check_resumed(items, known)
                self._checkpoint(items)
                if self.finished:
                    break
                batch = items[: self._room(known)]
                leases, self._leases = self._leases, []  # the resumed generation's are among them
                evaluator.add(batch, known, leases)
                if time.monotonic() - self._outputs_at >= OUTPUTS_EVERY_S:
                    self._write_outputs(final=False)  # the last generation's, while agents walk this one
                outcomes = self._wait(evaluator, batch, known)
                self._check_failures(batch, outcomes, known)
                generation = self.progress.generation  # _tell moves on to the next
                self._record(batch, outcomes, known)
                if len(batch) == len(items):
                    self._tell(vectors, items, outcomes)
                else:  # truncated by the evaluation budget: recorded, not told
                    self.progress.rows.append(self._row(batch, outcomes))
                done = self.status(generation, len(batch), len(batch))
                for hook in self._hooks:
                    hook.after_generation(done)
            self._replay(evaluator)
            self.run_dir.load_plotting()  # fitness.png's library, while the agents are let go
            evaluator.finish()
        finally:
            try:
                evaluator.close()
            finally:
                self._emit("log", "session ended")
        return self._write_outputs()

    def _emit(self, kind: str, payload: Any) -> None:
        """Pass an evaluator's event to every hook: ("log", str), ("candidate", (Candidate, agent id or
        None)), ("result", Result) or ("error", ErrorReport)."""
        for hook in self._hooks:
            if kind == "log":
                hook.on_log(payload)
            elif kind == "candidate":
                hook.after_dispatch(*payload)
            elif kind == "error":
                hook.after_error(payload)
            else:
                hook.after_result(payload)

    def _items(self, vectors: list) -> list[Pending]:
        gen, seed = self.progress.generation, int(self.config["seed"])
        must_beat = oc.must_beat_m_s(self.strategy.must_beat()) if hopeless_cut(self.config) else None
        trial = trial_settings(self.config, 0, must_beat)  # validated once; each candidate has its seed
        return [
            Pending(
                candidate_id=oc.candidate_id(gen, k),
                generation=gen,
                gait_kind=self.space.kind,
                params=self.space.from_vector(vector),
                trial=trial.replace(seed=oc.trial_seed(seed, gen, k)),
            )
            for k, vector in enumerate(vectors)
        ]

    def _replay_items(self) -> list[Pending]:
        """The replay's candidates: the search's best gaits, each on the replay's trial seeds."""
        plan, seed = self.replay_plan, int(self.config["seed"])
        trials = [trial_settings(self.config, rp.replay_seed(seed, j), None) for j in range(plan.trials)]
        return [
            Pending(
                candidate_id=rp.candidate_id(rank, j),
                generation=self.progress.generation,
                gait_kind=self.space.kind,
                params=gait["params"],
                trial=trial,
            )
            for rank, gait in enumerate(rp.chosen_gaits(self.records, self.space, plan.best))
            for j, trial in enumerate(trials)
        ]

    def _replay(self, evaluator: Evaluator) -> None:
        """Walk the replay's candidates that have no record yet, as ordinary candidates; record them."""
        items = self._replay_items()
        known = {r.candidate_id: r for r in self.replay_records}
        if not items or all(i.candidate_id in known for i in items):
            return
        plan = self.replay_plan
        self._emit("log", f"replay: the best {plan.best} gaits again, on {plan.trials} fresh seeds each")
        evaluator.add(items, known)
        outcomes = self._wait(evaluator, items, known)
        self.replay_records += [outcomes[i.candidate_id] for i in items if i.candidate_id not in known]

    def _room(self, known: Mapping[str, Outcome]) -> int | None:
        """How many of this generation's candidates the evaluation budget allows (None: all of them)."""
        if self.budget is None:
            return None
        return self.budget - (len(self.records) - len(known))

    def _check_resumed(self, items: list[Pending], known: Mapping[str, Outcome]) -> None:
        """On resume, the strategy must ask for the checkpoint's candidates again, and the recorded outcomes
        must be of those candidates; ValueError otherwise (a corrupt or foreign run directory)."""
        expected, self._checkpointed = self._checkpointed, None
        if expected is not None:
            asked = [
                {"candidate_id": i.candidate_id, "params": i.params, "seed": i.trial.seed} for i in items
            ]
            if asked != expected:
                raise ValueError(
                    "the checkpoint's strategy state does not give back the checkpoint's candidates"
                )
        by_id = {i.candidate_id: i for i in items}
        for cid, record in known.items():
            if cid not in by_id or record.params != by_id[cid].params:
                raise ValueError(
                    f"results.jsonl has an outcome for {cid} that is not the checkpoint's candidate"
                )

    def _wait(
        self, evaluator: Evaluator, items: list[Pending], known: Mapping[str, Outcome]
    ) -> dict[str, Outcome]:
        """Every candidate's outcome, once all have one; keeps the evaluator and the hooks going."""
        ids = [i.candidate_id for i in items]
        while not evaluator.wait(TICK_S):
            evaluator.poll()
            self._agent_core_s()
            done = len(ids) - evaluator.stats().open
            status = self.status(self.progress.generation, done, len(ids), done - len(known))
            for hook in self._hooks:
                hook.while_waiting(status)
        evaluator.poll()
        return evaluator.outcomes(ids)

    def _record(
        self, items: list[Pending], outcomes: Mapping[str, Outcome], known: Mapping[str, Outcome]
    ) -> None:
        """Add this session's new outcomes of the generation to the run's records."""
        for item in items:
            if item.candidate_id not in known:
                record = outcomes[item.candidate_id]
                self.records.append(record)
                self._by_params.setdefault(self._params_key(record.params), record)
                self._best = oc.best_walk([r for r in (self._best, record) if r is not None])

    def _check_failures(
        self, items: list[Pending], outcomes: Mapping[str, Outcome], known: Mapping[str, Outcome]
    ) -> None:
        """RunFailed if every trial of the generation walked in this session (two or more) came back as
        the same error report; its records are first cut from results.jsonl and summary.json says why."""
        new = [outcomes[i.candidate_id] for i in items if i.candidate_id not in known]
        reasons = {(o.error_code, o.error_message) for o in new if not o.is_result}
        if len(new) < 2 or len(reasons) != 1 or any(o.is_result for o in new):
            return
        code, message = reasons.pop()
        failure = (
            f"every trial of generation {self.progress.generation} failed on the agents with {code}: "
            f"{message}; fix that on the agents (see their logs)"
        )
        self.run_dir.drop_last_results(len(new))
        self.run_dir.log(f"stopped: {failure} (its {len(new)} error records were taken back out)")
        self.run_dir.write_summary({**self.summary(), "failure": failure})
        raise RunFailed(failure)

    def _tell(self, vectors: list, items: list[Pending], outcomes: Mapping[str, Outcome]) -> None:
        row = self._row(items, outcomes)
        self.strategy.tell(vectors, [outcomes[i.candidate_id].fitness for i in items])
        self.progress.rows.append(row)
        self.progress.generation += 1

    def _row(self, items: list[Pending], outcomes: Mapping[str, Outcome]) -> dict[str, Any]:
        """The generation's row over its outcomes and the survivors it was walked against."""
        batch = [outcomes[i.candidate_id] for i in items]
        return oc.generation_row(self.progress.generation, self._survivors() + batch, len(items))

    def _params_key(self, params: Mapping[str, float]) -> tuple[float | None, ...]:
        """A record's parameters in space order, the key a member's vector.tolist() finds it by."""
        return tuple(params.get(name) for name in self.space.names)

    def _survivors(self) -> list[Outcome]:
        """First records of the members already evaluated (the GA's survivors), for the generation's row."""
        keys = [tuple(vector.tolist()) for vector, _ in self.strategy.survivors()]
        return [self._by_params[k] for k in keys if k in self._by_params]

    # ----- what is written

    def _stats(self) -> Stats:
        """The evaluator's counts of this session (zeros before it runs)."""
        return self._evaluator.stats() if self._evaluator else Stats(0, 0, 0, 0, 0, 0, 0)

    def _agent_core_s(self) -> float:
        """Core-seconds the evaluator's agents have had to walk on this session: its cores() integrated
        over time (sampled at every wait tick, so within TICK_S of when agents come and go)."""
        now = time.monotonic()
        self._core_s += (now - self._cores_since) * self._cores
        self._cores_since = now
        if self._evaluator is not None:
            self._cores = self._evaluator.cores()
        return self._core_s

    def _counters(self) -> dict[str, float]:
        base, stats = self.progress.counters, self._stats()
        return {
            "redispatched": int(base["redispatched"]) + stats.redispatched,
            "rejected_messages": int(base["rejected_messages"]) + stats.rejected,
            "wall_time_s": float(base["wall_time_s"]) + time.monotonic() - self._session_start,
            "agent_core_s": float(base.get("agent_core_s", 0.0)) + self._agent_core_s(),  # older runs lack it
        }

    def _checkpoint(self, items: list[Pending]) -> None:
        """Save the generation's checkpoint, with the previous generation's as ``previous``."""
        saved = self._saved
        if saved is not None and saved["generation"] < self.progress.generation:
            self._previous = saved
        checkpoint = {
            "generation": self.progress.generation,
            "strategy": self.strategy.state(),
            "candidates": [
                {"candidate_id": i.candidate_id, "params": i.params, "seed": i.trial.seed} for i in items
            ],
            "rows": list(self.progress.rows),
            "counters": self._counters(),
        }
        self.run_dir.save_checkpoint({**checkpoint, "previous": self._previous})
        self._saved = checkpoint

    def summary(self) -> dict[str, Any]:
        counters = self._counters()
        best = self._best
        accepted = self._stats().accepted
        return {
            "run_id": self.config["run_id"],
            "strategy": self.config["strategy"],
            "strategy_options": self.config["strategy_options"],
            "reevaluate": self.config.get("reevaluate", 0),
            "seed": self.config["seed"],
            "gait_kind": self.space.kind,
            "fitness": self.config["trial"]["fitness"],
            "hopeless_cut": hopeless_cut(self.config),
            "generations": self.progress.generation,
            "generations_planned": self.generations,
            "evaluations_planned": self.budget,
            "finished": self.complete,
            "evaluations": len(self.records),
            "replay": self._replay_summary(),
            "cut_reasons": oc.cut_reasons(self.records),
            "walking_time_s": round(oc.walking_time_s(self.records), 3),
            "initial_speed_m_s": oc.initial_speed(self.records),
            "best_speed_m_s": None if best is None else best.speed_m_s,
            "best_true_speed_m_s": None if best is None else best.true_speed_m_s,
            "best_candidate_id": None if best is None else best.candidate_id,
            "wall_time_s": round(counters["wall_time_s"], 3),
            **oc.trial_share(
                self.records + self.replay_records, counters["agent_core_s"], counters["wall_time_s"]
            ),
            "evaluations_per_s": round(oc.rate(accepted, time.monotonic() - self._session_start), 3),
            "redispatched": counters["redispatched"],
            "rejected_messages": counters["rejected_messages"],
        }

    def _replay_summary(self) -> dict[str, Any]:
        gaits = rp.chosen_gaits(self.records, self.space, self.replay_plan.best) if self.finished else []
        return rp.summarise(gaits, self.replay_records, self.replay_plan)

    def _write_outputs(self, final: bool = True) -> dict[str, Any]:
        """Write summary.json, best_gait.json, generations.csv and (at the end, or every PLOT_EVERY_S)
        fitness.png as they stand; the summary."""
        now = self._outputs_at = time.monotonic()
        summary = self.summary()
        self.run_dir.write_summary(summary)
        best, replayed = self._best, summary["replay"]
        if replayed["best_rank"] is not None:  # the best by the replay's mean, on its first trial
            gait = replayed["gaits"][replayed["best_rank"]]
            trial = trial_settings(self.config, rp.replay_seed(int(self.config["seed"]), 0), None)
            self.run_dir.write_best_gait(self.space, gait["params"], gait["speed_mean_m_s"], trial)
        elif best is not None:
            trial = trial_settings(self.config, best.seed, None)  # the very trial it was measured on
            self.run_dir.write_best_gait(self.space, best.params, best.speed_m_s, trial)
        if self.progress.rows:
            self.run_dir.write_generations_csv(self.progress.rows)
            if final or now - self._plotted_at >= PLOT_EVERY_S:
                self._plotted_at = now
                self.run_dir.plot_fitness(self.progress.rows)
        return summary

    def status(self, generation: int, done: int, size: int, unrecorded: int = 0) -> Status:
        """The display's view: generation being evaluated, outcomes done of size, unrecorded of them new."""
        best = self._best
        rows, stats = self.progress.rows, self._stats()
        counters = self._counters()
        return Status(
            generation=generation,
            generations=self.generations,
            budget=self.budget,
            done=done,
            size=size,
            best_speed_m_s=None if best is None else best.speed_m_s,
            mean_speed_m_s=rows[-1]["mean_speed_m_s"] if rows else None,
            agents_alive=stats.agents_alive,
            evaluations=len(self.records) + unrecorded,
            evaluations_per_s=oc.rate(stats.accepted, time.monotonic() - self._session_start),
            redispatched=int(counters["redispatched"]),
            rejected=int(counters["rejected_messages"]),
        )


def resume_point(
    checkpoint: dict[str, Any] | None, records: Sequence[Outcome]
) -> tuple[dict[str, Any] | None, str | None]:
    """The checkpoint to resume from, cross-checked with the records, and what was done if it is the
    previous one (a record of the generation before was lost: it is walked again). ValueError for a
    checkpoint and records that disagree otherwise."""
    if checkpoint is None:
        if records:
            raise ValueError(f"results.jsonl has {len(records)} records but the run has no checkpoint.json")
        return None, None
    generation, rows = checkpoint["generation"], checkpoint["rows"]
    if not generation <= len(rows) <= generation + 1:
        raise ValueError(
            f"checkpoint.json is at generation {generation} but has {len(rows)} generation rows; "
            f"it must have {generation} (or {generation + 1} with a truncated last generation)"
        )
    counts: dict[int, int] = {}
    for record in records:
        counts[record.generation] = counts.get(record.generation, 0) + 1
    beyond = sorted(g for g in counts if g > generation)
    if beyond:
        raise ValueError(
            f"results.jsonl has records of generation {beyond[0]}, beyond checkpoint.json's {generation}"
        )
    for row in rows:
        g, expected = row["generation"], row["evaluations"]
        got = counts.get(g, 0)
        if got == expected:
            continue
        previous = checkpoint.get("previous")
        if got < expected and g == generation - 1 and previous is not None and previous["generation"] == g:
            return previous, (
                f"results.jsonl has {got} of the {expected} records of generation {g} that checkpoint.json "
                f"counts (a damaged last line was cut): resuming from generation {g} to walk the "
                f"{expected - got} missing again"
            )
        if got < expected and g == generation:  # a truncated last generation: walked again, row redone
            return {**checkpoint, "rows": rows[:-1]}, None
        raise ValueError(
            f"checkpoint.json counts {expected} records of generation {g} but results.jsonl has {got}; "
            "the checkpoint and the records disagree"
        )
    return checkpoint, None


def check_checkpoint(checkpoint: Any, where: str = "checkpoint.json", nested: bool = False) -> None:
    """ValueError naming where, the field and the problem unless checkpoint has the fields the evolution
    reads, of the right types (the strategy state is checked by the strategy)."""

    def need(ok: bool, field: str, what: str, value: object) -> None:
        if not ok:
            raise ValueError(f"{where} {field} must be {what}, got {str(value)[:80]!r}")

    def integer(value: object, low: int = 0) -> bool:
        return isinstance(value, int) and not isinstance(value, bool) and value >= low

    def number(value: object) -> bool:
        return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)

    for name in ("generation", "strategy", "candidates", "rows", "counters"):
        need(name in checkpoint, repr(name), "present", "nothing")
    need(integer(checkpoint["generation"]), "'generation'", "an integer >= 0", checkpoint["generation"])
    need(isinstance(checkpoint["strategy"], dict), "'strategy'", "an object", checkpoint["strategy"])
    candidates = checkpoint["candidates"]
    need(isinstance(candidates, list), "'candidates'", "a list", candidates)
    for k, c in enumerate(candidates):
        ok = (
            isinstance(c, dict)
            and isinstance(c.get("candidate_id"), str)
            and isinstance(c.get("params"), dict)
            and all(number(v) for v in c["params"].values())
            and integer(c.get("seed"))
        )
        need(ok, f"candidates[{k}]", "{candidate_id, params of finite numbers, seed}", c)
    rows = checkpoint["rows"]
    need(isinstance(rows, list), "'rows'", "a list", rows)
    speeds = [c for c in GENERATION_COLUMNS if c.endswith("_speed_m_s")]  # null: a generation without one
    for k, row in enumerate(rows):
        ok = isinstance(row, dict) and all(
            number(row.get(c)) or (c in speeds and c in row and row[c] is None) for c in GENERATION_COLUMNS
        )
        need(
            ok and integer(row["generation"]) and integer(row["evaluations"]),
            f"rows[{k}]",
            f"an object of numbers {', '.join(GENERATION_COLUMNS)} (speeds null where no trial walked)",
            row,
        )
        need(row["generation"] == k, f"rows[{k}].generation", f"{k}", row["generation"])
    counters = checkpoint["counters"]
    ok = isinstance(counters, dict) and all(number(counters.get(c)) for c in COUNTERS)
    need(ok, "'counters'", f"an object of numbers {', '.join(COUNTERS)}", counters)
    previous = checkpoint.get("previous")
    if previous is not None and not nested:
        need(isinstance(previous, dict), "'previous'", "null or a checkpoint", previous)
        check_checkpoint(previous, f"{where} previous", nested=True)
