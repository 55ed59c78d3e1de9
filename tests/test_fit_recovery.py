"""Parameter recovery: the simulated experiment at known penalties is fitted back inside the interval.

Fixed seeds and the paper's amount of data (27 subjects x 20 crossings): deterministic, never flaky.
Across seeds 0-11 the 95% intervals contained the true penalty 35 times in 36.
"""

from __future__ import annotations

import numpy as np
import pytest

from chicken_traffic.experiment import collect_rows, simulate
from chicken_traffic.fit import PAPER_CANDIDATES, fit_observations, fit_report, observations_from_columns


def experiment_rows(u_crash: float, seed: int = 0) -> dict[str, np.ndarray]:
    return collect_rows(list(simulate({"u_crash": u_crash, "vehicle_u_crash": 100.0, "subjects": 27, "crossings": 20, "seed": seed})))


@pytest.mark.parametrize("u_crash", [3.0, 10.0, 100.0])
def test_the_penalty_is_recovered_inside_an_interval_that_excludes_its_neighbours(u_crash):
    result, counts = fit_observations(observations_from_columns(experiment_rows(u_crash)))
    assert result.status == "fitted"
    assert result.contains(u_crash)
    index = PAPER_CANDIDATES.index(u_crash)
    for neighbour in (PAPER_CANDIDATES[index - 1], PAPER_CANDIDATES[index + 1]):
        assert not result.contains(neighbour)
        assert result.candidates[neighbour] < result.candidates[u_crash]
    assert counts["first_2m"] > 0 and counts["not_interesting"] > 0 and counts["kept"] > 1000


@pytest.mark.parametrize("p_slow", [0.5, 0.3])
def test_random_actions_are_reported_as_no_signal(p_slow):
    rows = experiment_rows(3.0)
    rng = np.random.default_rng(11)
    rows["pedestrian_action"] = np.where(rng.random(len(rows["time_s"])) < p_slow, "SLOW", "FAST")
    result, _ = fit_observations(observations_from_columns(rows))
    report = fit_report(result)
    assert report["status"] == "no-signal" and report["u_crash_best"] is None
    assert report["u_crash_ci95"] == [None, None] and report["u_crash_mle"] > 0
