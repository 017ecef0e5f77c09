"""PROTOCOL.md's generated parts, made from the protocol package itself so that they cannot go stale: the
worked examples (bytes from the real encoder) and the gait spaces (protocol/gait_space.py). Each part sits
between ``<!-- generated: NAME ... -->`` and ``<!-- end generated -->``; everything else is written by hand.

Usage: python docs/protocol_sections.py [--check]
    rewrites PROTOCOL.md's generated parts; with --check only says which are stale and exits 1 if any is
    (tests/test_protocol_doc.py fails the same way).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import msgpack

from basestation.outcomes import trial_seed
from protocol import GAIT_SPACES, LOCUS, PROTOCOL_VERSION, Candidate, Idle, TrialSettings, encode

DOCUMENT = Path(__file__).resolve().parent.parent / "PROTOCOL.md"
COMMAND = "python docs/protocol_sections.py"
PART = re.compile(r"(<!-- generated: (?P<name>[\w-]+) .*?-->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)

EXAMPLE_IDLE = Idle(retry_after_s=2.0, done=False)
EXAMPLE_CANDIDATE = Candidate(
    run_id="20261221-101500-seed0",
    generation=0,
    candidate_id="g000-c00",
    gait_kind=LOCUS.kind,
    params=LOCUS.defaults,
    trial=TrialSettings(robot="ers7", course_m=2.0, seed=trial_seed(0, 0, 0)),
    attempt=1,
    lease_s=30.0,
)
SPACE_NOTES = {
    "locus": "seed 000's foot locus, the ERS-7's (robot `ers7`; another quadruped profile scales it)",
    "cpg": "seed 001's coordinated CPG trot, the ERS-7's (robot `ers7`; another profile scales it)",
    "biped": "seed 001's biped feedback gains (robot `biped`)",
}


def _hex(data: bytes) -> str:
    return " ".join(f"{b:02x}" for b in data)


def _json(message) -> str:
    """The map a message encodes to, as JSON in its encoded key order."""
    return json.dumps(msgpack.unpackb(encode(message)), indent=2)


def example() -> str:
    idle = encode(EXAMPLE_IDLE)
    candidate = encode(EXAMPLE_CANDIDATE)
    return (
        f"For example, `Idle(retry_after_s=2.0, done=false)` encodes to these {len(idle)} bytes:\n\n"
        f"```\n{_hex(idle)}\n```\n\n"
        f"that is `{json.dumps(msgpack.unpackb(idle))}`.\n\n"
        f"The first candidate of a run on the ERS-7 (its default locus gait, fitness by vision over 2 m), "
        f"{len(candidate)} bytes encoded, is this map:\n\n"
        f"```json\n{_json(EXAMPLE_CANDIDATE)}\n```\n"
    )


def _number(x: float) -> str:
    return f"{x:.15g}"  # every digit a float has, without trailing zeros


def gait_spaces() -> str:
    parts = []
    for kind, space in GAIT_SPACES.items():
        rows = "\n".join(
            f"| `{p.name}` | {p.unit} | "
            + " | ".join(_number(x) for x in (p.low, p.high, p.default))
            + f" | {p.doc} |"
            for p in space.parameters
        )
        parts.append(
            f"#### `{kind}`: {SPACE_NOTES[kind]}, {len(space)} parameters\n\n"
            "| Parameter | Unit | Low | High | Default | Meaning |\n|---|---|---|---|---|---|\n"
            f"{rows}\n"
        )
    return "\n".join(parts)


PARTS = {"example": example, "gait-spaces": gait_spaces}


def generated(text: str) -> str:
    """The document with every generated part made anew (KeyError for an unknown part's name)."""
    return PART.sub(lambda m: f"{m.group(1)}{PARTS[m.group('name')]()}{m.group(4)}", text)


def stale(text: str) -> list[str]:
    """Names of the generated parts that differ from what the protocol package makes now."""
    return [m.group("name") for m in PART.finditer(text) if m.group("body") != PARTS[m.group("name")]()]


def main() -> int:
    text = DOCUMENT.read_text()
    found = {m.group("name") for m in PART.finditer(text)}
    if found != set(PARTS):
        print(f"{DOCUMENT.name} has generated parts {sorted(found)}, expected {sorted(PARTS)}")
        return 1
    if "--check" in sys.argv[1:]:
        names = stale(text)
        print(f"stale in {DOCUMENT.name}: {', '.join(names)}; run {COMMAND}" if names else "up to date")
        return 1 if names else 0
    DOCUMENT.write_text(generated(text))
    print(f"wrote {DOCUMENT} (protocol version {PROTOCOL_VERSION})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
