"""Right of way from the net and the signals: per crossing, per step, in the game, the envelope and
the fault judge. Expected values come from the net files themselves, SUMO's collision output and hand
arithmetic, not from the code under test."""

import csv
import gzip
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
import pytest

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo import nets
from chicken_traffic.sumo.conflicts import build_conflict_map
from chicken_traffic.sumo.envelope import keep_clear
from chicken_traffic.sumo.metrics import taking_right_of_way
from chicken_traffic.sumo.runner import MOVING_SPEED_MPS, Run, simulate
from chicken_traffic.sumo.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def entry_states(net: Path) -> dict[str, list[tuple[str, int, str]]]:
    """crossing -> (traffic light, link index, state) of the net file's walking-area -> crossing connections."""
    root = ET.parse(net).getroot()
    crossings = {e.get("id") for e in root.iter("edge") if e.get("function") == "crossing"}
    areas = {e.get("id") for e in root.iter("edge") if e.get("function") == "walkingarea"}
    found: dict[str, list] = {c: [] for c in crossings}
    for c in root.iter("connection"):
        if c.get("from") in areas and c.get("to") in crossings:
            found[c.get("to")].append((c.get("tl", ""), int(c.get("linkIndex", "-1")), c.get("state")))
    return found


@pytest.fixture(scope="module")
def city_conflicts():
    return build_conflict_map(nets.build_net("city"))


def test_each_crossing_s_priority_is_read_from_its_entry_links(city_conflicts):
    net = nets.build_net("city")
    links = entry_states(net)
    static = [c for c, found in links.items() if found and not found[0][0]]
    signalled = {c: found[0][1] for c, found in links.items() if found and found[0][0] == "3"}
    assert len(static) == 7 and all(found[0][2] == "m" for c, found in links.items() if c in static)
    assert len(signalled) == 4 and city_conflicts.signals() == ("3",)
    crossings = sorted(links)
    length = max(signalled.values()) + 1
    all_red = city_conflicts.vehicle_priority(crossings, {"3": "r" * length})
    assert all_red.all()  # priority junctions' "m" and red walk signals: the vehicles'
    one_green = "".join("G" if i == signalled[":3_c0"] else "r" for i in range(length))
    priority = dict(zip(crossings, city_conflicts.vehicle_priority(crossings, {"3": one_green}).tolist()))
    assert priority[":3_c0"] is False and all(priority[c] for c in crossings if c != ":3_c0")
    lower_green = "".join("g" if i == signalled[":3_c1"] else "y" for i in range(length))
    assert dict(zip(crossings, city_conflicts.vehicle_priority(crossings, {"3": lower_green}).tolist()))[":3_c1"] is False


def test_a_zebra_gives_pedestrians_the_right_of_way():
    conflicts = build_conflict_map(nets.build_net("crosswalk"))
    assert [state for _, _, state in conflicts.entries[":C_c0"]] == ["M"]
    assert not conflicts.vehicle_priority([":C_c0"], {}).any()


def pairs_at(crossing: str, **columns) -> dict[str, np.ndarray]:
    count = len(next(iter(columns.values())))
    return {"vehicle": np.array(["v"] * count, dtype=object), "crossing": np.array([crossing] * count, dtype=object),
            **{name: np.asarray(values) for name, values in columns.items()}}


PEOPLE = dict(  # standing at the kerb; running 2.5 m/s at 1.2 m (0.48 s away) and at 1.3 m (0.52 s); walking 1.3 m/s at 0.1 m; on it
    person_speed=[0.0, 2.5, 2.5, 1.3, 1.3], person_to_kerb=[0.0, 1.2, 1.3, 0.1, -1.0],
    person_on_crossing=[False, False, False, False, True], person_across=[-1.3, -1.9, -2.0, -1.4, 0.5],
    reach_low=[-1.0] * 5, vehicle_speed=[10.0] * 5)


