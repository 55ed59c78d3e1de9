"""The pedestrians' side of a study: their delay and waiting beside the vehicles' delay in comparison.csv,
report.md, the printed table and the Pareto figure, from hand-made run summaries (values worked by hand)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from chicken_traffic.sumo.plots import MARKERS, pareto_figure, series
from chicken_traffic.sumo.scenario import load_scenario
from chicken_traffic.sumo.study import aggregate, format_table, write_report, write_table
from chicken_traffic.sumo.sweep import SweepResult, make_spec

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "crosswalk.toml"
T_1 = 12.706205
"""t(0.975, 1): with two seeds a and b the interval is mean ± T_1 · |a − b| / 2 (s / √2 = |a − b| / 2)."""
DELAYS = ["vehicle_mean_delay_s", "pedestrian_mean_delay_s", "pedestrian_mean_waiting_s"]
RUNS = {
    # (pedestrians, ped/h, vehicles): seed 0's and seed 1's (vehicle delay, pedestrian delay, pedestrian waiting,
    # collisions in 100 interactions); never-yield's cars are quick because people stand aside for them
    ("assertive", 50.0, "chicken"): [(2.0, 1.0, 0.5, 0), (4.0, 3.0, 1.5, 0)],
    ("assertive", 50.0, "never-yield"): [(1.0, 6.0, 4.0, 2), (1.5, 10.0, 8.0, 4)],
    ("assertive", 800.0, "chicken"): [(60.0, 2.0, 1.0, 0), (80.0, 4.0, 2.0, 1)],
    ("assertive", 800.0, "never-yield"): [(0.8, 30.0, 20.0, 6), (1.0, 50.0, 40.0, 8)],
    ("chicken", 50.0, "chicken"): [(3.0, 1.5, 0.25, 0), (5.0, 2.5, 0.75, 0)],
    ("chicken", 50.0, "never-yield"): [(1.2, 8.0, 6.0, 1), (1.4, 12.0, 9.0, 3)],
    ("chicken", 800.0, "chicken"): [(100.0, 3.0, 1.0, 0), (140.0, 5.0, 3.0, 0)],
    ("chicken", 800.0, "never-yield"): [(0.9, 40.0, 30.0, 5), (1.1, 60.0, 50.0, 7)],
}


@pytest.fixture(scope="module")
def spec():
    return make_spec(load_scenario(SCENARIO), ["chicken", "never-yield"], ["assertive", "chicken"], [50.0, 800.0], [0, 1])


def records(runs: dict = RUNS) -> list[dict]:
    """Sweep records (as :func:`chicken_traffic.sumo.sweep.run_sweep` makes them) of the hand-made summaries."""
    made = []
    for (pedestrian_policy, demand, policy), seeds in runs.items():
        for seed, (vehicle, pedestrian, waiting, collisions) in enumerate(seeds):
            made.append({"policy": policy, "pedestrian_policy": pedestrian_policy, "pedestrians_per_hour": demand, "seed": seed,
                         "status": "complete", "attempts": 1, "error": None, "run_dir": f"runs/{policy}-{seed}",
                         "vehicle_mean_delay_s": vehicle, "pedestrian_mean_delay_s": pedestrian,
                         "pedestrian_mean_waiting_s": waiting, "interactions": 100, "near_misses": 0, "collisions": collisions,
                         "collisions_sumo": collisions + 1, "collisions_sumo_moving": collisions,
                         "sim_seconds": 600.0})
    return made


def expected(group: tuple, metric: str) -> tuple[float, float, float]:
    """The group's mean and 95% bounds of ``metric``, worked from its two seeds."""
    a, b = (seed[DELAYS.index(metric)] if metric in DELAYS else 10.0 * seed[3] for seed in RUNS[group])
    half = T_1 * abs(a - b) / 2
    return (a + b) / 2, (a + b) / 2 - half, (a + b) / 2 + half


def test_comparison_csv_report_and_printed_table_show_both_sides_side_by_side(spec, tmp_path):
    rows = aggregate(records(), spec.group_columns, spec.seeds)
    write_table(rows, spec.group_columns, tmp_path / "comparison.csv")
    write_report(spec, SweepResult(records(), 16, interrupted=False), rows, [], tmp_path / "report.md")
    with open(tmp_path / "comparison.csv") as handle:
        reader = csv.DictReader(handle)
        table = {(r["pedestrian_policy"], float(r["pedestrians_per_hour"]), r["policy"]): r for r in reader}
    start = reader.fieldnames.index("vehicle_mean_delay_s")
    assert reader.fieldnames[start:start + 9] == [c for m in DELAYS for c in (m, f"{m}_ci95_low", f"{m}_ci95_high")]
    for group, row in table.items():
        for metric in DELAYS:
            mean, low, high = expected(group, metric)
            assert float(row[metric]) == pytest.approx(mean, abs=1e-9)
            assert (float(row[f"{metric}_ci95_low"]), float(row[f"{metric}_ci95_high"])) == (
                pytest.approx(low, abs=1e-5), pytest.approx(high, abs=1e-5))
    # assertive people at 800 an hour against never-yield: cars 0.9 ±1.27 s, people 40 ±127.06 s of which 30 ±127.06 stood
    quick_cars = "| never-yield | assertive | 800 | 2 | 0.90 ±1.27 | 40.00 ±127.06 | 30.00 ±127.06 |"
    report = (tmp_path / "report.md").read_text()
    assert "| runs | veh delay s | ped delay s | ped waiting s |" in report and quick_cars in report
    assert "waiting is the time it stood still" in report
    printed = [line.split() for line in format_table(rows, spec.group_columns).splitlines()]  # what the CLI prints
    assert printed[0][4:13] == ["veh", "delay", "s", "ped", "delay", "s", "ped", "waiting", "s"]
    assert ["never-yield", "assertive", "800", "2", "0.90", "±1.27", "40.00", "±127.06", "30.00", "±127.06"] in \
           [line[:10] for line in printed]


