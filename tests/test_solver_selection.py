"""The solver's equilibrium selection on constructed 2x2 stage games (issue 15).

In the solved tables the candidate equilibria never disagree, so a wrong priority would pass every
table test. Here each stage game is built so that the candidates differ, and the expected choice is
worked out by hand from the documented rule (``select_equilibrium``'s docstring, docs/model.md
"Equilibrium selection"): the equilibrium with the smallest ``|P_Y(SLOW) - P_X(SLOW)|``, the first
in nashpy's order on ties -- (SLOW, SLOW), (SLOW, FAST), (FAST, SLOW), (FAST, FAST), then the
completely mixed one. Index 0 = SLOW everywhere; A is Y's (row) payoff matrix, B is X's (column).
A second method, nashpy's support enumeration (the reference the pod's node ran), checks the rule
on random small-integer games, ties included.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chicken_traffic.solver import play_stage, select_equilibrium

Matrix = list[list[float]]


def gains_of(a: Matrix, b: Matrix) -> tuple[float, float, float, float]:
    """The four gains ``select_equilibrium`` takes, by its docstring's definition:
    ``A00 - A10, A01 - A11, B00 - B01, B10 - B11`` (each player's gain from SLOW over FAST
    against the other's SLOW, then against its FAST)."""
    return a[0][0] - a[1][0], a[0][1] - a[1][1], b[0][0] - b[0][1], b[1][0] - b[1][1]


def selected(a: Matrix, b: Matrix) -> tuple[float, float]:
    """``(p, q)`` that ``select_equilibrium`` keeps for the one game (A, B)."""
    p, q = select_equilibrium(*(np.array([g], dtype=float) for g in gains_of(a, b)))
    return float(p[0]), float(q[0])


# (A, B, expected (p, q)), each worked by hand; the comment says which equilibria exist and why the
# expected one is first under the documented rule.
GENERIC_GAMES = {
    # SLOW strictly dominant for both: (SLOW, SLOW) is the only equilibrium
    "slow-dominant": ([[1, 1], [0, 0]], [[1, 0], [1, 0]], (1.0, 1.0)),
    # FAST strictly dominant for both (prisoner's dilemma shape): (FAST, FAST) only
    "fast-dominant": ([[0, 0], [1, 1]], [[0, 1], [0, 1]], (0.0, 0.0)),
    # Y's SLOW dominant, X's FAST dominant: (SLOW, FAST) only, |p - q| = 1 and still chosen
    "slow-fast-only": ([[1, 1], [0, 0]], [[0, 1], [0, 1]], (1.0, 0.0)),
    # the mirror: (FAST, SLOW) only, the profile select_equilibrium falls back to
    "fast-slow-only": ([[0, 0], [1, 1]], [[1, 0], [1, 0]], (0.0, 1.0)),
    # coordination: (SLOW, SLOW), (FAST, FAST) and the mixed p = q = 1/3 (X indifferent when
    # 2p = 1 - p) all have |p - q| = 0; nashpy's order puts (SLOW, SLOW) first
    "coordination": ([[2, 0], [0, 1]], [[2, 0], [0, 1]], (1.0, 1.0)),
    # Chicken: (SLOW, FAST), (FAST, SLOW) (|p - q| = 1) and the mixed one. X indifferent:
    # SLOW pays p*1 + (1-p)*1 = 1, FAST p*3 + (1-p)*(-1) = 4p - 1, so p = 1/2; Y indifferent:
    # SLOW pays q*1 + (1-q)*1 = 1, FAST q*2 + (1-q)*(-2) = 4q - 2, so q = 3/4. |p - q| = 1/4 < 1: mixed
    "chicken": ([[1, 1], [2, -2]], [[1, 3], [1, -1]], (0.5, 0.75)),
    # matching pennies: no pure equilibrium. X: SLOW p*0 + (1-p)*4, FAST p*1: p = 4/5; Y: SLOW
    # q*1 + (1-q)*(-3), FAST 0: q = 3/4
    "pennies": ([[1, -3], [0, 0]], [[0, 1], [4, 0]], (0.8, 0.75)),
}

# Payoff ties, where a weak inequality in an equilibrium test decides; each game is a boundary of
# one condition (``>= 0`` against ``> 0``, ``<= 0`` against ``< 0``) and of the mixed test's strictness.
TIED_GAMES = {
    # every profile is an equilibrium: the first, (SLOW, SLOW)
    "all-ties": ([[0, 0], [0, 0]], [[0, 0], [0, 0]], (1.0, 1.0)),
    # Y's gain vs SLOW is 0, X's gains (0, 1): (SLOW, SLOW) holds with equality, as does (SLOW, FAST);
    # (SLOW, SLOW) comes first. No mixed one: Y's gains (0, 1) are not of strictly opposite signs
    "y-tie-vs-slow": ([[0, 1], [0, 0]], [[0, 0], [1, 0]], (1.0, 1.0)),
    # Y's gains (1, 1), X's gain vs SLOW 0: (SLOW, SLOW) with equality for X, and (SLOW, FAST)
    "x-tie-vs-slow": ([[1, 1], [0, 0]], [[0, 0], [1, 0]], (1.0, 1.0)),
    # Y's gains (-1, 0), X's (-1, 0): (FAST, FAST) with equality for both; (SLOW, FAST) and
    # (FAST, SLOW) hold too but have |p - q| = 1
    "both-tie-vs-fast": ([[0, 0], [1, 0]], [[0, 1], [0, 0]], (0.0, 0.0)),
    # Y's gains (-1, -1), X's (-1, 0): (FAST, FAST) with equality for X only, and (FAST, SLOW)
    "x-tie-vs-fast": ([[0, 0], [1, 1]], [[0, 1], [0, 0]], (0.0, 0.0)),
    # Y's gains (-1, 0), X's (-1, 1): (SLOW, FAST) with equality for Y, and (FAST, SLOW); no
    # (FAST, FAST) (X gains 1 by SLOW against FAST) and no mixed one (Y's gain vs FAST is 0)
    "y-tie-slow-fast": ([[0, 0], [1, 0]], [[0, 1], [1, 0]], (1.0, 0.0)),
    # Y's gains (-1, 1), X's (0, 1): (SLOW, FAST) with equality for X, and (FAST, SLOW)
    "x-tie-slow-fast": ([[0, 1], [1, 0]], [[0, 0], [1, 0]], (1.0, 0.0)),
    # Y's gains (-1, 1) (Chicken-like), X's (-1, -1) (FAST dominant): only (SLOW, FAST); Y alone
    # would mix, but a completely mixed equilibrium needs both players' gains of opposite signs
    "one-player-mixes": ([[0, 1], [1, 0]], [[0, 1], [0, 1]], (1.0, 0.0)),
}


@pytest.mark.parametrize("a, b, expected", GENERIC_GAMES.values(), ids=GENERIC_GAMES.keys())
def test_the_documented_priority_on_games_whose_equilibria_differ(a: Matrix, b: Matrix, expected: tuple[float, float]) -> None:
    """Pure (|p - q| = 0) before mixed before (SLOW, FAST) / (FAST, SLOW); the mixed one by indifference."""
    assert selected(a, b) == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize("a, b, expected", TIED_GAMES.values(), ids=TIED_GAMES.keys())
def test_weak_inequalities_at_payoff_ties(a: Matrix, b: Matrix, expected: tuple[float, float]) -> None:
    """A player indifferent between its actions still makes a pure profile an equilibrium."""
    assert selected(a, b) == expected


def test_games_are_selected_independently_in_one_call() -> None:
    """Vectorised over games: every game's choice as on its own, in order."""
    games = [*GENERIC_GAMES.values(), *TIED_GAMES.values()]
    columns = np.array([gains_of(a, b) for a, b, _ in games], dtype=float).T
    p, q = select_equilibrium(*columns)
    np.testing.assert_allclose(np.stack([p, q], axis=1), [expected for _, _, expected in games], atol=1e-15, rtol=0)


def test_the_mixed_equilibrium_scales_with_the_gains_not_their_sum() -> None:
    """q = g_fast / (g_fast - g_slow) from Y's indifference, p likewise from X's: Y's gains (-1, 3) give
    q = 3/4, X's (-3, 1) give p = 1/4 (so a formula using g_fast + g_slow, or Y's gains for p, differs)."""
    p, q = select_equilibrium(np.array([-1.0]), np.array([3.0]), np.array([-3.0]), np.array([1.0]))
    assert (float(p[0]), float(q[0])) == pytest.approx((0.25, 0.75), abs=1e-15)


payoff = st.integers(-2, 2)
matrix = st.lists(st.lists(payoff, min_size=2, max_size=2), min_size=2, max_size=2)


@settings(max_examples=25, deadline=None)
@given(a=matrix, b=matrix)
def test_selection_equals_the_nashpy_reference_rule(a: Matrix, b: Matrix) -> None:
    """Second method: nashpy's support enumeration (pure profiles in its order, then the completely
    mixed one) and the reference's rule, min |p - q|, first on ties. Small integers make ties common."""
    import nashpy

    with warnings.catch_warnings():  # nashpy warns about the degenerate games it still solves
        warnings.simplefilter("ignore")
        equilibria = list(nashpy.Game(np.array(a, dtype=float), np.array(b, dtype=float)).support_enumeration())
    row, column = min(equilibria, key=lambda eq: abs(eq[0][0] - eq[1][0]))
    assert selected(a, b) == pytest.approx((row[0], column[0]), abs=1e-12)


# --- play_stage: the selected equilibrium's values and the near-(FAST, FAST) rounding rule ----------

def stage(a: Matrix, b: Matrix, u_time: float) -> tuple[float, float, float, float]:
    """``(p, q, V_Y, V_X)`` of one stage game whose successor values are A and B."""
    entries = [np.array([float(e)]) for e in (*a[0], *a[1], *b[0], *b[1])]
    return tuple(float(r[0]) for r in play_stage(*entries, u_time))  # type: ignore[return-value]


def test_a_mixed_stage_is_worth_each_players_indifferent_payoff_minus_the_tick() -> None:
    """Chicken above: at p = 1/2, q = 3/4 Y's SLOW pays 1 and X's SLOW pays 1 (worked there), so each
    player's value is 1 - u_time."""
    a, b, _ = GENERIC_GAMES["chicken"]
    assert stage(a, b, u_time=0.5) == pytest.approx((0.5, 0.75, 0.5, 0.5), abs=1e-15)


def test_a_pure_stage_takes_its_entry_exactly_beside_a_huge_crash_penalty() -> None:
    """(FAST, FAST) beside crash entries of -1e300: the value is the (FAST, FAST) entry -0.5 minus
    u_time 1, exactly -1.5 (a form expanded around another entry loses the -0.5 to rounding)."""
    crash = -1e300
    a = [[crash, -1.0], [-0.5, -0.5]]  # Y's gains (-1e300, -0.5): FAST dominant
    b = [[crash, -0.5], [-1.0, -0.5]]  # X's gains (-1e300, -0.5): FAST dominant
    assert stage(a, b, u_time=1.0) == (0.0, 0.0, -1.5, -1.5)


def test_a_slow_fast_stage_takes_that_entry() -> None:
    """(SLOW, FAST) only (``slow-fast-only``): Y gets A01 = 1, X gets B01 = 1, less u_time 0.25."""
    a, b, _ = GENERIC_GAMES["slow-fast-only"]
    assert stage(a, b, u_time=0.25) == (1.0, 0.0, 0.75, 0.75)


# Near (FAST, FAST): both players lose 4 by SLOW against SLOW, so the documented bound on each gain
# against FAST is 1e-9 * 4 = 4e-9 (NEAR_FAST_FAST = 1e-9, strict <). Y's gain against FAST is 0 and
# X's is ``eps`` > 0: the exact rule finds (SLOW, FAST) (Y indifferent against FAST, X loses by SLOW
# against SLOW), p = 1; within the bound the mixed formula is kept, clipped: p = eps / (eps + 4),
# q = 0 / (0 + 4) = 0.
BOUND = 1e-9 * 4  # exact: a product by a power of two


def near_stage(y_fast: float, x_fast: float) -> tuple[float, float]:
    """``(p, q)`` of a stage game with gains vs SLOW -4 for both and these gains vs FAST."""
    p, q, _, _ = stage([[-4.0, y_fast], [0.0, 0.0]], [[-4.0, 0.0], [x_fast, 0.0]], u_time=1.0)
    return p, q


def test_a_gain_against_fast_at_the_bound_is_not_near_fast_fast() -> None:
    """|gain| = 1e-9 * loss exactly: not near (strict), so the exact selection: (SLOW, FAST)."""
    assert near_stage(0.0, BOUND) == (1.0, 0.0)
    assert near_stage(BOUND, 0.0) == (1.0, 0.0)  # Y's gain at the bound, X's 0: (SLOW, FAST) too


def test_a_gain_against_fast_just_inside_the_bound_keeps_the_mixed_limit() -> None:
    """One ulp below the bound: near, so the clipped mixed formula: p = eps / (eps + 4) ~ 1e-9."""
    eps = float(np.nextafter(BOUND, 0.0))
    assert near_stage(0.0, eps) == pytest.approx((eps / (eps + 4.0), 0.0), rel=1e-12, abs=0)
    assert near_stage(eps, 0.0) == pytest.approx((0.0, eps / (eps + 4.0)), rel=1e-12, abs=0)
    # rounded to the wrong sign the formula is negative (-eps / (4 - eps)): clipped to 0
    assert near_stage(0.0, -eps) == (0.0, 0.0)
    assert near_stage(-eps, 0.0) == (0.0, 0.0)


def test_a_near_game_beside_a_game_of_ties_in_one_call() -> None:
    """Stage games are solved many at once: a near game (as above, p = eps / (eps + 4)) beside one whose
    every entry is 0 (every profile an equilibrium: (SLOW, SLOW), worth 0 - u_time). The tie's mixed
    formula is 0 / 0, which must stay silent (RuntimeWarnings are errors in this suite)."""
    eps = 1e-10
    a00, a01, a10, a11 = (np.array([e, 0.0]) for e in (-4.0, 0.0, 0.0, 0.0))
    b00, b01, b10, b11 = (np.array([e, 0.0]) for e in (-4.0, 0.0, eps, 0.0))
    p, q, value_y, value_x = play_stage(a00, a01, a10, a11, b00, b01, b10, b11, 1.0)
    np.testing.assert_allclose(p, [eps / (eps + 4.0), 1.0], rtol=1e-12, atol=0)
    assert q.tolist() == [0.0, 1.0] and value_y[1] == -1.0 and value_x[1] == -1.0


def test_near_fast_fast_needs_both_players_near() -> None:
    """Y near (gain 0) but X's gain 0.1 far beyond 4e-9: the exact selection, (SLOW, FAST), not the
    clipped formula (which would give p = 0.1 / 4.1); and the mirror."""
    assert near_stage(0.0, 0.1) == (1.0, 0.0)
    assert near_stage(0.1, 0.0) == (1.0, 0.0)


def test_near_fast_fast_needs_a_loss_against_slow() -> None:
    """With a gain (not a loss) of 4 by SLOW against SLOW the bound is negative: never near. Y's gains
    (4, 0), X's (4, eps): (SLOW, SLOW) is an equilibrium and is kept."""
    eps = 1e-12
    p, q, _, _ = stage([[4.0, 0.0], [0.0, 0.0]], [[4.0, 0.0], [eps, 0.0]], u_time=1.0)
    assert (p, q) == (1.0, 1.0)


# --- solve's cache does not bypass the size check -------------------------------------------------

def test_a_fractional_size_is_refused_even_when_a_larger_table_is_cached() -> None:
    """solve(size=3.5) must be the documented ChickenInputError naming the size whatever the cache
    holds: with a 12-table of the same game cached it used to slice that table and raise TypeError
    (test_solver.py's bad-parameter test failed or passed by whether hypothesis had evicted it)."""
    from chicken_traffic import ChickenInputError, solve

    solve(57.25, size=12)
    with pytest.raises(ChickenInputError, match=r"^size must be an integer >= 3, got 3\.5$"):
        solve(57.25, size=3.5)


# --- the rest of solver.py's public surface: storage layout, cache, load, refusals -----------------

from pathlib import Path  # noqa: E402

from chicken_traffic import ChickenInputError, Solution, solve, solve_many, solve_table  # noqa: E402


def hand_band(size: int) -> tuple[np.ndarray, np.ndarray]:
    """A band whose every entry is distinct: cell (y, y - d) holds ``100 y + 10 (d + 1) + player``
    (prob scaled by 1e-4 into (0, 1)), so a cell read from the wrong place shows."""
    y, j, k = np.meshgrid(np.arange(size), np.arange(3), np.arange(2), indexing="ij")
    code = 100.0 * y + 10.0 * j + k
    return code * 1e-4, -code


def test_at_reads_the_band_at_its_documented_layout() -> None:
    """Solution's docstring: cell (y, y - d) is at ``[y, d + BAND]`` (BAND = 1), every other cell
    (FAST, FAST) with own boxes ``(-u_time y / 2, -u_time x / 2)``; terminal cells (y or x < 2) off
    the band have NaN probabilities. u_time 0.5: (7, 2) is worth (-1.75, -0.5)."""
    prob, value = hand_band(9)
    table = Solution((3.0, 3.0), 0.5, prob, value)
    got_prob, got_value = table.at(np.array([5, 5, 5, 7, 2, 8]), np.array([6, 5, 4, 2, 7, 0]))
    # (5, 6): d = -1 -> [5, 0]; (5, 5): [5, 1]; (5, 4): d = 1 -> [5, 2]
    np.testing.assert_array_equal(got_value[:3], [[-500, -501], [-510, -511], [-520, -521]])
    np.testing.assert_allclose(got_prob[:3], np.array([[500, 501], [510, 511], [520, 521]]) * 1e-4, rtol=1e-15)
    np.testing.assert_array_equal(got_value[3:], [[-1.75, -0.5], [-0.5, -1.75], [-2.0, 0.0]])
    np.testing.assert_array_equal(got_prob[3:5], [[0.0, 0.0], [0.0, 0.0]])
    assert np.isnan(got_prob[5]).all()  # (8, 0): X has passed
    # the full tables read the same layout
    assert table.value[5, 4].tolist() == [-520.0, -521.0] and table.value[7, 2].tolist() == [-1.75, -0.5]
    assert table.diagonal()[1][5].tolist() == [-510.0, -511.0]


def test_a_loaded_table_keeps_the_band_layout_dtype_and_read_only_arrays(tmp_path: Path) -> None:
    """The smallest table (size 3) saves and loads; the loaded band has the documented shape
    (size, 2 BAND + 1, 2) of floats, and neither it nor the full tables can be written."""
    solution = solve_table((3.0, 100.0), 3)
    solution.save(tmp_path / "t.npz")
    loaded = Solution.load(tmp_path / "t.npz")
    assert loaded.size == 3 and loaded.band_prob.shape == (3, 3, 2) and loaded.band_value.shape == (3, 3, 2)
    assert loaded.band_prob.dtype == np.float64 and loaded.band_value.dtype == np.float64
    assert not loaded.band_prob.flags.writeable and not loaded.band_value.flags.writeable
    np.testing.assert_array_equal(loaded.diagonal()[0], solution.diagonal()[0])  # NaN where terminal
    np.testing.assert_array_equal(loaded.value, solution.value)


@pytest.mark.parametrize("yield_shape, value_shape", [((5, 5, 2), (5, 4, 2)), ((5, 5, 3), (5, 5, 2)), ((2, 2, 2), (2, 2, 2))])
def test_load_refuses_either_table_of_the_wrong_shape_naming_both(tmp_path: Path, yield_shape: tuple[int, ...],
                                                                 value_shape: tuple[int, ...]) -> None:
    """Either table alone of the wrong shape, or both of a size below 3, is refused; the message (what
    the command line prints) names the file and both shapes."""
    path = tmp_path / "bad.npz"
    np.savez(path, u_crash=np.array([3.0, 3.0]), u_time=np.array(1.0), yield_prob=np.zeros(yield_shape), value=np.zeros(value_shape))
    with pytest.raises(ChickenInputError) as raised:
        Solution.load(path)
    assert str(raised.value) == (f"{path}: not a solution table saved by Solution.save (tables of shape {yield_shape} and "
                                 f"{value_shape}, not two of (size, size, 2))")


@pytest.mark.parametrize("table", [np.float64(1.0), np.zeros(5)])
def test_load_refuses_tables_with_too_few_dimensions(tmp_path: Path, table: np.ndarray) -> None:
    """A 0-d or 1-d array is not a table: the documented ChickenInputError (a 0-d one raised IndexError)."""
    path = tmp_path / "flat.npz"
    np.savez(path, u_crash=np.array([3.0, 3.0]), u_time=np.array(1.0), yield_prob=table, value=table)
    with pytest.raises(ChickenInputError, match=r"flat\.npz: not a solution table saved by Solution\.save"):
        Solution.load(path)


def test_the_defaults_are_the_documented_game() -> None:
    """solve's documented defaults: penalty 100 for both, a 30 x 30 table, u_time 1 (docs: the pod's)."""
    for table in (solve(), solve_table(), solve_many([100.0])[0]):
        assert (table.u_crash, table.size, table.u_time) == ((100.0, 100.0), 30, 1.0)


def test_the_cache_keeps_eight_games() -> None:
    """_CACHE_ENTRIES = 8: after eight new games the first is still cached, so a smaller table of it is
    a view of the cached one (no re-solve); a ninth evicts the oldest."""
    games = [901.0 + k for k in range(9)]
    tables = [solve(g, size=10) for g in games[:8]]
    for g, table in zip(games[:8], tables):  # oldest first: a hit moves it to the end, evicting nothing
        assert np.shares_memory(solve(g, size=6).band_value, table.band_value)
    solve(games[8], size=10)  # evicts games[0], the least recently used
    assert not np.shares_memory(solve(games[0], size=6).band_value, tables[0].band_value)


def test_solve_many_enters_the_last_eight_new_games_into_the_cache_as_copies() -> None:
    """Ten new games: the last eight enter the cache (eight entries), evicting a game solved before;
    each is cached as a read-only copy that does not keep solve_many's whole stack alive. A cached
    game is seen by a smaller solve being a view of the larger one (a miss would solve it afresh)."""
    before = solve(1401.0, size=10)
    games = [1411.0 + k for k in range(10)]
    stacked = solve_many(games, size=10)
    for g, table in zip(games[2:], stacked[2:]):  # oldest first: a hit moves it to the end, evicting nothing
        small, cached = solve(g, size=7), solve(g, size=10)
        assert np.shares_memory(small.band_value, cached.band_value)
        assert not np.shares_memory(cached.band_value, table.band_value) and not cached.band_value.flags.writeable
        assert not np.shares_memory(cached.band_prob, table.band_prob) and not cached.band_prob.flags.writeable
        np.testing.assert_array_equal(cached.band_value, table.band_value)
    assert not np.shares_memory(solve(1401.0, size=7).band_value, before.band_value)  # evicted
    assert not np.shares_memory(solve(games[0], size=7).band_value, solve(games[0], size=10).band_value)  # not entered


def test_solve_many_takes_a_cached_table_of_exactly_the_size() -> None:
    """A cached table of the very size asked is returned as it is, not solved again."""
    table = solve(1777.0, size=11)
    assert solve_many([1777.0], size=11)[0] is table


@pytest.mark.parametrize("u_crash", [[0.0], [[3.0, 0.0]]])
def test_solve_many_refuses_a_zero_penalty_and_takes_the_limit(u_crash: list) -> None:
    """Penalties are in (0, 1e300]: 0 is refused, 1e300 itself is solved."""
    with pytest.raises(ChickenInputError, match=r"^u_crash\[0\] must be in \(0, 1e\+300\], got \[.*0\.0\]$"):
        solve_many(u_crash, size=3)
    assert solve_many([1e300], size=3)[0].u_crash == (1e300, 1e300)


@pytest.mark.parametrize("u_crash", [["high"], "many", [object()]])
def test_solve_many_refuses_what_is_not_numbers_showing_it(u_crash: object) -> None:
    """Text or objects: the documented error with what was given, not a numpy TypeError."""
    with pytest.raises(ChickenInputError) as raised:
        solve_many(u_crash, size=3)
    assert str(raised.value) == ("u_crash must be a sequence of penalties or of (Y, X) pairs, each a number in (0, 1e+300], "
                                 f"got {u_crash!r}")


@pytest.mark.parametrize("call", [solve, solve_table, lambda **kw: solve_many([3.0], **kw)])
def test_u_time_is_refused_by_name_by_every_entry_point(call) -> None:  # type: ignore[no-untyped-def]
    """solve, solve_table and solve_many: u_time outside (0, 1e300] is named in the message."""
    with pytest.raises(ChickenInputError, match=r"^u_time must be a number in \(0, 1e\+300\], got 0\.0$"):
        call(size=3, u_time=0.0)


def memory_available() -> int:
    """/proc/meminfo's MemAvailable in bytes: a second reading of what the solver's check reads."""
    with open("/proc/meminfo") as handle:
        return next(int(line.split()[1]) * 1024 for line in handle if line.startswith("MemAvailable:"))


def test_the_largest_size_offered_fits_the_memory_available() -> None:
    """Full tables: 16 bytes a state for one, so the largest size is sqrt(available / 16); solving one
    game: 296 bytes a row (232 + 64), so available / 296. Memory moves between the two readings: 5%."""
    size = 10**7
    band = np.broadcast_to(np.zeros(1), (size, 3, 2))
    with pytest.raises(ChickenInputError) as raised:
        Solution((3.0, 3.0), 1.0, band, band).yield_prob
    largest = int(str(raised.value).rsplit(" ", 1)[1])
    assert largest == pytest.approx((memory_available() / 16) ** 0.5, rel=0.05)
    with pytest.raises(ChickenInputError) as raised:
        solve(3.0, size=10**12)
    largest = int(str(raised.value).rsplit(" ", 1)[1])
    assert largest == pytest.approx(memory_available() / 296, rel=0.05)
    shown_gb = float(str(raised.value).split("more than the ")[1].split(" GB")[0])
    assert shown_gb == pytest.approx(memory_available() / 1e9, rel=0.05)


def test_the_memory_checks_default_to_one_game_and_both_full_tables() -> None:
    """require_band_memory(size): one game, 232 + 64 = 296 bytes a row; two games 2 * 232 + 64 = 528,
    plural. require_dense_memory(size): both tables, 2 * 16 = 32 bytes a state."""
    from chicken_traffic.solver import require_band_memory, require_dense_memory

    with pytest.raises(ChickenInputError, match=r"^size 1000000000000: 2\.96e\+05 GB for solving 1 game \(296 bytes per row\), "):
        require_band_memory(10**12)
    with pytest.raises(ChickenInputError, match=r"^size 1000000000000: 5\.28e\+05 GB for solving 2 games \(528 bytes per row\), "):
        require_band_memory(10**12, 2)
    with pytest.raises(ChickenInputError, match=r"^size 10000000: 3\.2e\+06 GB for the full tables \(32 bytes per state\), "):
        require_dense_memory(10**7)


def test_more_games_than_one_stack_come_back_in_order() -> None:
    """solve_many solves 16384 // 5 = 3276 games a stack; 3277 games take two stacks and every table
    is its own game's, the last (alone in the second stack) equal to its own solve_table."""
    penalties = np.linspace(1.0, 2.0, 3277)
    tables = solve_many(penalties, size=3)
    assert [t.u_crash[0] for t in tables] == penalties.tolist()
    np.testing.assert_array_equal(tables[-1].band_value, solve_table(float(penalties[-1]), 3).band_value)


def test_a_solved_band_is_read_only_and_nan_beyond_the_table() -> None:
    """The cache hands the same band to every caller, so it cannot be written; its entries for columns
    outside the table (x = -1 at y = 0, x = size at y = size - 1) are NaN, as in a loaded table."""
    table = solve_table((3.0, 100.0), 6)
    assert not table.band_prob.flags.writeable and not table.band_value.flags.writeable
    assert np.isnan(table.band_value[0, 2]).all() and np.isnan(table.band_value[5, 0]).all()
    assert np.isnan(table.band_prob[0, 2]).all() and np.isnan(table.band_prob[5, 0]).all()
    assert not np.isnan(table.band_value[5, 1]).any() and not np.isnan(table.band_value[4, 0]).any()
