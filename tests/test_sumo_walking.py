"""Which crossings a person walks over: worked out by hand on the grid's junction C4, and checked
against SUMO's own pedestrian model walking hundreds of people over the whole grid.

Junction C4 of the grid (200, 400), right-hand traffic, a sidewalk on the right of every edge:
walking area w0 is the north-west corner (C5C4 arrives there, C4B4 leaves), w1 north-east (D4C4,
C4C5), w2 south-east (C3C4, C4D4), w3 south-west (B4C4, C4C3); crossing c0 joins w1 and w0 over the
north road, c1 w2 and w1 over the east road, c2 w3 and w2 over the south road, c3 w0 and w3 over
the west road.
"""

import math
import sys
from pathlib import Path

import pytest

from chicken_traffic.sumo import nets
from chicken_traffic.sumo.conflicts import build_conflict_map
from chicken_traffic.sumo.pairing import PairFinder, Person

sys.path.insert(0, str(Path(__file__).resolve().parent))
from walking import unforeseen_crossings  # noqa: E402


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    net = nets.build_net("grid", cache_dir=tmp_path_factory.mktemp("nets"))
    return net, build_conflict_map(net)


def test_walking_areas_and_crossings_of_a_junction_are_read_both_ways(grid):
    _, conflicts = grid
    areas = {edge: conflicts.walking_areas[edge, "C4"] for edge in ("C5C4", "C4B4", "D4C4", "C4C5", "C3C4", "C4D4", "B4C4", "C4C3")}
    assert areas == {"C5C4": ":C4_w0", "C4B4": ":C4_w0", "D4C4": ":C4_w1", "C4C5": ":C4_w1",
                     "C3C4": ":C4_w2", "C4D4": ":C4_w2", "B4C4": ":C4_w3", "C4C3": ":C4_w3"}
    assert sorted((crossing, other) for crossing, other, _ in conflicts.links[":C4_w0"]) == [(":C4_c0", ":C4_w1"), (":C4_c3", ":C4_w3")]


@pytest.mark.parametrize("edge, next_edge, expected", [
    ("D4C4", "C4B4", (":C4_c0",)),  # straight on along the north side: over the north road
    ("C3C4", "C4C5", (":C4_c1",)),  # straight on along the east side: over the east road
    ("B4C4", "C4C3", ()),  # round the south-west corner: no crossing
    # diagonal, south-west to north-east: c2 then c1 or c3 then c0, equally long: SUMO's pick cannot
    # be told, so all four, the first two first (ties in name order)
    ("B4C4", "C4C5", (":C4_c2", ":C4_c3", ":C4_c0", ":C4_c1")),
])
def test_the_way_over_a_junction_is_its_shortest(grid, edge, next_edge, expected):
    assert grid[1].crossings_between(edge, next_edge) == expected


def test_a_turn_back_along_one_road_crosses_at_the_end_walked_to(grid):
    _, conflicts = grid
    # C4D4 (south side of the C4-D4 road) back along D4C4 (north side): over the road at either end
    assert conflicts.shared_junctions("C4D4", "D4C4") == ["C4", "D4"]
    assert conflicts.crossings_between("C4D4", "D4C4", toward="C4") == (":C4_c1",)
    assert conflicts.crossings_between("C4D4", "D4C4", toward="D4") == (":D4_c3",)
    finder = PairFinder(conflicts, scenario=None)
    walking_west = Person(("C4D4", "D4C4"))  # on C4D4 at x = 250, heading west (270 degrees)
    assert finder._person_crossings(walking_west, "C4D4", ":C4_w2", 250.0, 396.0, math.radians(270.0)) == (":C4_c1",)
    walking_east = Person(("C4D4", "D4C4"))
    assert finder._person_crossings(walking_east, "C4D4", ":D4_w3", 250.0, 396.0, math.radians(90.0)) == (":D4_c3",)


def test_inside_the_junction_the_way_is_pinned_by_the_crossing_stepped_on(grid):
    _, conflicts = grid
    assert conflicts.crossings_ahead(":C4_w3", ":C4_c2", "C4C5") == (":C4_c2", ":C4_c1")
    assert conflicts.crossings_ahead(":C4_w3", ":C4_c3", "C4C5") == (":C4_c3", ":C4_c0")
    assert conflicts.crossings_ahead(":C4_c2", ":C4_w2", "C4C5") == (":C4_c2", ":C4_c1")
    assert conflicts.crossings_ahead(":C4_w2", ":C4_c1", "C4C5") == (":C4_c1",)
    assert conflicts.crossings_ahead(":C4_w1", "C4C5", "C4C5") == ()  # stepping off onto the sidewalk
    assert conflicts.crossings_ahead(":C4_c2", ":C4_w2", None) == (":C4_c2",)  # the route ends here


def test_every_crossing_sumo_walks_was_foreseen_from_the_sidewalk(grid, tmp_path):
    """SUMO's pedestrian model routes people over junctions itself; every crossing a person steps onto
    must have been among those predicted while it was still on the sidewalk before it."""
    net_path, conflicts = grid
    sidewalks = sorted(e.getID() for e in conflicts.net.getEdges(withInternal=False) if e.allows("pedestrian"))
    walked, missed = unforeseen_crossings(net_path, conflicts, sidewalks, 300, 400.0, tmp_path, seed=7)
    assert walked > 300, "the people walk over many crossings"
    assert missed == []
