"""PROTOCOL.md cannot go stale: its worked examples and gait spaces are generated from the protocol package
(docs/protocol_sections.py; a test fails until `python docs/protocol_sections.py` is run again after a
change), its example bytes decode to the message it names, and it states the version, every message's
fields in order, every cut reason, error code and event key the code has."""

from __future__ import annotations

import dataclasses
import importlib.util
import re
from pathlib import Path

import pytest

from protocol import (
    ACK_STATUSES,
    CUT_REASONS,
    EVENT_KINDS,
    GAIT_SPACES,
    MESSAGE_TYPES,
    PROTOCOL_VERSION,
    TrialSettings,
    decode,
    event_key,
)

ROOT = Path(__file__).resolve().parent.parent
SPEC = importlib.util.spec_from_file_location("protocol_sections", ROOT / "docs" / "protocol_sections.py")
sections = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(sections)
TEXT = (ROOT / "PROTOCOL.md").read_text()


def test_the_generated_parts_are_what_the_protocol_package_makes_now():
    assert {m.group("name") for m in sections.PART.finditer(TEXT)} == set(sections.PARTS)
    assert sections.stale(TEXT) == [], f"PROTOCOL.md is stale: run {sections.COMMAND}"


def test_a_changed_encoding_makes_the_document_stale():
    """What the check compares: a document whose example bytes differ from the encoder's is stale."""
    changed = TEXT.replace(" a1 76 ", " a1 76 ff ", 1)
    assert changed != TEXT and sections.stale(changed) == ["example"]
    assert sections.stale(sections.generated(changed)) == []


def test_the_example_bytes_decode_to_the_message_the_document_names():
    block = re.search(r"encodes to these (\d+) bytes:\n\n```\n([0-9a-f ]+)\n```", TEXT)
    assert block is not None
    data = bytes.fromhex(block.group(2))
    assert len(data) == int(block.group(1))
    assert decode(data) == sections.EXAMPLE_IDLE
    shown = re.search(r"is this map:\n\n```json\n(.*?)\n```", TEXT, re.S).group(1)
    assert f'"v": {PROTOCOL_VERSION}' in shown
    assert f'"candidate_id": "{sections.EXAMPLE_CANDIDATE.candidate_id}"' in shown


def test_the_version_is_stated_as_the_code_has_it():
    assert TEXT.startswith(f"# The gaitevo protocol, version {PROTOCOL_VERSION}\n")
    assert f"the protocol version, the integer `{PROTOCOL_VERSION}`" in TEXT


def field_table(heading: str) -> list[str]:
    """The first column of the table under a heading (its field names, backticks removed)."""
    section = TEXT[TEXT.index(heading) :]
    table = section.split("\n\n|", 1)[1].split("\n\n", 1)[0]
    return re.findall(r"^\| `([^`]+)` \|", table, re.M)


@pytest.mark.parametrize("tag", list(MESSAGE_TYPES))
def test_every_message_has_its_fields_documented_in_order(tag):
    cls = MESSAGE_TYPES[tag]
    heading = re.search(rf"^### {cls.__name__} \(`\"{tag}\"`\)", TEXT, re.M)
    assert heading is not None, f"no section for {cls.__name__}"
    assert field_table(heading.group(0)) == [f.name for f in dataclasses.fields(cls)]


def test_trial_settings_cut_reasons_statuses_and_event_keys_are_documented():
    assert field_table("### TrialSettings") == [f.name for f in dataclasses.fields(TrialSettings)]
    for reason in CUT_REASONS:
        assert f'`"{reason}"`' in TEXT
    for status in ACK_STATUSES:
        assert f"- `{status}`:" in TEXT
    for kind in EVENT_KINDS:
        documented = event_key("RUN", kind).replace("RUN", "{run_id}")
        assert f"| `{documented}` | base station | `put` |" in TEXT
    for kind in GAIT_SPACES:
        assert f"#### `{kind}`:" in TEXT