def test_who_yields_at_a_crossing_where_vehicles_have_the_right_of_way():
    run = Run(load_scenario(SCENARIOS / "grid.toml"), "chicken", "chicken", Path("unused"), progress=False)
    pairs = pairs_at(":A1_c0", **PEOPLE)
    run._right_of_way(None, pairs)  # the grid has no signals: SUMO is not asked
    assert pairs["vehicle_priority"].tolist() == [True] * 5
    # intent: 1.2 m <= 0.5 s * 2.5 m/s = 1.25 m steps on; 1.3 m does not; a walk (1.3 m/s) is below 2 m/s: a walker stops at the kerb
    assert pairs["pedestrian_yields"].tolist() == [True, False, True, True, False]
    for changes in ({"right_of_way": {**run.scenario["right_of_way"], "mode": "ignore"}}, {"safety": "none"}):
        plain = Run(run.scenario.with_overrides(**changes), "chicken", "chicken", Path("unused"), progress=False)
        pairs = pairs_at(":A1_c0", **PEOPLE)
        plain._right_of_way(None, pairs)
        assert not pairs["vehicle_priority"].any() and not pairs["pedestrian_yields"].any()


def test_within_reach_counts_keeps_a_person_the_body_can_reach_in_the_way():
    grid = load_scenario(SCENARIOS / "grid.toml")
    scenario = grid.with_overrides(right_of_way={**grid["right_of_way"], "within_reach": "counts"})
    run = Run(scenario, "chicken", "chicken", Path("unused"), progress=False)
    pairs = pairs_at(":A1_c0", **{**PEOPLE, "reach_low": [-1.35, -1.0, -2.5, -1.0, -1.0]})
    run._right_of_way(None, pairs)  # across -1.3 >= reach -1.35: in reach; -2.0 >= -2.5: in reach
    assert pairs["pedestrian_yields"].tolist() == [False, False, False, True, False]


@pytest.mark.parametrize("key, value, words", [("mode", "always", "one of net, ignore"), ("intent_speed_mps", -1, "[0, 100]"),
                                               ("within_reach", "maybe", "one of yields, counts")])
def test_bad_right_of_way_settings_are_refused(tmp_path, key, value, words):
    path = tmp_path / "bad.toml"
    shown = f'"{value}"' if isinstance(value, str) else value
    path.write_text(f'net = "crosswalk"\n[vehicles]\nroutes = [["a", "b"]]\n[pedestrians]\nroutes = [["c", "d"]]\n'
                    f"[right_of_way]\n{key} = {shown}\n")
    with pytest.raises(ChickenInputError, match=rf"right_of_way\.{key}.*{words.replace('[', '.').replace(']', '.')}"):
        load_scenario(path)


@pytest.fixture(scope="module")
def city_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("city")
    summary = simulate(load_scenario(SCENARIOS / "city.toml"), "chicken", "chicken", out, progress=False)
    return out, summary


def rows(path: Path) -> list[dict[str, str]]:
    with (gzip.open(path, "rt") if path.suffix == ".gz" else path.open()) as handle:
        return list(csv.DictReader(handle))


def test_games_at_vehicle_priority_crossings_carry_the_taking_cost(city_run):
    out, _ = city_run
    links = entry_states(nets.build_net("city"))
    decisions = rows(out / "decisions.csv")
    static = {c: found[0][2] for c, found in links.items() if found and not found[0][0]}
    seen = set()
    for row in decisions:
        crossing, priority = row["crossing_id"], int(row["vehicle_priority"])
        if crossing in static:
            assert priority == (static[crossing] == "m")
        seen.add(priority)
        assert float(row["pedestrian_u_crash"]) == pytest.approx(3.0 + 10.0 * priority)  # 3 s, plus 10 s where taking
        assert float(row["vehicle_u_crash"]) == 100.0
    assert seen == {0, 1}


