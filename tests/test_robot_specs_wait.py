"""How the base station picks a robot's spec among the agents' answers, and reads --robot (no network: the
answers come from a plain function, as StationSession.robot_answers gives them)."""

import time

import pytest

from basestation.robots import ANSWER_S, NoRobotSpec, robot_name, wait_for_spec
from protocol import CPG, LOCUS, RobotSpec

ERS7 = RobotSpec("ers7", (LOCUS, CPG), ("vision", "true"), "distance", 1.0, 2.0, 12.0, 1.0, "the ERS-7")


def test_the_first_valid_spec_of_that_name_wins_and_the_rest_is_logged():
    other = RobotSpec("biped", (LOCUS,), ("true",), "fixed_time", 10.0, 10.0, 31.0, 1.0, "")
    answers = [
        ("agent w", "Result.speed_m_s must be finite"),
        ("agent x", other),
        ("agent a", ERS7),
        ("agent b", ERS7.replace(course_m=1.5)),
        ("agent c", ERS7),
    ]
    lines = []
    assert wait_for_spec(lambda timeout_s: answers, "ers7", 5.0, lines.append) is ERS7
    assert lines == [
        "agent w sent a bad description of robot 'ers7' (ignored): Result.speed_m_s must be finite",
        "agent x described robot 'biped' when asked for 'ers7' (ignored)",
        "agent b describes robot 'ers7' differently from agent a; using agent a's",
    ]


def test_it_asks_again_until_an_agent_answers_then_gives_up_or_stops_when_told():
    rounds = []

    def later(timeout_s):
        rounds.append(timeout_s)
        return [("agent a", ERS7)] if len(rounds) == 3 else []

    assert wait_for_spec(later, "ers7", 10.0, print) is ERS7 and len(rounds) == 3
    assert rounds == [ANSWER_S] * 3  # each round waits that long for slow answers
    started = time.monotonic()
    with pytest.raises(NoRobotSpec, match=r"no agent that walks robot 'nope' answered within 1.5 s"):
        wait_for_spec(lambda timeout_s: [], "nope", 1.5, print)
    assert 1.5 <= time.monotonic() - started < 3.0
    with pytest.raises(NoRobotSpec, match="no agent described robot 'nope': every local agent exited"):
        wait_for_spec(lambda timeout_s: [], "nope", 60.0, print, gone=lambda: "every local agent exited")


def test_robot_names_and_profile_paths(tmp_path):
    assert robot_name("ers7").name == "ers7" and robot_name("ers7").profile_dir is None
    (tmp_path / "dog.toml").write_text("")
    dog = robot_name(str(tmp_path / "dog.toml"))
    assert (dog.name, dog.profile_dir) == ("dog", str(tmp_path.resolve()))
    with pytest.raises(ValueError, match=r"robot profile 'missing/robot\.toml' does not exist"):
        robot_name("missing/robot.toml")
    with pytest.raises(ValueError, match="--robot must be"):
        robot_name("two words")


def test_every_agents_description_arrives_over_zenoh_so_disagreements_are_seen(port):
    """Two agents' queryables answer one get() on the robot key: the base station sees both replies (Zenoh
    consolidates replies of one key to one unless told not to), and the second's difference is logged."""
    import zenoh

    from basestation.link import StationSession, zenoh_config
    from protocol import encode, robot_key
    from protocol.transport import agent_settings, basestation_settings

    endpoint = f"tcp/127.0.0.1:{port}"
    station = StationSession(basestation_settings([endpoint]))
    try:
        agents = [zenoh.open(zenoh_config(agent_settings([endpoint]))) for _ in range(2)]
        queryables = []
        for session, spec in zip(agents, (ERS7, ERS7.replace(course_m=1.5)), strict=True):

            def answer(query, spec=spec):
                with query:
                    query.reply(robot_key("ers7"), encode(spec))

            queryables.append(session.declare_queryable(robot_key("ers7"), answer))
        time.sleep(0.5)  # the agents' queryables reach the station's routing
        answers = station.robot_answers("ers7", 2.0)
        assert sorted(spec.course_m for _, spec in answers) == [1.0, 1.5]
        lines = []
        wait_for_spec(lambda timeout_s: answers, "ers7", 5.0, lines.append)
        assert len(lines) == 1 and "describes robot 'ers7' differently" in lines[0]
        for queryable in queryables:
            queryable.undeclare()
        for session in agents:
            session.close()
    finally:
        station.close()


def test_an_agent_too_slow_for_one_round_is_no_bad_description_and_answers_the_next(port):
    """Zenoh ends a get() whose queryable has not answered in time with a "Timeout" error reply: that is an
    agent still building its robot, not a bad description, so nothing is logged and the next round has it."""
    import zenoh

    from basestation.link import StationSession, zenoh_config
    from protocol import encode, robot_key
    from protocol.transport import agent_settings, basestation_settings

    endpoint = f"tcp/127.0.0.1:{port}"
    station = StationSession(basestation_settings([endpoint]))
    agent = zenoh.open(zenoh_config(agent_settings([endpoint])))
    asked = []

    def answer(query):
        with query:
            asked.append(time.monotonic())
            if len(asked) == 1:
                time.sleep(0.8)  # the first description takes longer than the round waits
            query.reply(robot_key("ers7"), encode(ERS7))

    queryable = agent.declare_queryable(robot_key("ers7"), answer)
    try:
        time.sleep(0.5)  # the agent's queryable reaches the station's routing
        assert station.robot_answers("ers7", 0.3) == []
        lines = []
        ask = lambda timeout_s: station.robot_answers("ers7", timeout_s)  # noqa: E731
        assert wait_for_spec(ask, "ers7", 5.0, lines.append) == ERS7
        assert lines == [] and len(asked) >= 2
    finally:
        queryable.undeclare()
        agent.close()
        station.close()
