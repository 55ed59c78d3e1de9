"""chicken_traffic.settings: the one merge, the typed checks at their ends, the one pass_time, and the same
message for the same bad value in each of the six configurations."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.settings import (body_pass_time, checked_bool, checked_choice, checked_integer, checked_keys, checked_number,
                                      checked_pair, merged_settings, parse_setting, pass_time)

DEFAULTS = {"speed": 1.0, "envelope": {"max_decel": 2.0, "reaction": None}, "controller": {"u_crash": 100.0}}


def test_merge_lays_the_config_over_a_copy_of_the_defaults_section_by_section():
    merged = merged_settings(DEFAULTS, {"envelope": {"max_decel": 3.0}}, "ROS")
    assert merged == {"speed": 1.0, "envelope": {"max_decel": 3.0, "reaction": None}, "controller": {"u_crash": 100.0}}
    merged["envelope"]["reaction"] = 9.0
    assert DEFAULTS["envelope"]["reaction"] is None  # a copy, not the defaults themselves
    assert merged_settings(DEFAULTS, None, "ROS") == DEFAULTS


@pytest.mark.parametrize("config, message", [
    ({"sped": 2}, "unknown test setting(s) sped; allowed: speed, envelope, controller"),
    ({"envelope": {"max_decell": 2}}, "unknown test setting(s) envelope.max_decell; allowed: envelope.max_decel, envelope.reaction"),
    ({"envelope": 3}, "test setting 'envelope' must be a mapping of settings, got 3"),
])
def test_unknown_keys_are_named_dotted_with_the_allowed_ones(config, message):
    with pytest.raises(ChickenInputError, match=f"^{re.escape(message)}$"):
        merged_settings(DEFAULTS, config, "test")


def test_an_open_section_keeps_keys_its_owner_checks():
    checked_keys({"controller": {"anything": 1}}, DEFAULTS, "ROS", open_sections=("controller",))
    with pytest.raises(ChickenInputError, match=r"envelope\.x"):
        checked_keys({"envelope": {"x": 1}}, DEFAULTS, "ROS", open_sections=("controller",))


@pytest.mark.parametrize("value, low_inclusive, ok", [
    (0.0, False, False), (0.0, True, True), (5e-324, False, True), (10.0, False, True), (math.nextafter(10.0, 11.0), False, False),
    (True, True, False), (np.True_, True, False), ("1", True, False), (math.nan, True, False), (math.inf, True, False),
    (10**400, True, False), (np.float32(2.5), False, True), (3, False, True),
])
def test_a_number_at_the_ends_of_its_range(value, low_inclusive, ok):
    span = "[0, 10] m" if low_inclusive else "(0, 10] m"
    if ok:
        assert checked_number("gap", value, 0.0, 10.0, low_inclusive=low_inclusive, unit="m", kind="test") == float(value)
    else:
        with pytest.raises(ChickenInputError, match=f"^test setting 'gap' must be a number in {re.escape(span)}, got "):
            checked_number("gap", value, 0.0, 10.0, low_inclusive=low_inclusive, unit="m", kind="test")


def test_a_huge_integer_is_shown_cut_short():
    with pytest.raises(ChickenInputError) as error:
        checked_number("gap", 10**400, 0.0, 10.0)
    assert str(error.value).startswith("gap must be a number in (0, 10], got 1000") and len(str(error.value)) < 80


def test_none_and_words_pass_only_where_allowed():
    assert checked_number("reaction", None, 0.0, 1.0, optional=True) is None
    assert checked_number("reaction_s", "period", 0.0, 1.0, words=("period",)) == "period"
    with pytest.raises(ChickenInputError, match=r"^reaction must be a number in \(0, 1\], got None$"):
        checked_number("reaction", None, 0.0, 1.0)
    with pytest.raises(ChickenInputError, match=r"^reaction_s must be a number in \(0, 1\] or None or 'period', got 'later'$"):
        checked_number("reaction_s", "later", 0.0, 1.0, optional=True, words=("period",))


@pytest.mark.parametrize("value, ok", [(3, True), (20, True), (2, False), (21, False), (3.0, False), (True, False), (np.int64(4), True)])
def test_an_integer_at_the_ends_of_its_range(value, ok):
    if ok:
        assert checked_integer("max_boxes", value, 3, 20, kind="test") == value
    else:
        with pytest.raises(ChickenInputError, match=r"^test setting 'max_boxes' must be an integer in \[3, 20\], got "):
            checked_integer("max_boxes", value, 3, 20, kind="test")


def test_an_integer_without_an_upper_end():
    assert checked_integer("seed", 10**30, 0, None) == 10**30
    with pytest.raises(ChickenInputError, match=r"^seed must be an integer >= 0 or None, got -1$"):
        checked_integer("seed", -1, 0, None, optional=True)


def test_choice_and_bool():
    assert checked_choice("safety", "none", ("envelope", "none")) == "none"
    for bad in ("None", None, ["none"]):
        with pytest.raises(ChickenInputError, match=r"^x setting 'safety' must be one of envelope, none, got "):
            checked_choice("safety", bad, ("envelope", "none"), kind="x")
    assert checked_bool("paired", False) is False
    for bad in (0, 1, "true"):
        with pytest.raises(ChickenInputError, match=r"^paired must be true or false, got "):
            checked_bool("paired", bad)


@pytest.mark.parametrize("value, strict, ok", [
    ((1.0, 1.0), False, True), ((1.0, 1.0), True, False), ([0.5, 2.0], True, True), ((2.0, 1.0), False, False),
    ((0.0, 1.0), False, False), ((1.0, math.inf), False, False), ((1.0,), False, False), ("ab", False, False), (3.0, False, False),
])
def test_a_pair_low_high(value, strict, ok):
    if ok:
        assert checked_pair("u_bounds", value, 0.0, 10.0, unit="s", strict=strict) == tuple(float(v) for v in value)
    else:
        relation = "<" if strict else "<="
        with pytest.raises(ChickenInputError, match=rf"^u_bounds must be a pair \[low, high\] of numbers in \(0, 10\] s with low {relation} high, got "):
            checked_pair("u_bounds", value, 0.0, 10.0, unit="s", strict=strict)


CAR_AND_PERSON = (4.5, 1.8, 0.5, 13.89, 1.3)


def test_pass_time_from_bodies_boxes_and_seconds():
    # by hand: (4.5 + 0.5) / 13.89 = 0.359971..., (1.8 + 0.5) / 1.3 = 1.769230...; half their sum
    assert body_pass_time(*CAR_AND_PERSON) == pytest.approx(1.064601, abs=1e-6)
    assert pass_time("bodies", boxes=(1.0, 1.0, 1.0, 1.0), bodies=CAR_AND_PERSON, high=600.0) == pytest.approx(1.064601, abs=1e-6)
    # boxes: the slower agent's one box at FAST, 0.12 m / 0.2 m/s = 0.6 s against 0.2 m / 0.4 m/s = 0.5 s
    for value in (None, "boxes"):
        assert pass_time(value, boxes=(0.12, 0.2, 0.2, 0.4), bodies=None, high=600.0) == pytest.approx(0.6)
    assert pass_time(600, boxes=(0.12, 0.2, 0.2, 0.4), bodies=None, high=600.0) == 600.0


@pytest.mark.parametrize("value, bodies, allowed", [
    ("bodies", None, "or None or 'boxes'"), (0.0, CAR_AND_PERSON, "or None or 'boxes' or 'bodies'"),
    (600.5, None, "or None or 'boxes'"), (True, None, "or None or 'boxes'"),
])
def test_pass_time_refuses_what_is_not_seconds_or_a_word_its_caller_knows(value, bodies, allowed):
    with pytest.raises(ChickenInputError, match=rf"^k setting 'pass_time' must be a number in \(0, 600\] s {allowed}, got "):
        pass_time(value, boxes=(0.12, 0.2, 0.2, 0.4), bodies=bodies, high=600.0, kind="k")


def test_parse_setting_reads_json_else_text():
    assert parse_setting("a.b=3") == ("a.b", 3)
    assert parse_setting("x=null") == ("x", None)
    assert parse_setting("topic=/cmd_vel") == ("topic", "/cmd_vel")
    assert parse_setting("k==1") == ("k", "=1")
    for bad in ("novalue", "=3"):
        with pytest.raises(ChickenInputError, match="expected KEY=VALUE"):
            parse_setting(bad)


def _controller(value):
    from chicken_traffic import ChickenController

    ChickenController(u_crash=value)


def _experiment(value):
    from chicken_traffic.experiment import simulate

    simulate({"decision_period_s": value})


def _fit(value):
    from chicken_traffic.fit import fit_u_crash

    fit_u_crash(np.array([2, 3]), np.array([True, False]), {"crossing_gap_s": value})


def _highway(value):
    gymnasium = pytest.importorskip("gymnasium")
    pytest.importorskip("highway_env")
    import chicken_traffic  # noqa: F401  registers the environment

    gymnasium.make("chicken_traffic/Crosswalk-v0", config={"duration": value}).reset(seed=0)


def _scenario(value, tmp_path):
    from chicken_traffic.sumo.scenario import load_scenario

    path = tmp_path / "s.toml"
    path.write_text(f'net = "crosswalk"\nduration_s = "{value}"\n')
    load_scenario(path)


def _ros(value):
    from vehicle_io.config import load_config

    load_config(None, [f"update_period={value}"])


@pytest.mark.parametrize("entry, kind, name, span", [
    (_controller, "controller", "u_crash", r"\(0, 1e\+300\] s"),
    (_experiment, "experiment", "decision_period_s", r"\(0, 1e\+07\] s"),
    (_fit, "fit", "crossing_gap_s", r"\(0, 1e\+07\] s"),
    (_highway, "highway env", "duration", r"\(0, 1e\+07\] s"),
    (_scenario, "scenario", "duration_s", r"\(0, 86400\]"),
    (_ros, "ROS", "update_period", r"\(0, 1e\+300\]"),
])
def test_the_same_bad_value_reads_the_same_in_every_configuration(entry, kind, name, span, tmp_path):
    with pytest.raises(ChickenInputError) as error:
        entry("soon", tmp_path) if entry is _scenario else entry("soon")
    assert re.fullmatch(rf"{kind} setting '{name}' must be a number in {span}, got 'soon'", str(error.value)), str(error.value)