def test_every_contact_at_the_vehicle_s_fault_is_one_sumo_reports(city_run):
    out, summary = city_run
    interactions = rows(out / "interactions.csv")
    blamed = [r for r in interactions if r["collision_vehicle_at_fault"] == "1"]
    assert all(r["collision_sumo"] == "1" for r in blamed)
    assert summary["collisions_vehicle_at_fault"] == len(blamed) + summary["collisions_untracked"]
    assert summary["collisions_vehicle_at_fault"] + summary["collisions_pedestrian_caused"] == summary["collisions_sumo"]
    # the moving contacts, counted from SUMO's own file: (vehicle, person) pairs ever reported at >= 0.5 m/s
    people = {r["agent_id"] for r in rows(out / "agents.csv") if r["kind"] == "pedestrian"}
    moving = {(c.get("collider"), c.get("victim")) for c in ET.parse(out / "collisions.xml").getroot().iter("collision")
              if c.get("victim") in people and float(c.get("colliderSpeed")) >= MOVING_SPEED_MPS}
    assert summary["collisions_sumo_moving"] == len(moving)


def test_within_reach_before_zone_counts_only_until_the_car_is_in_its_zone():
    grid = load_scenario(SCENARIOS / "grid.toml")
    scenario = grid.with_overrides(right_of_way={**grid["right_of_way"], "within_reach": "before-zone"})
    run = Run(scenario, "chicken", "chicken", Path("unused"), progress=False)
    standing = dict(person_speed=[0.0] * 3, person_to_kerb=[0.0] * 3, person_on_crossing=[False] * 3, person_across=[-1.3] * 3,
                    reach_low=[-2.0] * 3, vehicle_speed=[5.0] * 3)
    # the zone begins 2.25 m before the conflict point: 10 m and 2.26 m away count, 2.25 m (at its edge) and in it yield
    pairs = pairs_at(":A1_c0", **standing, vehicle_distance=[10.0, 2.26, 2.25], zone_before=[2.25] * 3)
    run._right_of_way(None, pairs)
    assert pairs["pedestrian_yields"].tolist() == [False, False, True]


KEEP_CLEAR = load_scenario(SCENARIOS / "grid.toml")


@pytest.mark.parametrize("zone_distance, speed, can_clear, expected", [
    # waits 1 m before the zone: v = 4.5 (sqrt(0.5**2 + 2 * 19 / 4.5) - 0.5) = 11.019 m/s for 20 m at 10 m/s
    (20.0, 10.0, False, 4.5 * (math.sqrt(0.25 + 2 * 19 / 4.5) - 0.5)),
    (5.0, 2.0, False, 4.5 * (math.sqrt(0.25 + 2 * 4 / 4.5) - 0.5)),  # 4.158 m/s: rising to it is allowed, it still stops
    (10.0, 10.0, False, 13.0),  # 100 / 9 = 11.1 m to stop comfortably > 10 m: too close, drives on as capped
    (20.0, 10.0, True, 13.0),  # room beyond the zone: nothing to wait for
    (-1.0, 3.0, False, 13.0),  # in the zone already: it leaves
])
def test_keep_clear_waits_before_a_crossing_it_could_not_leave(zone_distance, speed, can_clear, expected):
    zone_before = 2.25
    pairs = {"vehicle_distance": np.array([zone_distance + zone_before]), "zone_before": np.array([zone_before]),
             "zone_after": np.array([7.0]), "vehicle_speed": np.array([speed]), "vehicle_desired": np.array([13.89])}
    capped = keep_clear(pairs, np.array([13.0]), np.array([can_clear]), KEEP_CLEAR)
    assert capped[0] == pytest.approx(expected)


