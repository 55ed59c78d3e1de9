"""The population fit: its per-subject likelihoods against the single fit's, and recovery of a known
population from decisions simulated with the solver."""

import json
import math

import numpy as np
import pytest

from chicken_traffic import ChickenInputError
from chicken_traffic.cli import main
from chicken_traffic.curves import diagonal_yield_prob
from chicken_traffic.fit import BoxCounts, fit_u_crash, log_likelihood
from chicken_traffic.fit.population import MAX_STATE, fit_population, subject_log_likelihoods


def simulated(median: float, sigma: float, subjects: int, decisions: int, seed: int):
    """Decisions of subjects with lognormal penalties: SLOW with the game's own probability."""
    rng = np.random.default_rng(seed)
    penalties = median * np.exp(sigma * rng.standard_normal(subjects))
    subject = np.repeat(np.arange(subjects), decisions)
    boxes = rng.integers(2, 30, size=subjects * decisions)
    p = np.concatenate([diagonal_yield_prob(u, boxes[subject == i]) for i, u in enumerate(penalties)])
    return subject, boxes, rng.random(len(boxes)) < p, penalties


def test_each_subject_s_likelihood_is_the_single_fit_s_on_its_own_decisions():
    subject, boxes, slow, _ = simulated(5.0, 1.0, 4, 60, seed=0)
    log_u = np.log([0.8, 3.0, 40.0])
    subjects, table = subject_log_likelihoods(subject, boxes, slow, log_u)
    assert subjects.tolist() == [0, 1, 2, 3]
    for i in subjects:
        counts = BoxCounts.of(boxes[subject == i], slow[subject == i])
        assert table[i] == pytest.approx([log_likelihood(math.exp(g), counts) for g in log_u], abs=1e-9)


def test_a_spread_population_is_recovered_within_its_intervals():
    """Six simulated studies of 150 subjects: 95% intervals hold the true median and sigma in at
    least five (a correct interval misses five or more times in 0.3% of such runs)."""
    covered_median = covered_sigma = 0
    for seed in range(1, 7):
        subject, boxes, slow, _ = simulated(10.0, 0.7, 150, 80, seed=seed)
        result = fit_population(subject, boxes, slow)
        assert result.status == "fitted" and result.likelihood_ratio_vs_single > 2.71
        assert result.sigma_ci95[0] > 0.3  # the spread is seen, not only allowed
        assert result.median_s == pytest.approx(10.0, rel=0.25) and result.sigma == pytest.approx(0.7, rel=0.3)
        covered_median += result.median_ci95[0] <= 10.0 <= result.median_ci95[1]
        covered_sigma += result.sigma_ci95[0] <= 0.7 <= result.sigma_ci95[1]
    assert covered_median >= 5 and covered_sigma >= 5


def test_one_shared_penalty_shows_no_spread_and_matches_the_single_fit():
    subject, boxes, slow, _ = simulated(10.0, 0.0, 100, 80, seed=2)
    result = fit_population(subject, boxes, slow)
    single = fit_u_crash(boxes, slow)
    assert result.status == "sigma-not-identified"
    assert result.sigma_ci95[0] == 0.0
    assert result.median_ci95[0] <= 10.0 <= result.median_ci95[1]
    # sigma = 0 on the quadrature grid is the single model at the nearest grid penalty: never better
    # than the single fit's continuous optimum, and within the grid's discretisation of it
    assert single.log_likelihood - 0.5 <= result.single_log_likelihood <= single.log_likelihood + 1e-9


def test_subjects_posterior_means_follow_their_own_penalties():
    subject, boxes, slow, penalties = simulated(10.0, 1.0, 60, 150, seed=3)
    result = fit_population(subject, boxes, slow)
    rank = lambda values: np.argsort(np.argsort(values))
    assert np.corrcoef(rank(result.posterior_mean_s), rank(penalties))[0, 1] > 0.6


def test_bad_input_is_one_clear_error():
    with pytest.raises(ChickenInputError, match="n >= 2"):
        fit_population([0, 1], [1, 3], [True, False])
    with pytest.raises(ChickenInputError, match=f"<= {MAX_STATE} boxes"):
        fit_population([0, 1], [3, MAX_STATE + 1], [True, False])
    with pytest.raises(ChickenInputError, match="one subject, state and action"):
        fit_population([0], [3, 4], [True, False])


def test_fit_population_command_writes_its_report_entry_and_figure(tmp_path, capsys):
    data = tmp_path / "population.csv"
    assert main(["synth", "--u-crash", "10", "--u-crash-sigma", "0.7", "--subjects", "40", "--crossings", "20", "--seed", "3",
                 "--out", str(data)]) == 0
    out = tmp_path / "fit"
    assert main(["fit", str(data), "--population", "--out", str(out)]) == 0
    population = json.loads((out / "report.json").read_text())["population"]
    assert {"median_s", "median_ci95", "sigma", "sigma_ci95", "status", "likelihood_ratio_vs_single"} <= set(population)
    assert population["status"] in ("fitted", "sigma-not-identified")
    assert population["files"] == ["population_subjects.csv", "population.png", "population.svg"]
    assert all((out / name).stat().st_size > 0 for name in population["files"])
    rows = (out / "population_subjects.csv").read_text().splitlines()
    assert rows[0] == "subject,posterior_mean_u_crash_s" and len(rows) == 41
    assert "population (" in capsys.readouterr().out


@pytest.mark.parametrize("sigma, seed", [(0.7, 0), (0.7, 3), (0.0, 0)])
def test_synth_at_60_subjects_by_20_crossings_is_recovered(tmp_path, sigma, seed):
    """The issue's protocol through the commands: median 10 s, sigma 0.7 gives intervals holding
    both; everybody at 10 s gives a sigma interval that reaches 0. (Seeds 0-5 at 0.7 all held both.)"""
    data, out = tmp_path / "data.csv", tmp_path / "fit"
    assert main(["synth", "--u-crash", "10", "--u-crash-sigma", str(sigma), "--subjects", "60", "--crossings", "20",
                 "--seed", str(seed), "--out", str(data)]) == 0
    assert main(["fit", str(data), "--population", "--no-plots", "--out", str(out)]) == 0
    population = json.loads((out / "report.json").read_text())["population"]
    low, high = population["median_ci95"]
    assert low <= 10.0 <= high
    if sigma:
        assert population["status"] == "fitted" and population["sigma_ci95"][0] <= sigma <= population["sigma_ci95"][1]
        assert population["sigma_ci95"][0] > 0.2  # the spread is seen, not only allowed
    else:
        assert population["status"] == "sigma-not-identified" and population["sigma_ci95"][0] == 0.0


def test_fit_population_states_beyond_its_limit_are_refused_before_the_single_fit(tmp_path, capsys):
    """The single fit of 2,001-box states takes seconds; the population fit's limit refused it only after."""
    data = tmp_path / "far.csv"
    data.write_text("subject,crossing,time_s,pedestrian_boxes,pedestrian_action,interesting\n"
                    + "".join(f"s{i % 3},{i},0,{MAX_STATE + 1 - i},{'SLOW' if i % 2 else 'FAST'},true\n" for i in range(60)))
    assert main(["fit", str(data), "--out", str(tmp_path / "o"), "--population", "--no-plots", "--skip-first-m", "0"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "likelihood grid" not in err and len(err.splitlines()) == 1
    assert f"states must be <= {MAX_STATE} boxes, got {MAX_STATE + 1}" in err
