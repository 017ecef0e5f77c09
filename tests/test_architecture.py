"""The house plan's import rules (ARCHITECTURE.md, "Which room may use which"), read from the source itself.

Every import in every module counts, at any depth (a function-local import too), so a rule cannot be
broken quietly by importing late.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ROOMS = ("protocol", "sim_field", "robot_agent", "basestation")
MAY_USE = {
    "protocol": set(),
    "sim_field": set(),
    "robot_agent": {"protocol", "sim_field"},
    "basestation": {"protocol"},
}
ZENOH_ONLY_IN = {"robot_agent/agent.py", "basestation/link.py"}


def imported_modules(path: Path) -> set[str]:
    """The dotted name of every module the file imports (a relative import is put under its own room)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            names.add(f"{path.relative_to(ROOT).parts[0]}.{module}" if node.level else module)
    return names


def imported_tops(path: Path) -> set[str]:
    return {name.split(".")[0] for name in imported_modules(path)}


def modules(room: str) -> list[Path]:
    return sorted((ROOT / room).rglob("*.py"))


@pytest.mark.parametrize("room", ROOMS)
def test_a_room_imports_only_the_rooms_it_may_use(room):
    assert modules(room), f"no modules found in {room}"
    for path in modules(room):
        others = imported_tops(path) & (set(ROOMS) - {room})
        assert others <= MAY_USE[room], f"{path.relative_to(ROOT)} imports {sorted(others - MAY_USE[room])}"


def test_only_the_agent_and_the_link_import_zenoh():
    users = {str(p.relative_to(ROOT)) for room in ROOMS for p in modules(room) if "zenoh" in imported_tops(p)}
    assert users == ZENOH_ONLY_IN


def test_strategies_import_neither_zenoh_nor_the_dispatcher():
    for path in sorted((ROOT / "basestation" / "strategies").rglob("*.py")):
        names = imported_modules(path)
        assert "zenoh" not in imported_tops(path), path
        assert not any(n.startswith(("basestation.flow_control", "basestation.link")) for n in names), path


def test_the_agent_and_evaluation_need_no_simulator():
    """A real robot's agent (robot_agent.agent with a user's evaluator) runs without MuJoCo: the network
    loop and the evaluation seam import nothing of sim_field or mujoco, nor anything that does."""
    for name in ("agent.py", "evaluation.py"):
        tops = imported_tops(ROOT / "robot_agent" / name)
        assert not tops & {"sim_field", "mujoco"}, name
        inside = {n for n in imported_modules(ROOT / "robot_agent" / name) if n.startswith("robot_agent.")}
        assert inside <= {"robot_agent.evaluation"}, f"{name} imports {sorted(inside)}"


def test_no_robot_is_named_outside_its_own_modules():
    """No branch on a built-in robot's name: 'biped' appears in robot_agent only in the biped's modules and
    the registry that lists it (robots/biped.py is the biped's own)."""
    allowed = {"robot_agent/robots/__init__.py", "robot_agent/robots/biped.py"}
    for path in modules("robot_agent"):
        relative = str(path.relative_to(ROOT))
        if relative.startswith("robot_agent/biped/") or relative in allowed:
            continue
        code = [
            node.value for node in ast.walk(ast.parse(path.read_text())) if isinstance(node, ast.Constant)
        ]
        assert "biped" not in code, f"{relative} names the biped"