def panels(figure) -> dict[tuple[int, int], object]:
    """The figure's axes by (row, column) of its grid."""
    return {(a.get_subplotspec().rowspan.start, a.get_subplotspec().colspan.start): a for a in figure.axes}


def test_the_pareto_figure_has_the_pedestrians_delay_under_the_safety_panel(spec):
    rows = aggregate(records(), spec.group_columns, spec.seeds)
    figure = pareto_figure(spec, rows)
    grid = panels(figure)
    assert sorted(grid) == [(0, 0), (0, 1), (1, 0), (1, 1)]  # a row per trade-off, a column per pedestrian policy
    assert grid[0, 0].get_ylabel() == "SUMO contacts with a moving car\nper 1,000 interactions" and grid[1, 0].get_ylabel() == "mean pedestrian delay (s)"
    assert grid[1, 0].get_yscale() == "log" and grid[1, 0].get_xscale() == "log"
    assert "the pedestrians' delay (bottom)" in figure.get_suptitle()
    policy_of = {line.color: line.policy for line in series(spec)}
    for (r, c), axes in grid.items():
        pedestrian_policy, metric = spec.pedestrian_policies[c], ["collisions_sumo_moving_per_1000_interactions", "pedestrian_mean_delay_s"][r]
        drawn = {}
        for container in axes.containers:
            data, _, (x_bars, y_bars) = container.lines
            policy = policy_of[data.get_color()]
            drawn[policy] = data.get_xydata().tolist()
            bars = []  # this row's metric's interval at each point, cut at 0 below: (x, low) to (x, high)
            for demand in (50.0, 800.0):
                x, (_, low, high) = expected((pedestrian_policy, demand, policy), "vehicle_mean_delay_s")[0], \
                    expected((pedestrian_policy, demand, policy), metric)
                bars += [x, max(low, 0.0), x, high]
            assert [value for segment in y_bars.get_segments() for value in segment.ravel()] == pytest.approx(bars, abs=1e-5)
        assert drawn == {policy: [list(expected((pedestrian_policy, demand, policy), m)[0] for m in ("vehicle_mean_delay_s", metric))
                                  for demand in (50.0, 800.0)] for policy in spec.policies}
        (x_low, x_high), (y_low, y_high) = axes.get_xlim(), axes.get_ylim()
        assert all(x_low < x < x_high and y_low <= y < y_high for points in drawn.values() for x, y in points)
    markers = lambda axes: sorted((line.get_color(), line.get_marker(), line.get_markersize()) for line in axes.lines
                                  if line.get_marker() in set(MARKERS))
    assert markers(grid[0, 0]) == markers(grid[1, 0]) and len(markers(grid[1, 0])) == 4  # the same policies, demands, styles


def test_a_pedestrian_delay_of_zero_keeps_the_axis_linear_so_its_point_shows(spec):
    runs = {**RUNS, ("chicken", 50.0, "chicken"): [(3.0, 0.0, 0.0, 0), (5.0, 0.0, 0.0, 0)]}
    figure = pareto_figure(spec, aggregate(records(runs), spec.group_columns, spec.seeds))
    axes = panels(figure)[1, 1]
    assert axes.get_yscale() == "linear" and axes.get_ylim()[0] < 0.0 < axes.get_ylim()[1]
    assert axes.get_xscale() == "log"  # the vehicles' delays are all positive
    assert axes.containers[0].lines[0].get_xydata().tolist() == [[4.0, 0.0], [120.0, 4.0]]  # chicken's, the 0 drawn


def test_the_comparison_figure_has_the_pedestrians_waiting_under_their_delay(spec):
    from chicken_traffic.sumo.plots import AGAINST_DEMAND, _panels_against_demand

    figure = _panels_against_demand(spec, aggregate(records(), spec.group_columns, spec.seeds), AGAINST_DEMAND, "all")
    grid = panels(figure)
    assert [grid[r, 0].get_ylabel() for r in range(3)] == ["vehicle delay (s)", "pedestrian delay (s)", "pedestrian waiting (s)"]
    policy_of = {line.color: line.policy for line in series(spec)}
    for c, pedestrian_policy in enumerate(spec.pedestrian_policies):
        drawn = {policy_of[line.get_color()]: line.get_xydata().tolist() for line in grid[2, c].lines}
        assert drawn == {policy: [[demand, expected((pedestrian_policy, demand, policy), "pedestrian_mean_waiting_s")[0]]
                                  for demand in (50.0, 800.0)] for policy in spec.policies}
