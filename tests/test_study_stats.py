"""A study's statistics against hand-worked values: t quantiles, intervals over seeds, exposure rates, groups."""

from __future__ import annotations

import math

import pytest

from chicken_traffic.sumo.study import (
    METRICS,
    aggregate,
    comparison_columns,
    exposure_rates,
    mean_ci95,
    per_1000_interactions,
    per_hour,
    t_quantile_975,
)


@pytest.mark.parametrize("dof, table_value", [(1, 12.706), (2, 4.303), (3, 3.182), (9, 2.262), (1000, 1.962)])
def test_the_t_quantile_is_the_printed_table_value(dof, table_value):
    assert t_quantile_975(dof) == pytest.approx(table_value, abs=5e-4)


def test_the_interval_of_a_hand_worked_sample():
    # 2, 4, 6, 8: mean 5, s^2 = (9 + 1 + 1 + 9) / 3 = 20/3, s/sqrt(4) = 1.2909944; t(0.975, 3) = 3.1824463;
    # half width 1.2909944 * 3.1824463 = 4.1085205
    mean, low, high = mean_ci95([2.0, 4.0, 6.0, 8.0])
    assert mean == 5.0
    assert low == pytest.approx(5.0 - 4.1085205, abs=1e-6) and high == pytest.approx(5.0 + 4.1085205, abs=1e-6)


def test_undefined_values_are_left_out_and_one_value_has_no_interval():
    # 1 and 3 (NaN and None left out): mean 2, s = sqrt(2), s/sqrt(2) = 1, t(0.975, 1) = 12.706205
    mean, low, high = mean_ci95([1.0, math.nan, None, 3.0])
    assert mean == 2.0 and low == pytest.approx(2.0 - 12.706205, abs=1e-5) and high == pytest.approx(2.0 + 12.706205, abs=1e-5)
    mean, low, high = mean_ci95([7.5])
    assert mean == 7.5 and math.isnan(low) and math.isnan(high)  # not a zero-width interval
    assert all(math.isnan(v) for v in mean_ci95([]))
    assert mean_ci95([4.0, 4.0, 4.0]) == (4.0, 4.0, 4.0)  # no spread: the interval is the mean


def test_rates_by_exposure():
    assert per_1000_interactions(3, 200) == 15.0
    assert per_hour(2, 1800.0) == 4.0
    assert math.isnan(per_1000_interactions(0, 0)) and math.isnan(per_hour(1, 0.0))
    rates = exposure_rates({"collisions": 1, "collisions_sumo": 2, "collisions_sumo_moving": 3, "near_misses": 4, "interactions": 50,
                            "sim_seconds": 600.0})
    assert rates == {"collisions_per_1000_interactions": 20.0, "collisions_sumo_per_1000_interactions": 40.0,
                     "collisions_sumo_moving_per_1000_interactions": 60.0, "near_misses_per_1000_interactions": 80.0,
                     "collisions_per_hour": 6.0, "near_misses_per_hour": 24.0}
    older = exposure_rates({"collisions": 1, "near_misses": 4, "interactions": 50, "sim_seconds": 600.0})  # before SUMO's count
    assert math.isnan(older["collisions_sumo_per_1000_interactions"]) and older["collisions_per_1000_interactions"] == 20.0


def run(policy: str, seed: int, status: str = "complete", **numbers) -> dict:
    summary = dict.fromkeys(["vehicle_mean_delay_s", "pedestrian_mean_delay_s", "games_played", "collisions_sumo",
                             "collisions_geometric", "vehicles_completed", "pedestrians_completed", "wall_seconds"], 1.0)
    summary.update(interactions=100, near_misses=0, collisions=0, sim_seconds=3600.0)
    summary.update(numbers)
    return {"policy": policy, "pedestrian_policy": "assertive", "pedestrians_per_hour": 200.0, "seed": seed,
            "penalties.vehicle_s": 100.0, "status": status, **(summary if status != "failed" else {})}


def test_groups_over_seeds_with_every_metric_and_its_interval():
    groups = ["pedestrian_policy", "pedestrians_per_hour", "policy", "penalties.vehicle_s"]
    records = [run("chicken", 0, collisions=1, vehicle_mean_delay_s=2.0), run("chicken", 1, collisions=3, vehicle_mean_delay_s=4.0),
               run("never-yield", 0, interactions=0), run("never-yield", 1, status="failed"),
               run("never-yield", 2, status="incomplete", collisions=50)]
    rows = aggregate(records, groups, seeds=[0, 1, 2])
    assert [row["policy"] for row in rows] == ["chicken", "never-yield"]
    chicken, never = rows
    assert (chicken["runs"], chicken["seeds"], chicken["failed"], chicken["complete"]) == (2, "0 1", 0, False)  # seed 2 missing
    # collisions 1 and 3 per 100 interactions: 10 and 30 per 1,000; mean 20, s = 14.142, s/sqrt(2) = 10, t = 12.706
    assert chicken["collisions_per_1000_interactions"] == 20.0
    assert chicken["collisions_per_1000_interactions_ci95_high"] == pytest.approx(20.0 + 127.06205, abs=1e-4)
    assert chicken["collisions_per_hour"] == 2.0 and chicken["vehicle_mean_delay_s"] == 3.0
    # only the complete run counts: its rate per interaction is undefined, its count is not
    assert (never["runs"], never["seeds"], never["failed"], never["complete"]) == (1, "0", 1, False)
    assert math.isnan(never["collisions_per_1000_interactions"]) and never["collisions"] == 0.0
    assert math.isnan(never["collisions_ci95_low"])
    columns = comparison_columns(groups)
    assert all(f"{m}_ci95_low" in columns and f"{m}_ci95_high" in columns and m in columns for m in METRICS)
    assert {"runs", "seeds", "complete"} <= set(columns) and set(columns) <= set(chicken)


def test_error_bars_are_never_negative_when_rounding_puts_a_mean_outside_its_interval():
    from chicken_traffic.sumo.plots import _error_bars

    # equal runs: the interval is the mean itself, computed along another path (0.1 + 0.2 != 0.3)
    points = [{"d": 0.3, "d_ci95_low": 0.1 + 0.2, "d_ci95_high": 0.1 + 0.2},
              {"d": 2.0, "d_ci95_low": 1.0, "d_ci95_high": 3.5},
              {"d": 0.5, "d_ci95_low": -1.0, "d_ci95_high": float("nan")}]
    assert _error_bars(points, "d") == [[0.0, 1.0, 0.5], [pytest.approx(5.6e-17, abs=1e-16), 1.5, 0.0]]
