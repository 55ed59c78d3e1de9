"""Fit the pedestrians' crash penalty to their observed yields (paper, section 3).

Pipeline, one module each: read observations (:mod:`.readers`, :func:`read_observations`: our
CSV/Parquet columns, the SUMO runner's ``decisions.csv``, or ``/chicken_game_info`` ``.mcap``
recordings, parsed into :class:`Observations` by :mod:`.observations`), filter them as the paper
did (:mod:`.filtering`), fit ``U_crash`` by maximum likelihood (:mod:`.likelihood`), optionally the
distribution of penalties across subjects (:mod:`.population`), and write the numbers and
Fig. 7 / Fig. 8 (:mod:`.report`). Settings: :mod:`.settings`.

Observation columns (CSV or Parquet, one row per decision step):

==========================  =====================================================================
``subject``                 who walked (any text)
``crossing``                which crossing of that subject (any text or number)
``time_s`` (or ``time``)    seconds, increasing within a crossing
``pedestrian_distance_m``   pedestrian's distance to the conflict point, metres; or
``pedestrian_boxes``        the same as a box count (``floor(distance / pedestrian_box)``)
``vehicle_distance_m``      vehicle's distance, metres; or ``vehicle_boxes``; needed only to
                            compute ``interesting`` when that column is missing
``pedestrian_action``       ``SLOW`` or ``FAST``; missing or blank: inferred from the motion
``interesting``             true/false (1/0): a game was played; missing: computed
``game_boxes``              optional: n of the state (n, n) the game was played on
``pedestrian_x``, ``_y``    optional map positions, metres: used to infer actions from speed
==========================  =====================================================================

Rows without the interesting flag or the action are *raw tracks*: ``interesting`` comes from the
decision module's rule (:meth:`ChickenController.decide_distances`, FAST arrival times closer than
the pass time), and an action from the speed over the decision period that follows it: SLOW when
the pedestrian moved slower than ``slow_below_m_s`` (default: halfway between the SLOW and FAST
speeds, 0.3 m/s). The speed comes from positions when given, else from distances (box counts give
a coarse speed: one box per 0.5 s period is FAST, none is SLOW). A crossing's last row has no
following period: its action stays unknown and the row is dropped.

The model's prediction is the pedestrian's P(SLOW) at the diagonal state (n, n) of the symmetric
game with penalty ``U_crash`` (:func:`chicken_traffic.curves.diagonal_yield_prob`), n = the
pedestrian's box count as the paper fits it (``state="game"``: the state the decision module played).

*No signal.* A constant yield probability (its own maximum-likelihood value) is the null model.
The fit is reported only when the best penalty beats it by the chi-square(1) 95% criterion,
``2 (LL_best - LL_constant) >= 3.84`` (both models have one free parameter), and its 95% interval
does not span the whole search range. Otherwise ``status`` is ``"no-signal"`` and ``u_crash_best``
is null. Penalties of about 1e5 s and more predict an almost constant yield probability (0.6)
out to 6 m, so such behaviour is "no signal" too: the model explains no more than a constant does.
"""

from __future__ import annotations

from chicken_traffic.fit.filtering import filter_observations, fitted_state
from chicken_traffic.fit.likelihood import (
    CHI2_1DOF_95,
    BoxCounts,
    FitResult,
    constant_log_likelihood,
    fit_filtered,
    fit_observations,
    fit_u_crash,
    log_likelihood,
    log_likelihoods,
)
from chicken_traffic.fit.observations import FAST, FIT_COLUMNS, SLOW, Observations, UnknownColumnsWarning, infer_slow, observations_from_columns
from chicken_traffic.fit.population import PopulationFit, fit_population, plot_population
from chicken_traffic.fit.readers import GAME_INFO_TOPIC, RecordingDamagedWarning, read_csv_columns, read_game_info_columns, read_observations, read_parquet_columns
from chicken_traffic.fit.report import beta_posterior, fit_report, interval_envelope, plot_fit, write_fit_outputs, write_json, yield_table
from chicken_traffic.fit.settings import FIT_STATES, PAPER_CANDIDATES, default_config

__all__ = [
    "CHI2_1DOF_95", "FAST", "FIT_COLUMNS", "FIT_STATES", "GAME_INFO_TOPIC", "PAPER_CANDIDATES", "SLOW",
    "BoxCounts", "FitResult", "Observations", "PopulationFit", "RecordingDamagedWarning", "UnknownColumnsWarning",
    "beta_posterior", "constant_log_likelihood", "default_config", "filter_observations", "fit_filtered",
    "fit_observations", "fit_population", "fit_report", "fit_u_crash", "fitted_state", "infer_slow",
    "interval_envelope", "log_likelihood", "log_likelihoods", "observations_from_columns", "plot_fit", "plot_population",
    "read_csv_columns", "read_game_info_columns", "read_observations", "read_parquet_columns",
    "write_fit_outputs", "write_json", "yield_table",
]
