"""Every file a run directory reads, fuzzed: random bytes, random JSON, and valid files with one field
replaced by anything. Each reader either accepts the file or raises ValueError naming the file; nothing
else escapes (no TypeError, KeyError, AttributeError, RecursionError)."""

from __future__ import annotations

import json
import math
import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_evaluators import analytic_walk, new_run

from basestation.evaluators import PoolEvaluator
from basestation.evolution import Evolution, check_checkpoint, resume_point
from basestation.run_config import check_config
from basestation.run_dir import RunDir

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=10), inner, max_size=4),
    max_leaves=12,
)
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished run's directory, to copy and damage."""
    run = new_run(tmp_path_factory.mktemp("fuzz") / "run", evaluations=12)
    Evolution(run).run(PoolEvaluator(analytic_walk))
    run.unlock()
    return run.path


def read_all(path) -> None:
    """What resume and report read, in their order."""
    run = RunDir.open(path)
    check_config(run.config)
    checkpoint = run.load_checkpoint()
    if checkpoint is not None:
        check_checkpoint(checkpoint)
    resume_point(checkpoint, run.results().records)
    run.load_summary()
    Evolution(run)


def damaged(finished, tmp_path, name: str, data: bytes):
    target = tmp_path / "copy"
    shutil.rmtree(target, ignore_errors=True)
    shutil.copytree(finished, target)
    (target / name).write_bytes(data)
    return target


def only_value_error_naming(name: str, path) -> None:
    try:
        read_all(path)
    except ValueError as exc:
        assert name in str(exc) or "checkpoint" in str(exc) or "results" in str(exc), str(exc)


FILES = ("config.json", "checkpoint.json", "results.jsonl", "summary.json")


@FUZZ
@given(name=st.sampled_from(FILES), data=st.binary(max_size=200))
def test_random_bytes(finished, tmp_path, name, data):
    only_value_error_naming(name, damaged(finished, tmp_path, name, data))


@FUZZ
@given(name=st.sampled_from(FILES), value=json_values)
def test_random_json(finished, tmp_path, name, value):
    text = json.dumps(value) + ("\n" if name == "results.jsonl" else "")
    only_value_error_naming(name, damaged(finished, tmp_path, name, text.encode()))


def replace_somewhere(value, path: list, new):
    """value with the item at path (keys or indexes into nested dicts and lists) replaced by new."""
    if not path:
        return new
    head, *rest = path
    if isinstance(value, dict):
        return {**value, head: replace_somewhere(value[head], rest, new)}
    copy = list(value)
    copy[head] = replace_somewhere(copy[head], rest, new)
    return copy


def paths(value, prefix=()):
    """Every path into a nested JSON value."""
    yield list(prefix)
    if isinstance(value, dict):
        for key, item in value.items():
            yield from paths(item, (*prefix, key))
    elif isinstance(value, list):
        for k, item in enumerate(value[:3]):
            yield from paths(item, (*prefix, k))


@FUZZ
@given(
    name=st.sampled_from(("config.json", "checkpoint.json", "summary.json", "results.jsonl")), data=st.data()
)
def test_one_field_replaced_by_anything(finished, tmp_path, name, data):
    raw = (finished / name).read_text()
    if name == "results.jsonl":
        lines = raw.splitlines()
        k = data.draw(st.integers(0, len(lines) - 1))
        line = json.loads(lines[k])
        where = data.draw(st.sampled_from(list(paths(line))[1:]))
        lines[k] = json.dumps(replace_somewhere(line, where, data.draw(json_values)))
        text = "\n".join(lines) + "\n"
    else:
        value = json.loads(raw)
        where = data.draw(st.sampled_from(list(paths(value))[1:]))
        text = json.dumps(replace_somewhere(value, where, data.draw(json_values)))
    only_value_error_naming(name, damaged(finished, tmp_path, name, text.encode()))


def test_a_nan_speed_is_refused_and_a_deep_nest_is_a_clear_error(finished, tmp_path):
    lines = (finished / "results.jsonl").read_text().splitlines()
    first = json.loads(lines[0])
    first["speed_m_s"] = math.nan
    path = damaged(
        finished, tmp_path, "results.jsonl", ("\n".join([json.dumps(first), *lines[1:]]) + "\n").encode()
    )
    with pytest.raises(ValueError, match="line 1 is not a valid outcome: speed_m_s must be finite"):
        read_all(path)
    path = damaged(finished, tmp_path, "checkpoint.json", b"[" * 100_000 + b"]" * 100_000)
    with pytest.raises(ValueError, match=r"checkpoint\.json is not valid JSON"):
        read_all(path)
