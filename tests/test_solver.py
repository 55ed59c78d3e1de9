import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from chicken_traffic import ChickenInputError, Solution, X, Y, solve, solve_many, solve_table
from chicken_traffic.reference import reference_solve, rows_solve

MODEL_P100 = [0.4987, 0.6617, 0.5923, 0.6130, 0.5958, 0.5885, 0.5697, 0.5453, 0.5097, 0.4636]
MODEL_P3 = [0.4545, 0.4835, 0.3882, 0.3451, 0.2714, 0.2194, 0.1651, 0.1261, 0.0919, 0.0680]


@pytest.mark.parametrize(
    "u_crash, size",
    [(100.0, 30), (3.0, 20), (1e6, 14), (0.1, 10), ((100.0, 3.0), 18), ((3.0, 100.0), 18), ((7.3, 250.0), 14), ((0.5, 20.0), 10)],
)
def test_equals_nashpy_reference_on_every_cell(u_crash, size):
    fast, reference = solve_table(u_crash, size), reference_solve(u_crash, size)
    assert np.array_equal(np.isnan(fast.yield_prob), np.isnan(reference.yield_prob))
    np.testing.assert_allclose(fast.yield_prob, reference.yield_prob, atol=1e-9, rtol=0)
    # values scale with the penalty; 1e-9 relative to it is the same precision
    np.testing.assert_allclose(fast.value, reference.value, atol=1e-9 * max(1.0, np.max(u_crash)), rtol=0)


def test_model_md_diagonal_numbers():
    for penalty, expected in ((100.0, MODEL_P100), (3.0, MODEL_P3)):
        probs, _ = solve(penalty, size=12).diagonal()
        np.testing.assert_allclose(probs[2:12, Y], expected, atol=5e-5)
        np.testing.assert_allclose(probs[2:, Y], probs[2:, X], atol=1e-12)
    assert solve(3.0, size=5).value[2, 2, Y] == pytest.approx(-2.6364, abs=5e-5)


@given(penalty=st.floats(0.51, 1e6), u_time=st.floats(0.1, 10.0))
def test_two_two_closed_form(penalty, u_time):
    """At (2, 2) the mixed equilibrium is p = (c - t/2) / (2c - t/2) for penalty c > t/2.

    docs/model.md writes it as (u + 0.5) / (2u + 0.5) with u = -c the crash utility and t = 1.
    """
    if penalty <= u_time / 2 * 1.01:
        return
    p = solve(penalty, size=3, u_time=u_time).yield_prob[2, 2]
    expected = (penalty - u_time / 2) / (2 * penalty - u_time / 2)
    np.testing.assert_allclose(p, [expected, expected], rtol=1e-9)


def test_cheap_crash_means_no_yielding():
    """Below c = t/2 crashing at (2, 2) costs less than waiting: FAST dominates."""
    assert np.all(solve(0.4, size=10).diagonal()[0][2:] == 0)


def test_converges_to_half_near_conflict_for_large_penalties():
    gaps = [abs(solve(c, size=3).yield_prob[2, 2, Y] - 0.5) for c in (10.0, 100.0, 1e4, 1e6)]
    assert gaps == sorted(gaps, reverse=True)
    assert gaps[-1] < 1e-6


@pytest.mark.parametrize("penalty", [0.1, 3.0, 100.0, 1e6])
def test_off_diagonal_is_fast_fast_for_equal_penalties(penalty):
    probs = solve(penalty, size=25).yield_prob
    off = ~np.eye(25, dtype=bool)
    off[:2, :] = off[:, :2] = False
    assert np.all(probs[off] == 0.0)


def test_yield_probability_is_set_by_the_other_players_payoffs():
    """Mixed-equilibrium algebra: at (2, 2) a player's P(SLOW) depends only on the other's penalty."""
    unequal = solve((3.0, 100.0), size=3).yield_prob[2, 2]  # Y (pedestrian) 3 s, X (vehicle) 100 s
    assert unequal[X] == pytest.approx(solve(3.0, size=3).yield_prob[2, 2, X], abs=1e-12)
    assert unequal[Y] == pytest.approx(solve(100.0, size=3).yield_prob[2, 2, Y], abs=1e-12)
    # so the player who fears the crash more yields *less*: its probabilities come from the other's 3 s
    assert unequal[X] < unequal[Y]