def test_taking_a_right_of_way_is_stepping_on_after_waiting_while_the_vehicle_has_it():
    # one person over five steps: approaching (no wait yet), waiting, waiting, on the crossing, still on it
    waited, steps = np.array([False]), []
    for yields, on, priority in [(False, False, True), (True, False, True), (True, False, True), (False, True, True), (False, True, True)]:
        waited, taking = taking_right_of_way(waited, np.array([yields]), np.array([on]), np.array([priority]))
        steps.append((bool(waited[0]), bool(taking[0])))
    assert steps == [(False, False), (True, False), (True, False), (True, True), (True, True)]
    # on at a green walk signal after waiting, or on without having waited: no taking
    assert not taking_right_of_way(np.array([True]), np.array([False]), np.array([True]), np.array([False]))[1][0]
    assert not taking_right_of_way(np.array([False]), np.array([False]), np.array([True]), np.array([True]))[1][0]


def test_a_person_who_took_the_right_of_way_broke_the_assumption(city_run):
    out, _ = city_run
    interactions = rows(out / "interactions.csv")
    # (after a contact a person's steps are not judged: it is pushed about)
    took = [r for r in interactions if r["pedestrian_took_right_of_way"] == "1" and r["collision"] == "0"]
    assert took and all(r["pedestrian_broke_assumption"] == "1" for r in took)


def test_a_net_inside_sumo_s_installation_by_its_sumo_path():
    from chicken_traffic.sumo.backend import sumo_home

    assert nets.resolve_net("sumo:tools/game/DRT/osm.net.xml") == sumo_home() / "tools/game/DRT/osm.net.xml"
    with pytest.raises(ChickenInputError, match="does not exist"):
        nets.resolve_net("sumo:tools/no/such.net.xml")


def signal_state(net: Path, light: str, time_s: float) -> tuple[str, float]:
    """A static program's state at ``time_s`` from the net file's phases (offset 0), and how far (s) that
    instant is from the nearest phase switch."""
    logic = next(t for t in ET.parse(net).getroot().iter("tlLogic") if t.get("id") == light)
    phases = [(float(p.get("duration")), p.get("state")) for p in logic.iter("phase")]
    cycle = sum(duration for duration, _ in phases)
    at, start = time_s % cycle, 0.0
    for duration, state in phases:
        if at < start + duration:
            return state, min(at - start, start + duration - at)
        start += duration
    raise AssertionError("unreachable")


def test_a_signalised_crossing_s_right_of_way_follows_its_phase_step_by_step(city_run):
    """Every decision row at the city's signalised crossings against the program in the net file,
    worked out by hand from the phases' durations (rows within a step of a phase switch are left out)."""
    out, _ = city_run
    net = nets.build_net("city")
    index = {c: found[0][1] for c, found in entry_states(net).items() if found and found[0][0] == "3"}
    checked = {0: 0, 1: 0}
    for row in rows(out / "decisions.csv"):
        if row["crossing_id"] not in index:
            continue
        state, margin = signal_state(net, "3", float(row["time_s"]))
        if margin < 0.6:
            continue
        expected = int(state[index[row["crossing_id"]]] not in "Gg")
        assert int(row["vehicle_priority"]) == expected, row
        checked[expected] += 1
    assert checked[0] > 10 and checked[1] > 10  # both phases seen


@given(st.lists(st.tuples(st.floats(-50, 200), st.floats(0, 20), st.floats(0, 20), st.booleans()), min_size=1, max_size=6))
def test_keep_clear_never_raises_the_cap_and_never_brakes_harder_than_comfortable(cases):
    """Its invariants: the command it returns is at most the envelope's cap, and where it lowers it, by no
    more than the comfortable deceleration over one decision period below the present speed."""
    distance, speed, cap, can_clear = (np.array(column) for column in zip(*cases))
    pairs = {"vehicle_distance": distance + 2.25, "zone_before": np.full(len(cases), 2.25), "zone_after": np.full(len(cases), 7.0),
             "vehicle_speed": speed, "vehicle_desired": np.full(len(cases), 13.89)}
    capped = keep_clear(pairs, cap, can_clear, KEEP_CLEAR)
    assert np.all(capped <= cap)
    lowered = capped < cap
    assert np.all(capped[lowered] >= speed[lowered] - 4.5 * 0.5 - 1e-9) and not np.any(lowered & can_clear)