# penalties above u_time, away from the degenerate multiples of u_time / 2
generic_penalty = st.floats(1.01, 1e5).filter(lambda c: (2 * c) % 1 != 0)


@given(c_y=generic_penalty, c_x=generic_penalty)
def test_diagonal_of_unequal_game_is_made_of_the_symmetric_games(c_y, c_x):
    """On the whole diagonal each player yields as in the symmetric game with the other's penalty,
    and gets the value of the symmetric game with its own penalty (penalties >= u_time; below,
    stage games off the diagonal stop being (FAST, FAST) and the two games mix)."""
    size = 16
    probs, values = solve((c_y, c_x), size=size).diagonal()
    own_y, own_x = solve(c_y, size=size).diagonal(), solve(c_x, size=size).diagonal()
    np.testing.assert_allclose(probs[2:, Y], own_x[0][2:, Y], atol=1e-9)
    np.testing.assert_allclose(probs[2:, X], own_y[0][2:, X], atol=1e-9)
    np.testing.assert_allclose(values[:, Y], own_y[1][:, Y], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(values[:, X], own_x[1][:, X], rtol=1e-9, atol=1e-9)


@given(c_y=st.floats(0.6, 1e5), c_x=st.floats(0.6, 1e5), size=st.integers(3, 25))
def test_probabilities_in_unit_interval_and_values_bounded(c_y, c_x, size):
    solution = solve((c_y, c_x), size=size)
    inner = solution.yield_prob[2:, 2:]
    assert np.all((inner >= 0) & (inner <= 1))
    # nobody can do worse than crashing after the longest wait, nor better than passing at once
    assert np.all(solution.value[..., Y] >= -c_y - size) and np.all(solution.value <= 0)


def test_cache_returns_the_same_table_and_truncates_larger_ones():
    big = solve(42.0, size=40)
    assert solve(42.0, size=40) is big
    small = solve(42.0, size=12)
    assert np.shares_memory(small.band_value, big.band_value)  # a view of the cached table
    np.testing.assert_array_equal(small.value, solve_table(42.0, 12).value)
    np.testing.assert_array_equal(small.yield_prob, solve_table(42.0, 12).yield_prob)


def test_tables_are_read_only():
    with pytest.raises(ValueError):
        solve(5.0, size=6).yield_prob[3, 3, 0] = 1.0


def test_save_load_round_trip(tmp_path):
    solution = solve((3.0, 100.0), size=15, u_time=0.5)
    solution.save(tmp_path / "table.npz")
    loaded = Solution.load(tmp_path / "table.npz")
    assert loaded.u_crash == (3.0, 100.0) and loaded.u_time == 0.5 and loaded.size == 15
    np.testing.assert_array_equal(loaded.value, solution.value)
    np.testing.assert_array_equal(loaded.yield_prob, solution.yield_prob)


def test_load_of_something_else_is_a_clear_error(tmp_path):
    (tmp_path / "x.npz").write_text("not numpy")
    with pytest.raises(ChickenInputError, match="not a solution table"):
        Solution.load(tmp_path / "x.npz")


@pytest.mark.parametrize(
    "kwargs, named",
    [
        ({"size": 2}, "size"),
        ({"size": 3.5}, "size"),
        ({"size": True}, "size"),
        ({"u_crash": 0.0}, "u_crash"),
        ({"u_crash": -3.0}, "u_crash"),
        ({"u_crash": math.nan}, "u_crash"),
        ({"u_crash": math.inf}, "u_crash"),
        ({"u_crash": (1.0, 2.0, 3.0)}, "u_crash"),
        ({"u_crash": (1.0, -2.0)}, r"u_crash\[1\]"),
        ({"u_crash": "high"}, "u_crash"),
        ({"u_time": 0.0}, "u_time"),
        ({"u_time": math.inf}, "u_time"),
    ],
)
def test_bad_parameters_raise_value_error_naming_them(kwargs, named):
    with pytest.raises(ValueError, match=named) as raised:
        solve(**{"u_crash": 100.0, "size": 10, **kwargs})
    assert isinstance(raised.value, ChickenInputError)


penalties = st.floats(0.6, 400.0, allow_nan=False)


@given(st.lists(st.one_of(penalties, st.tuples(penalties, penalties)), min_size=1, max_size=5), st.integers(3, 14))
def test_solve_many_equals_solving_each_game_on_its_own(games, size):
    """A second method: every stacked game against its own solve_table, cell for cell."""
    pairs = [game if isinstance(game, tuple) else (game, game) for game in games]
    stacked = solve_many(np.array(pairs), size)
    assert len(stacked) == len(pairs)
    for pair, table in zip(pairs, stacked):
        alone = solve_table(pair, size)
        assert table.u_crash == alone.u_crash and table.size == size
        np.testing.assert_allclose(table.value, alone.value, rtol=0, atol=1e-12)
        np.testing.assert_allclose(table.yield_prob, alone.yield_prob, rtol=0, atol=1e-12)  # NaN where alone has NaN


def test_solve_many_takes_symmetric_penalties_or_pairs_and_keeps_their_order():
    symmetric = solve_many([100.0, 3.0, 100.0], 12)
    assert [t.u_crash for t in symmetric] == [(100.0, 100.0), (3.0, 3.0), (100.0, 100.0)]
    # docs/model.md's diagonals, (2, 2) to (11, 11), for each game in its place
    for table, expected in zip(symmetric, (MODEL_P100, MODEL_P3, MODEL_P100)):
        np.testing.assert_allclose(table.diagonal()[0][2:, Y], expected, atol=5e-5)
    mixed = solve_many([[3.0, 100.0], [100.0, 3.0]], 12)
    # swapping the players swaps the table: Y's probabilities of one are X's of the other, transposed
    np.testing.assert_allclose(mixed[0].yield_prob[..., Y], mixed[1].yield_prob[..., X].T, rtol=0, atol=1e-12)
    assert solve_many([], 12) == []


def test_solve_many_shares_the_cache_of_solve():
    big = solve(7.25, 40)
    (small,) = solve_many([7.25], 20)
    assert np.shares_memory(small.band_value, big.band_value)  # taken from the cache, truncated
    (fresh,) = solve_many([(8.5, 9.5)], 25)
    again = solve((8.5, 9.5), 25)
    np.testing.assert_array_equal(again.value, fresh.value)
    assert solve((8.5, 9.5), 25) is again  # entered into the cache by solve_many


@pytest.mark.parametrize("u_crash, named", [
    ([3.0, -1.0], r"u_crash\[1\]"), ([[3.0, 2.0], [1.0, math.nan]], r"u_crash\[1\]"),
    ([[1.0, 2.0, 3.0]], r"\(K, 2\)"), ("many", "sequence"), ([[1.0, 2.0], [3.0]], "sequence"),
])
def test_solve_many_refuses_bad_penalties_naming_the_first(u_crash, named):
    with pytest.raises(ChickenInputError, match=named):
        solve_many(u_crash, 10)


@given(
    st.lists(st.tuples(st.floats(1e-6, 1e9), st.floats(1e-6, 1e9)), min_size=1, max_size=6),
    st.integers(3, 40), st.sampled_from([0.01, 0.3, 1.0, 7.0, 100.0]),
)
def test_band_solution_equals_the_full_row_recursion_on_every_cell(pairs, size, u_time):
    """A second method: every cell a stage game (reference.rows_solve) against the band the solver
    plays and the (FAST, FAST) cells it derives beyond it."""
    for table, full in zip(solve_many(np.array(pairs), size, u_time), rows_solve(np.array(pairs), size, u_time)):
        assert np.array_equal(np.isnan(table.yield_prob), np.isnan(full.yield_prob))
        np.testing.assert_allclose(table.yield_prob, full.yield_prob, rtol=0, atol=1e-12)
        np.testing.assert_allclose(table.value, full.value, rtol=1e-12, atol=1e-12 * u_time)


def test_off_band_cells_are_each_players_own_boxes_at_fast():
    """Worked by hand: from (9, 4) (|d| = 5) both go FAST; Y pays 9/2 ticks of 0.3 s, X 4/2."""
    table = solve((2.0, 50.0), size=12, u_time=0.3)
    np.testing.assert_array_equal(table.yield_prob[9, 4], [0.0, 0.0])
    np.testing.assert_allclose(table.value[9, 4], [-0.3 * 9 / 2, -0.3 * 4 / 2], rtol=1e-15)
    np.testing.assert_allclose(table.value[0, 0], [-2.0, -50.0])  # the crash cells keep their penalties
    np.testing.assert_allclose(table.value[1, 1], [-2.0, -50.0])


def test_at_reads_any_state_as_the_full_table_does():
    table = solve((3.0, 40.0), size=15)
    y, x = np.meshgrid(np.arange(15), np.arange(15), indexing="ij")
    prob, value = table.at(y, x)
    np.testing.assert_array_equal(prob, table.yield_prob)  # NaN at the same (terminal) cells
    np.testing.assert_array_equal(value, table.value)
    np.testing.assert_array_equal(table.at(7, 6)[0], table.yield_prob[7, 6])
    with pytest.raises(IndexError, match="0 .. 14"):
        table.at([3, 15], [3, 3])


def test_load_refuses_tables_of_the_wrong_shape(tmp_path):
    np.savez(tmp_path / "bad.npz", u_crash=np.array([3.0, 3.0]), u_time=np.array(1.0),
             yield_prob=np.zeros((5, 4, 2)), value=np.zeros((5, 4, 2)))
    with pytest.raises(ChickenInputError, match="bad.npz.*shape"):
        Solution.load(tmp_path / "bad.npz")


def decimal_diagonal(u_crash: tuple[float, float], size: int, u_time: float, digits: int) -> tuple[np.ndarray, np.ndarray]:
    """A second method for extreme numbers: the band recursion in ``digits``-digit decimals, written
    from the module docstring (terminal cells, own boxes off the band, the selection order), so that
    no float rounds, overflows or underflows. Returns the diagonal's (P(SLOW), value) pairs, n = 2 .. size-1."""
    from decimal import Decimal, localcontext

    with localcontext() as context:
        context.prec = digits
        c_y, c_x, t = Decimal(u_crash[0]), Decimal(u_crash[1]), Decimal(u_time)
        band: dict[tuple[int, int], tuple[Decimal, Decimal]] = {}

        def value(y: int, x: int) -> tuple[Decimal, Decimal]:
            if (y, x) in ((0, 0), (1, 1)):
                return -c_y, -c_x
            if y < 2 or x < 2 or abs(y - x) >= 2:  # passed, or off the band: each pays its own boxes at FAST
                return -t * y / 2, -t * x / 2
            return band[y, x]

        probs, values = [], []
        for y in range(2, size):
            for x in range(max(2, y - 1), min(size, y + 2)):
                a = [[value(y - 1 - i, x - 1 - j)[0] - t for j in (0, 1)] for i in (0, 1)]
                b = [[value(y - 1 - i, x - 1 - j)[1] - t for j in (0, 1)] for i in (0, 1)]
                y_slow, y_fast, x_slow, x_fast = a[0][0] - a[1][0], a[0][1] - a[1][1], b[0][0] - b[0][1], b[1][0] - b[1][1]
                if y_slow >= 0 and x_slow >= 0:
                    p, q = Decimal(1), Decimal(1)
                elif y_fast <= 0 and x_fast <= 0:
                    p, q = Decimal(0), Decimal(0)
                elif y_slow * y_fast < 0 and x_slow * x_fast < 0:
                    p, q = x_fast / (x_fast - x_slow), y_fast / (y_fast - y_slow)
                elif y_fast >= 0 and x_slow <= 0:
                    p, q = Decimal(1), Decimal(0)
                else:
                    p, q = Decimal(0), Decimal(1)
                row, col = (p, 1 - p), (q, 1 - q)
                band[y, x] = tuple(sum(row[i] * col[j] * m[i][j] for i in (0, 1) for j in (0, 1)) for m in (a, b))
                if x == y:
                    probs.append((float(p), float(q)))
                    values.append(tuple(float(v) for v in band[y, x]))
    return np.array(probs), np.array(values)


@pytest.mark.parametrize(
    "u_crash, u_time, size",
    [
        ((1e300, 1e300), 1.0, 40),  # the largest penalty allowed
        ((1e300, 3.0), 1.0, 40),
        ((3.0, 1e300), 1.0, 40),
        ((1e300, 1e-300), 1.0, 40),  # a crash entry beside time costs 1e300 times smaller
        ((3e-300, 3e-300), 1e-300, 40),  # gains near 1e-300: products of two underflow
        ((1e300, 1e300), 1e300, 40),  # the largest u_time
        ((1e3, 1e3), 1.0, 200),  # far states, yield probabilities below 1e-14
        ((3.0, 100.0), 1.0, 120),  # unequal: at 98 boxes a gain rounds to 0 and a pure (SLOW, FAST) was taken
        ((1e3, 10.0), 1.0, 120),  # the same at 101 boxes, players swapped
    ],
)
def test_extreme_penalties_and_time_costs_match_a_high_precision_recursion(u_crash, u_time, size):
    probs, values = decimal_diagonal(u_crash, size, u_time, digits=700)
    solved_probs, solved_values = solve_table(u_crash, size, u_time).diagonal()
    np.testing.assert_allclose(solved_probs[2:], probs, rtol=0, atol=1e-12)
    np.testing.assert_allclose(solved_values[2:], values, rtol=1e-12, atol=0)


def test_the_decimal_recursion_is_the_paper_game():
    """The second method itself against docs/model.md's numbers, so that the test above compares with the game."""
    probs, _ = decimal_diagonal((100.0, 100.0), 12, 1.0, digits=40)
    np.testing.assert_allclose(probs[:, 0], MODEL_P100, atol=5e-5)


@pytest.mark.parametrize(
    "kwargs, named",
    [
        ({"u_crash": 1.7e308}, r"u_crash must be a number in \(0, 1e\+300\], got 1.7e\+308"),
        ({"u_crash": 10**400}, r"u_crash must be a number in \(0, 1e\+300\], got 10000"),
        ({"u_crash": (3.0, 10**400)}, r"u_crash\[1\] \(player X\) must be a number in \(0, 1e\+300\]"),
        ({"u_time": 1e301}, r"u_time must be a number in \(0, 1e\+300\], got 1e\+301"),
        ({"u_time": True}, r"u_time must be a number"),
    ],
)
def test_numbers_beyond_the_range_the_recursion_keeps_finite_are_refused(kwargs, named):
    with pytest.raises(ChickenInputError, match=named):
        solve(**{"u_crash": 100.0, "size": 10, **kwargs})


@pytest.mark.parametrize("u_crash", [[3.0, 10**400], [3.0, 1.7e308], [[3.0, 1e301]]])
def test_solve_many_refuses_penalties_beyond_the_range(u_crash):
    with pytest.raises(ChickenInputError, match=r"u_crash.*\(0, 1e\+300\]"):
        solve_many(u_crash, size=5)


def test_a_solve_larger_than_memory_is_refused_naming_the_bytes_and_the_largest_size():
    # 296 bytes per row for one game (232 per game and row + 64): 1e12 rows are 2.96e14 bytes
    with pytest.raises(ChickenInputError, match=r"^size 1000000000000: 2\.96e\+05 GB for solving 1 game \(296 bytes per row\), "
                       r"more than the .* GB of memory available; allowed here: size 3 to \d+$"):
        solve(3.0, size=10**12)
    with pytest.raises(ChickenInputError, match=r"size 1000000000: 2\.38e\+03 GB for solving 10 games \(2384 bytes per row\)"):
        solve_many(np.arange(1.0, 11.0), size=10**9)


def test_full_tables_larger_than_memory_are_refused_before_they_are_built(tmp_path):
    size = 10**7  # a band of zeros that costs nothing: broadcast, never allocated
    band = np.broadcast_to(np.zeros(1), (size, 3, 2))
    table = Solution((3.0, 3.0), 1.0, band, band)
    assert table.diagonal()[0].shape == (size, 2)  # the band is read without the full table
    with pytest.raises(ChickenInputError, match=r"size 10000000: 1\.6e\+06 GB for the full table \(16 bytes per state\)"):
        table.yield_prob
    with pytest.raises(ChickenInputError, match=r"size 10000000: 1\.6e\+06 GB for the full table \(16 bytes per state\)"):
        table.value
    with pytest.raises(ChickenInputError, match=r"size 10000000: 3\.2e\+06 GB for the full tables \(32 bytes per state\)"):
        table.save(tmp_path / "t.npz")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", ["t.txt", "t", "t.npz.gz"])
def test_save_takes_only_an_npz_name_which_numpy_would_otherwise_extend(tmp_path, name):
    with pytest.raises(ChickenInputError, match=rf"{name}: .* must end in \.npz"):
        solve(3.0, size=5).save(tmp_path / name)
    assert not list(tmp_path.iterdir())
